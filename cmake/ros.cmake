# ROS wrapper: hfsd/FreeSpaceNodelet and hfsd/GridFusionNodelet (lib/libhfsd_nodelet, see nodelets.xml), the conversion
# library the tools share, hfsd_node, hfsd_replay, hfsd_demo_monitor and the rostest integration tests.
#
# Included by CMakeLists.txt when HFSD_WITH_ROS (catkin, its components and the generated
# dynamic_reconfigure header are set up there).

# The ROS side as plain functions and small classes (no node handle of its own): PointCloud2
# <-> hfsd::CloudView, OccupancyGrid / MarkerArray from the grid and clusters, the detector
# nodelet's settings, per-cloud checks, output building and diagnostics. hfsd_bench links it to time the
# nodelet path through the nodelet's own functions.
# catkin's include directories for every ROS target below and in test/ (a directory property:
# a target's PUBLIC include directories must not name paths outside the package).
include_directories(SYSTEM ${catkin_INCLUDE_DIRS})
add_library(hfsd_ros_conversion STATIC src/ros/cloud_conversion.cpp src/ros/grid_conversion.cpp
            src/ros/nodelet_settings.cpp src/ros/nodelet_config.cpp src/ros/nodelet_outputs.cpp
            src/ros/output_publishers.cpp src/ros/nodelet_cloud.cpp src/ros/nodelet_diagnostics.cpp)
add_dependencies(hfsd_ros_conversion ${PROJECT_NAME}_gencfg)  # nodelet_config: hfsd/HFSDConfig.h
hfsd_part_headers(hfsd_ros_conversion ros)  # "ros/..." (private headers)
target_link_libraries(hfsd_ros_conversion PUBLIC hfsd_nodelet_params hfsd_core hfsd_io ${catkin_LIBRARIES} PRIVATE hfsd_simd)  # AVX2 map
set_target_properties(hfsd_ros_conversion PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(TARGET hfsd_bench)
  # hfsd_bench times the nodelet's per-cloud path through the same functions.
  target_link_libraries(hfsd_bench PRIVATE hfsd_ros_conversion)
  target_include_directories(hfsd_bench SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})  # made before include_directories()
  target_compile_definitions(hfsd_bench PRIVATE HFSD_HAVE_ROS_CONVERSION=1)
endif()

# The nodelet plugins (hfsd/FreeSpaceNodelet, hfsd/GridFusionNodelet); nodelets.xml names the
# library lib/libhfsd_nodelet.
add_library(hfsd_nodelet SHARED src/ros/free_space_nodelet.cpp src/ros/grid_fusion_nodelet.cpp)
target_link_libraries(hfsd_nodelet PRIVATE hfsd_ros_conversion hfsd_core ${catkin_LIBRARIES})
add_dependencies(hfsd_nodelet ${PROJECT_NAME}_gencfg)

# hfsd_node: the detector nodelet loaded in-process by nodelet::Loader, for users without a
# manager (found through pluginlib like any nodelet, so it needs hfsd_nodelet built).
add_executable(hfsd_node src/ros/hfsd_node.cpp)
target_link_libraries(hfsd_node PRIVATE hfsd_nodelet_params hfsd_core ${catkin_LIBRARIES})  # --help lists the table
add_dependencies(hfsd_node hfsd_nodelet)

# hfsd_manager_check: hfsd.launch reports a manager:= that does not exist.
add_executable(hfsd_manager_check src/ros/manager_check.cpp)
target_link_libraries(hfsd_manager_check PRIVATE ${catkin_LIBRARIES})

# hfsd_label_view: a taller copy of the label image for rviz (the demo and dual_ouster configs).
add_executable(hfsd_label_view src/ros/label_view_node.cpp)
target_link_libraries(hfsd_label_view PRIVATE ${catkin_LIBRARIES})

# hfsd_replay: .bin / .pcd / simulated scenes -> PointCloud2 + static tf.
add_executable(hfsd_replay src/ros/replay_node.cpp)
target_link_libraries(hfsd_replay PRIVATE hfsd_ros_conversion hfsd_io ${catkin_LIBRARIES})
target_link_libraries(hfsd_replay PRIVATE hfsd_sim)

# hfsd_demo_monitor: one line per cloud and a bird's-eye PNG (scripts/demo.sh).
add_executable(hfsd_demo_monitor src/ros/demo_monitor.cpp)
target_link_libraries(hfsd_demo_monitor PRIVATE hfsd_ros_conversion ${OpenCV_LIBS} ${catkin_LIBRARIES})

set_target_properties(hfsd_node hfsd_manager_check hfsd_label_view hfsd_replay hfsd_demo_monitor PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HFSD_BIN_DIR})

install(TARGETS hfsd_nodelet
  ARCHIVE DESTINATION ${HFSD_INSTALL_LIB}
  LIBRARY DESTINATION ${HFSD_INSTALL_LIB})
install(TARGETS hfsd_node hfsd_manager_check hfsd_label_view hfsd_replay hfsd_demo_monitor RUNTIME DESTINATION ${HFSD_INSTALL_BIN})
