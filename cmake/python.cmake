# hfsd._hfsd: the Python binding (pybind11) over the ROS-free core and hfsd_io, in the Python
# package hfsd (python/hfsd). With catkin it is built into the devel space's package directory,
# next to dynamic_reconfigure's generated hfsd.cfg (catkin_python_setup() relays the sources in
# python/hfsd), so `source devel/setup.bash` makes `import hfsd` work; without ROS the package
# is assembled in <build>/python (PYTHONPATH=<build>/python).
# The interpreter the rest of the build uses (scripts/build.sh: /usr/bin/python3), with its
# headers (python3-dev); pybind11 then builds with CMake's FindPython3.
if(PYTHON_EXECUTABLE AND NOT Python3_EXECUTABLE)
  set(Python3_EXECUTABLE ${PYTHON_EXECUTABLE})
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)  # Debian: pybind11-dev
if(HFSD_WITH_ROS)
  set(HFSD_PYTHON_DIR ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})
  set(HFSD_INSTALL_PYTHON ${CATKIN_PACKAGE_PYTHON_DESTINATION})
else()
  #catkin_lint: skip
  # (the plain CMake build: catkin_lint reads both branches in turn)
  set(HFSD_PYTHON_DIR ${PROJECT_BINARY_DIR}/python/hfsd)
  set(HFSD_INSTALL_PYTHON ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages/hfsd)
  file(GLOB _hfsd_py_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/hfsd/*.py)
  foreach(_src ${_hfsd_py_sources})
    get_filename_component(_name ${_src} NAME)
    configure_file(${_src} ${HFSD_PYTHON_DIR}/${_name} COPYONLY)
  endforeach()
  install(FILES ${_hfsd_py_sources} DESTINATION ${HFSD_INSTALL_PYTHON})
endif()

# NO_EXTRAS: no link-time optimisation (the core is not built for it) and no stripping.
pybind11_add_module(hfsd_python MODULE NO_EXTRAS src/python/hfsd_module.cpp src/python/alloc_count.cpp)
target_include_directories(hfsd_python PRIVATE ${PROJECT_SOURCE_DIR}/src)  # "python/...", "io/..."
target_link_libraries(hfsd_python PRIVATE hfsd_io hfsd_nodelet_params hfsd_core)  # the ROS rows: to name them as such
# Only PyInit__hfsd exported (src/python/exports.map): the module's counting operator new
# (alloc_count.cpp) binds its own code only.
set_target_properties(hfsd_python PROPERTIES OUTPUT_NAME _hfsd LIBRARY_OUTPUT_DIRECTORY ${HFSD_PYTHON_DIR}
                                             CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                             LINK_DEPENDS ${PROJECT_SOURCE_DIR}/src/python/exports.map)
target_link_options(hfsd_python PRIVATE -Wl,--version-script=${PROJECT_SOURCE_DIR}/src/python/exports.map)
if(HFSD_SANITIZE)
  target_compile_definitions(hfsd_python PRIVATE HFSD_PYTHON_NO_ALLOC_COUNT)  # ASan's operator new stays
endif()
#catkin_lint: ignore_once undefined_target (pybind11_add_module defines it; catkin_lint does not know that command)
install(TARGETS hfsd_python LIBRARY DESTINATION ${HFSD_INSTALL_PYTHON})

# ---------------------------------------------------------------- tests (pytest, test/python)
if((HFSD_WITH_ROS AND CATKIN_ENABLE_TESTING) OR (NOT HFSD_WITH_ROS AND HFSD_BUILD_TESTS))
  # The C++ detector's labels of one scan, which the tests compare with the binding's.
  # With catkin built by the `tests` target, as the gtests; not installed.
  if(TARGET tests)
    add_executable(hfsd_test_label_dump EXCLUDE_FROM_ALL test/python/label_dump.cpp)
    add_dependencies(tests hfsd_test_label_dump)
  else()
    add_executable(hfsd_test_label_dump test/python/label_dump.cpp)
  endif()
  target_include_directories(hfsd_test_label_dump PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(hfsd_test_label_dump PRIVATE hfsd_io hfsd_core)
  set_target_properties(hfsd_test_label_dump PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python_test)
  set(_hfsd_pytest_env
    HFSD_LABEL_DUMP=$<TARGET_FILE:hfsd_test_label_dump>
    HFSD_SEGMENT_PCD=$<TARGET_FILE:hfsd_segment_pcd>
    HFSD_SIM=$<TARGET_FILE:hfsd_sim_tool>
    HFSD_SOURCE_DIR=${PROJECT_SOURCE_DIR}
    HFSD_WITH_ROS=$<BOOL:${HFSD_WITH_ROS}>
    MPLBACKEND=Agg)
  if(HFSD_SANITIZE)
    # The interpreter is not built with ASan: the runtime must come first to load the
    # ASan-built module, and libstdc++ with it (the interpreter does not link it; ASan's
    # __cxa_throw interceptor needs it at start). The interpreter's own allocations at exit are
    # no leak of ours.
    foreach(_lib asan stdc++)
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=lib${_lib}.so OUTPUT_VARIABLE _path
                      OUTPUT_STRIP_TRAILING_WHITESPACE)
      get_filename_component(_path ${_path} REALPATH)
      list(APPEND _preload ${_path})
    endforeach()
    string(JOIN ":" _preload ${_preload})
    list(APPEND _hfsd_pytest_env LD_PRELOAD=${_preload} ASAN_OPTIONS=detect_leaks=0)
  endif()
  set(_hfsd_pytest_args -m pytest ${PROJECT_SOURCE_DIR}/test/python -p no:cacheprovider -rs)
  if(HFSD_WITH_ROS)
    # catkin's wrapper runs it with the devel space's environment (PYTHONPATH) and checks
    # that the JUnit file was written; scripts/test.sh counts its test cases.
    set(_xml ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-python.xml)
    # (one string, as catkin_add_nosetests passes it: the wrapper's own options end there)
    string(JOIN " " _cmd ${CMAKE_COMMAND} -E env ${_hfsd_pytest_env} ${Python3_EXECUTABLE} ${_hfsd_pytest_args}
           --junitxml=${_xml})
    catkin_run_tests_target(pytest python pytest-python.xml
      COMMAND "${_cmd}"
      WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
      DEPENDENCIES hfsd_python hfsd_test_label_dump hfsd_segment_pcd hfsd_sim_tool)
  else()
    add_test(NAME python_hfsd
      COMMAND ${CMAKE_COMMAND} -E env ${_hfsd_pytest_env} PYTHONPATH=${PROJECT_BINARY_DIR}/python
              ${Python3_EXECUTABLE} ${_hfsd_pytest_args} --junitxml=${PROJECT_BINARY_DIR}/test_results/hfsd/pytest-python.xml
      WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  endif()
endif()
