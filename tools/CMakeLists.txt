# The `bipose` command-line tool: main.cpp dispatches, every cmd_*.cpp is one
# subcommand. Subcommands that need the simulation (cmd_sim_*.cpp) are built
# only with BIPOSE_BUILD_SIM and talk to sim/ through Simbody-free headers.
file(GLOB BIPOSE_CMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
file(GLOB BIPOSE_SIM_CMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_sim_*.cpp)
list(REMOVE_ITEM BIPOSE_CMD_SOURCES ${BIPOSE_SIM_CMD_SOURCES} "")
# experiments/: the measurements, goals and report of `bipose experiments`.
file(GLOB BIPOSE_EXPERIMENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/experiments/*.cpp)
# The option parser, a library of its own: the tool and fuzz/fuzz_cli_args.cpp link it.
add_library(bipose_cli STATIC cli.cpp)
target_include_directories(bipose_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bipose_cli PRIVATE bipose_warnings PUBLIC bipose_train)
# The subcommands the Python package also runs in process (python/CMakeLists.txt):
# compiled once, for the tool and the package (objects, not an archive: each
# subcommand registers itself at static initialisation, which nothing else references).
set(BIPOSE_SHARED_CMD_SOURCES cmd_train.cpp cmd_train_poses.cpp cmd_evaluate.cpp cmd_regress.cpp)
list(TRANSFORM BIPOSE_SHARED_CMD_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
list(REMOVE_ITEM BIPOSE_CMD_SOURCES ${BIPOSE_SHARED_CMD_SOURCES})
add_library(bipose_commands OBJECT ${BIPOSE_SHARED_CMD_SOURCES})
target_link_libraries(bipose_commands PRIVATE bipose_warnings PUBLIC bipose_cli bipose_core bipose_runtime)
add_executable(bipose main.cpp ${BIPOSE_CMD_SOURCES} ${BIPOSE_EXPERIMENT_SOURCES})
target_include_directories(bipose PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(bipose PRIVATE BIPOSE_SCRIPTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scripts")
target_link_libraries(bipose PRIVATE bipose_warnings bipose_commands bipose_cli bipose_core bipose_runtime)
foreach(lib bipose_train bipose_port_host)
  if(TARGET ${lib})
    target_link_libraries(bipose PRIVATE ${lib})
    target_link_libraries(bipose_commands PUBLIC ${lib})
  endif()
endforeach()
if(BIPOSE_BUILD_SIM AND TARGET bipose_sim)
  target_sources(bipose PRIVATE ${BIPOSE_SIM_CMD_SOURCES})
  target_link_libraries(bipose PRIVATE bipose_sim)
  target_compile_definitions(bipose PRIVATE BIPOSE_HAVE_SIM=1)
endif()
install(TARGETS bipose RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY scripts/ DESTINATION ${CMAKE_INSTALL_DATADIR}/bipose/scripts OPTIONAL)
