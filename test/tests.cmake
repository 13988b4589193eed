# Unit tests of the core (gtest, run by `make run_tests`).
catkin_add_gtest(test_core test/test_core.cpp)
target_link_libraries(test_core hfsd_core ${GTEST_MAIN_LIBRARIES})

# Bad input the core must survive (no valid return, huge clouds, degenerate parameters).
catkin_add_gtest(test_robustness test/test_robustness.cpp)
target_link_libraries(test_robustness hfsd_core ${GTEST_MAIN_LIBRARIES})

if(TARGET hfsd_sim)
  catkin_add_gtest(test_scenes test/test_scenes.cpp)
  target_link_libraries(test_scenes hfsd_core hfsd_sim ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(test_scenes PRIVATE HFSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(TARGET hfsd_sim)
  catkin_add_gtest(test_local test/test_local.cpp)
  target_link_libraries(test_local hfsd_core hfsd_sim ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(test_local PRIVATE HFSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

if(TARGET hfsd_sim)
  catkin_add_gtest(test_reference test/test_reference.cpp)
  target_link_libraries(test_reference hfsd_core hfsd_sim ${GTEST_MAIN_LIBRARIES})
  target_compile_definitions(test_reference PRIVATE HFSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
