# The `bipose` Python package (docs/python.md): python/bipose/ (pure Python) and
# the extension bipose._bipose (src/module.cpp), assembled in the build tree at
# ${CMAKE_CURRENT_BINARY_DIR} (PYTHONPATH=build/release/python) and installed
# into the interpreter's site directory under CMAKE_INSTALL_PREFIX.
# The subcommands of bipose_commands (tools/CMakeLists.txt: train, train-poses, evaluate,
# regress) are linked in, so that bipose.train(), train_poses(), evaluate() and regress()
# are those subcommands.
# NO_EXTRAS: no -flto (a long link for nothing the tests measure) and no strip.
pybind11_add_module(bipose_python MODULE NO_EXTRAS src/module.cpp)
set_target_properties(bipose_python PROPERTIES
  OUTPUT_NAME _bipose
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/bipose)
# The static libraries the module links must be position-independent (a shared object);
# without semantic interposition, so -fPIC inlines as -fPIE did (same code, same speed).
foreach(lib bipose_commands bipose_cli bipose_train bipose_runtime_kernels)
  set_property(TARGET ${lib} PROPERTY POSITION_INDEPENDENT_CODE ON)
  target_compile_options(${lib} PRIVATE -fno-semantic-interposition)
endforeach()
# bipose_port: the gain profile's start pose (bipose/train/gain_profile.hpp).
target_link_libraries(bipose_python PRIVATE bipose_warnings bipose_commands bipose_cli bipose_train bipose_runtime_kernels bipose_port)

# The pure-Python files next to the extension (the package as it is installed).
file(GLOB BIPOSE_PY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bipose/*.py)
foreach(f ${BIPOSE_PY_FILES})
  get_filename_component(n ${f} NAME)
  configure_file(${f} ${CMAKE_CURRENT_BINARY_DIR}/bipose/${n} COPYONLY)
endforeach()

# The interpreter's own site directory (Debian: /usr/local/lib/python3.X/dist-packages,
# on sys.path) when it lies under CMAKE_INSTALL_PREFIX, else the posix_prefix layout.
execute_process(
  COMMAND ${Python_EXECUTABLE} -c
          "import os, sys, sysconfig; pre = os.path.abspath(sys.argv[1]); site = sysconfig.get_path('platlib'); print(os.path.relpath(site, pre) if site.startswith(pre + os.sep) else sysconfig.get_path('platlib', 'posix_prefix', vars={'base': pre, 'platbase': pre})[len(pre) + 1:])"
          ${CMAKE_INSTALL_PREFIX}
  OUTPUT_VARIABLE BIPOSE_PYTHON_SITE OUTPUT_STRIP_TRAILING_WHITESPACE)
set(BIPOSE_PYTHON_INSTALL_DIR ${BIPOSE_PYTHON_SITE} CACHE STRING
    "Where cmake --install puts the bipose package, relative to CMAKE_INSTALL_PREFIX")
install(TARGETS bipose_python LIBRARY DESTINATION ${BIPOSE_PYTHON_INSTALL_DIR}/bipose)
install(FILES ${BIPOSE_PY_FILES} DESTINATION ${BIPOSE_PYTHON_INSTALL_DIR}/bipose)

if(BIPOSE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
