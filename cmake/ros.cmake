# ROS wrapper: hfsd/FreeSpaceNodelet and hfsd/GridFusionNodelet (lib/libhfsd_nodelet, see nodelets.xml), the conversion
# library the tools share, hfsd_replay, hfsd_demo_monitor and the rostest integration tests.
#
# Needs, at the top of CMakeLists.txt (catkin allows them only before catkin_package()):
#   find_package(catkin REQUIRED COMPONENTS roscpp nodelet nodelet_topic_tools pluginlib
#     sensor_msgs nav_msgs visualization_msgs tf2 tf2_ros tf2_eigen pcl_conversions
#     dynamic_reconfigure diagnostic_updater)
#   generate_dynamic_reconfigure_options(cfg/HFSD.cfg)
#   catkin_package(... CATKIN_DEPENDS <the same components> ...)

find_package(PCL REQUIRED COMPONENTS common io)

# PointCloud2 <-> hfsd::CloudView, OccupancyGrid / MarkerArray from the grid and clusters, and
# output building: plain functions (hfsd_bench may link it).
add_library(hfsd_ros_conversion STATIC src/ros/cloud_conversion.cpp src/ros/grid_conversion.cpp)
target_include_directories(hfsd_ros_conversion SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_include_directories(hfsd_ros_conversion PUBLIC ${PROJECT_SOURCE_DIR}/src)  # "ros/..." (private headers)
target_link_libraries(hfsd_ros_conversion PUBLIC hfsd_core ${catkin_LIBRARIES})
set_target_properties(hfsd_ros_conversion PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(TARGET hfsd_bench)
  # hfsd_bench times the nodelet's per-cloud path through the same functions.
  target_link_libraries(hfsd_bench PRIVATE hfsd_ros_conversion)
  target_compile_definitions(hfsd_bench PRIVATE HFSD_HAVE_ROS_CONVERSION=1)
endif()

# The nodelet plugins (hfsd/FreeSpaceNodelet, hfsd/GridFusionNodelet); nodelets.xml names the
# library lib/libhfsd_nodelet.
add_library(hfsd_nodelet SHARED src/ros/free_space_nodelet.cpp src/ros/nodelet_settings.cpp src/ros/grid_fusion_nodelet.cpp)
target_link_libraries(hfsd_nodelet PRIVATE hfsd_ros_conversion hfsd_core ${catkin_LIBRARIES})
add_dependencies(hfsd_nodelet ${PROJECT_NAME}_gencfg)

# hfsd_replay: .bin / .pcd / simulated scenes -> PointCloud2 + static tf.
add_executable(hfsd_replay src/ros/replay_node.cpp)
target_include_directories(hfsd_replay SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(hfsd_replay PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(hfsd_replay PRIVATE hfsd_ros_conversion ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES}
                      ${catkin_LIBRARIES})
if(TARGET hfsd_sim)
  target_link_libraries(hfsd_replay PRIVATE hfsd_sim)
  target_compile_definitions(hfsd_replay PRIVATE HFSD_HAVE_SIM=1)
endif()

# hfsd_demo_monitor: one line per cloud and a bird's-eye PNG (scripts/demo.sh).
add_executable(hfsd_demo_monitor src/ros/demo_monitor.cpp)
target_link_libraries(hfsd_demo_monitor PRIVATE hfsd_ros_conversion ${OpenCV_LIBS} ${catkin_LIBRARIES})

set_target_properties(hfsd_replay hfsd_demo_monitor PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})

install(TARGETS hfsd_nodelet
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS hfsd_replay hfsd_demo_monitor RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY config rviz cfg DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# ---------------------------------------------------------------- rostest integration tests
if(CATKIN_ENABLE_TESTING AND EXISTS ${PROJECT_SOURCE_DIR}/test/ros/test_nodelet.cpp)
  find_package(rostest REQUIRED)

  # In one process: nodelet::Loader in the test executable (zero-copy, lazy, tf, bad clouds,
  # dynamic_reconfigure, two instances).
  add_rostest_gtest(test_ros_nodelet test/ros/nodelet.test test/ros/test_nodelet.cpp test/ros/test_clouds.cpp)
  if(TARGET test_ros_nodelet)
    target_link_libraries(test_ros_nodelet hfsd_ros_conversion hfsd_core ${catkin_LIBRARIES})
    add_dependencies(test_ros_nodelet hfsd_nodelet ${PROJECT_NAME}_gencfg)
  endif()

  # use_sim_time and a clock jumping back (a looping rosbag), in-process.
  add_rostest_gtest(test_ros_time_jump test/ros/time_jump.test test/ros/test_time_jump.cpp test/ros/test_clouds.cpp)
  if(TARGET test_ros_time_jump)
    target_link_libraries(test_ros_time_jump hfsd_ros_conversion hfsd_core ${catkin_LIBRARIES})
    add_dependencies(test_ros_time_jump hfsd_nodelet)
  endif()

  # Soak: 10,000 clouds, 100 load/unload cycles, a 4-thread manager with two instances, in-process.
  add_rostest_gtest(test_ros_soak test/ros/soak.test test/ros/test_soak.cpp test/ros/test_clouds.cpp)
  if(TARGET test_ros_soak)
    target_link_libraries(test_ros_soak hfsd_ros_conversion hfsd_core ${catkin_LIBRARIES})
    add_dependencies(test_ros_soak hfsd_nodelet)
  endif()

  # Through launch files: a manager process with two instances fed by hfsd_replay, and a
  # replay of a real Ouster PCD (skipped with a message when ../shared/data is absent).
  add_rostest_gtest(test_ros_outputs test/ros/manager.test test/ros/test_outputs.cpp)
  if(TARGET test_ros_outputs)
    target_link_libraries(test_ros_outputs hfsd_ros_conversion hfsd_core ${catkin_LIBRARIES})
    add_dependencies(test_ros_outputs hfsd_nodelet hfsd_replay)
  endif()
  # launch/dual_ouster.launch on the simulated hall: the fused free_space_grid holds both
  # sensors' grids; obstacle_clusters arrive.
  add_rostest_gtest(test_ros_grid test/ros/dual_grid.test test/ros/test_grid_outputs.cpp)
  if(TARGET test_ros_grid)
    target_link_libraries(test_ros_grid ${catkin_LIBRARIES})
    add_dependencies(test_ros_grid hfsd_nodelet hfsd_replay)
  endif()
  # The data folder is found as $(find hfsd)/../shared/data (= ${PROJECT_SOURCE_DIR}/../shared/data).
  add_rostest(test/ros/ouster_replay.test DEPENDENCIES test_ros_outputs hfsd_nodelet hfsd_replay)
endif()
