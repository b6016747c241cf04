# Reliability tests (docs/reliability.md): runtime property test,
# fuzz-corpus replay, regressions of found bugs, fault injection, long run.
get_filename_component(BIPOSE_FUZZ_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../../fuzz" ABSOLUTE)

if(TARGET bipose_runtime)
  bipose_add_test(test_reliability_runtime
    SOURCES test_runtime_property.cpp
    LIBS bipose_core bipose_runtime)
endif()

if(TARGET bipose_port)
  bipose_add_test(test_reliability_faults
    SOURCES test_fault_injection.cpp test_regressions_runtime.cpp
    LIBS bipose_core bipose_runtime bipose_port)
  target_compile_definitions(test_reliability_faults PRIVATE BIPOSE_REL_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
endif()

# Simbody plant: fault injection (CI) and the long run (hidden tag [.long], not in CI):
#   test_reliability_sim "[long]"      (BIPOSE_LONG_MINUTES, default 10 simulated minutes)
if(TARGET bipose_port AND TARGET bipose_sim_plant)
  bipose_add_test(test_reliability_sim
    SOURCES test_fault_injection_sim.cpp test_regressions_sim.cpp test_long_run.cpp
    LIBS bipose_core bipose_runtime bipose_port bipose_sim_plant)
  target_compile_definitions(test_reliability_sim PRIVATE BIPOSE_REL_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
endif()

if(TARGET bipose_runtime AND TARGET bipose_train)
  # The replay files are the fuzz harnesses, each one translation unit.
  bipose_add_test(test_reliability_fuzz_replay SEPARATE_UNITS
    SOURCES test_fuzz_replay.cpp replay_model_file.cpp replay_bimanual_csv.cpp replay_generic_csv.cpp
            replay_cli_files.cpp
    LIBS bipose_core bipose_runtime bipose_train)
  target_compile_definitions(test_reliability_fuzz_replay PRIVATE BIPOSE_FUZZ_DIR="${BIPOSE_FUZZ_DIR}")
  bipose_add_test(test_reliability_regressions
    SOURCES test_regressions.cpp
    LIBS bipose_core bipose_train)
endif()
