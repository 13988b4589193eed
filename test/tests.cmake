# Unit tests of the core (gtest, run by `make run_tests`).
catkin_add_gtest(test_core test/test_core.cpp)
target_link_libraries(test_core hfsd_core ${GTEST_MAIN_LIBRARIES})
