# HAL, control loop and host replay tests (no Simbody).
if(TARGET bipose_port_host)
  bipose_add_test(test_port
    SOURCES test_control_loop.cpp test_host_replay.cpp
    LIBS bipose_port_host)
endif()
