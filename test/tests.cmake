# Unit tests of the core (gtest, run by `make run_tests`).
# hfsd_core_test(name [sim]): test/<name>.cpp linked with the core (and the simulator);
# HFSD_SOURCE_DIR lets a test find ../shared/data next to the source tree.
function(hfsd_core_test name)
  catkin_add_gtest(${name} test/${name}.cpp)
  target_link_libraries(${name} hfsd_core ${ARGN} ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(${name} PRIVATE HFSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

hfsd_core_test(test_core)
hfsd_core_test(test_params)  # the parameter table against cfg, yaml, README and the core checks
hfsd_core_test(test_robustness)  # bad input the core must survive (no valid return, huge clouds, ...)
hfsd_core_test(test_simd)  # hand-written AVX-512 paths against the portable loops
target_include_directories(test_simd PRIVATE ${PROJECT_SOURCE_DIR}/src/core)  # internal headers
if(TARGET hfsd_sim)
  hfsd_core_test(test_scenes hfsd_sim)
  hfsd_core_test(test_local hfsd_sim)
  hfsd_core_test(test_reference hfsd_sim)
  hfsd_core_test(test_threads hfsd_sim)  # Params::threads: same results on any number of bands
  hfsd_core_test(test_alloc hfsd_sim)  # its own executable: it replaces the global operator new
endif()

if(TARGET hfsd_sim)
  catkin_add_gtest(test_grid test/test_grid.cpp)
  target_link_libraries(test_grid hfsd_core hfsd_sim ${GTEST_MAIN_LIBRARIES})
endif()
