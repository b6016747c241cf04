# Simulation tests (Simbody plant). Kept short: CI runs everything on 2 cores.
if(TARGET bipose_sim_plant)
  bipose_add_test(test_sim
    SOURCES test_plant.cpp test_demos.cpp
    LIBS bipose_sim_plant)
  if(TARGET bipose_train)
    target_link_libraries(test_sim PRIVATE bipose_train)
    target_compile_definitions(test_sim PRIVATE BIPOSE_HAVE_TRAIN=1)
  endif()
  if(TARGET bipose_port_sim)
    target_link_libraries(test_sim PRIVATE bipose_port_sim)
    target_compile_definitions(test_sim PRIVATE BIPOSE_HAVE_PORT_SIM=1)
  endif()
endif()
