# The variable-impedance tick on the target (docs/runtime.md "Variable
# impedance"): trained K = 10, P = 2 model, the recorded trace, fixed gains,
# staged and every-tick variable gains through ImpedanceReproducer: instructions per tick of each
# (scripts/target_gates.py gates them like the replay's).
if(COMMAND bipose_add_target_image)
  bipose_add_target_image(impedance_target SOURCES impedance_bench.cpp ../replay/io_target.cpp
                          LIBS bipose_runtime bipose_port bipose_testkit_data)
  target_include_directories(impedance_target PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../replay)
endif()
