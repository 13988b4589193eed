cmake_minimum_required(VERSION 3.16)
project(hfsd VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
add_compile_options(-Wall -Wextra)

option(HFSD_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
if(HFSD_SANITIZE)
  # float-cast-overflow is not part of GCC's "undefined" set (it is of clang's): a float too
  # large for an int is undefined behaviour the fuzzer found in the core.
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined,float-cast-overflow)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

find_package(catkin REQUIRED COMPONENTS
  roscpp nodelet nodelet_topic_tools pluginlib sensor_msgs nav_msgs visualization_msgs tf2 tf2_ros tf2_eigen
  pcl_conversions dynamic_reconfigure diagnostic_updater)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Eigen3 REQUIRED)

# dynamic_reconfigure must generate before catkin_package() (cfg/HFSD.cfg -> hfsd/HFSDConfig.h).
if(EXISTS ${PROJECT_SOURCE_DIR}/cfg/HFSD.cfg)
  generate_dynamic_reconfigure_options(cfg/HFSD.cfg)
endif()

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES hfsd_core hfsd_sim hfsd_pcl
  CATKIN_DEPENDS roscpp nodelet nodelet_topic_tools pluginlib sensor_msgs nav_msgs visualization_msgs tf2 tf2_ros
                 tf2_eigen pcl_conversions dynamic_reconfigure diagnostic_updater
  DEPENDS OpenCV
)

# ---------------------------------------------------------------- core (no ROS)
add_library(hfsd_core
  src/core/cloud_view.cpp
  src/core/params.cpp
  src/core/param_table.cpp
  src/core/range_image.cpp
  src/core/surface_normals.cpp
  src/core/free_space_detector.cpp
  src/core/local_walk.cpp
  src/core/occupancy_grid.cpp
  src/core/obstacle_clusters.cpp
)
target_include_directories(hfsd_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> ${OpenCV_INCLUDE_DIRS})
target_include_directories(hfsd_core SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIR})
target_link_libraries(hfsd_core PUBLIC ${OpenCV_LIBS})
set_target_properties(hfsd_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# No errno from sqrt and no FP traps: lets the hot loops vectorise. Neither changes a
# result (no reassociation). No contraction into FMA either (-ffp-contract=off): the
# AVX-512F clones would otherwise fuse multiply-adds and round differently, so every clone
# and the paper mode stay bit-exact.
target_compile_options(hfsd_core PRIVATE -fno-math-errno -fno-trapping-math -ffp-contract=off)

# Each part of the package has its own fragment.
include(cmake/sim.cmake OPTIONAL)
include(cmake/tools.cmake OPTIONAL)
include(cmake/pcl.cmake OPTIONAL)
include(cmake/ros.cmake OPTIONAL)

# ---------------------------------------------------------------- tests
if(CATKIN_ENABLE_TESTING)
  include(test/tests.cmake OPTIONAL)
endif()

install(DIRECTORY include/hfsd/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(TARGETS hfsd_core
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(FILES nodelets.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
