cmake_minimum_required(VERSION 3.16)
# C as well as C++: Debian's PCL config finds VTK, whose VTK::mpi target needs MPI::MPI_C.
# catkin_lint -W2 (checked by test/test_package.cpp) reports nothing with these left out:
#  uninstalled_script: scripts/ holds the build, test and demo scripts, run from the source tree;
#  literal_project_name: target names stay literal (hfsd_core is also hfsd::hfsd_core outside catkin);
#  unsorted_list: sources and dependencies are listed in build order, not alphabetically;
#  global_var_collision: the HFSD_* options and the default CMAKE_BUILD_TYPE are meant to be global;
#catkin_lint: ignore uninstalled_script literal_project_name unsorted_list global_var_collision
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

# ROS is optional: without it the core, the PCL class, the simulator and the tools build
# with their tests (cmake -S . -B b -DHFSD_WITH_ROS=OFF; ctest --test-dir b).
#catkin_lint: ignore_once missing_required
find_package(catkin QUIET)
option(HFSD_WITH_ROS "Build the ROS nodelets, hfsd_replay and the rostests (needs catkin)" ${catkin_FOUND})
option(HFSD_WITH_PYTHON "Build the Python module hfsd (pybind11; cmake/python.cmake)" ON)
set(HFSD_ROS_COMPONENTS roscpp nodelet nodelet_topic_tools pluginlib std_msgs geometry_msgs sensor_msgs nav_msgs
                        visualization_msgs pcl_msgs tf2 tf2_ros tf2_eigen message_filters pcl_conversions dynamic_reconfigure diagnostic_updater)

# Every dependency found once, here.
if(HFSD_WITH_ROS)
  find_package(catkin REQUIRED COMPONENTS ${HFSD_ROS_COMPONENTS})
endif()
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Eigen3 REQUIRED)
find_package(PCL REQUIRED COMPONENTS common io sample_consensus segmentation)

if(HFSD_WITH_ROS)
  if(HFSD_WITH_PYTHON)
    # setup.py: the Python package hfsd (python/hfsd) in the devel space, where
    # dynamic_reconfigure puts hfsd.cfg; before generate_dynamic_reconfigure_options().
    catkin_python_setup()
  endif()
  # dynamic_reconfigure must generate before catkin_package() (cfg/HFSD.cfg -> hfsd/HFSDConfig.h).
  generate_dynamic_reconfigure_options(cfg/HFSD.cfg)
  catkin_package(
    INCLUDE_DIRS include
    LIBRARIES hfsd_core hfsd_pcl
    CATKIN_DEPENDS ${HFSD_ROS_COMPONENTS}
    DEPENDS OpenCV)
  set(HFSD_BIN_DIR ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})  # where rosrun finds them
  set(HFSD_INSTALL_BIN ${CATKIN_PACKAGE_BIN_DESTINATION})
  set(HFSD_INSTALL_LIB ${CATKIN_PACKAGE_LIB_DESTINATION})
  set(HFSD_INSTALL_INCLUDE ${CATKIN_GLOBAL_INCLUDE_DESTINATION})
  set(HFSD_INSTALL_SHARE ${CATKIN_PACKAGE_SHARE_DESTINATION})
  set(HFSD_INSTALL_CMAKE ${CATKIN_GLOBAL_LIB_DESTINATION}/cmake/hfsd)
else()
  #catkin_lint: skip
  # (the plain CMake build below is not catkin's: catkin_lint reads both branches in turn)
  include(GNUInstallDirs)
  option(HFSD_BUILD_TESTS "Build the unit tests (ctest)" ON)
  set(HFSD_BIN_DIR ${PROJECT_BINARY_DIR}/bin)
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${HFSD_BIN_DIR})
  set(HFSD_INSTALL_BIN ${CMAKE_INSTALL_BINDIR})
  set(HFSD_INSTALL_LIB ${CMAKE_INSTALL_LIBDIR})
  set(HFSD_INSTALL_INCLUDE ${CMAKE_INSTALL_INCLUDEDIR})
  set(HFSD_INSTALL_SHARE ${CMAKE_INSTALL_DATADIR}/hfsd)
  set(HFSD_INSTALL_CMAKE ${CMAKE_INSTALL_LIBDIR}/cmake/hfsd)
endif()

# Only include/hfsd is public. Each library below builds one part of src/ and sees its own
# headers only; its users in the package see that part's headers ("io/...", "sim/...") and
# nothing else of src/: hfsd_part_headers(target part) gives `target` a folder in the build
# tree that holds src/<part> alone (a link), as its include directory.
function(hfsd_part_headers target part)
  set(dir ${PROJECT_BINARY_DIR}/part_include/${target})
  get_filename_component(parent ${dir}/${part} DIRECTORY)
  file(MAKE_DIRECTORY ${parent})
  if(NOT EXISTS ${dir}/${part})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/src/${part} ${dir}/${part} SYMBOLIC)
  endif()
  get_target_property(type ${target} TYPE)
  if(type STREQUAL INTERFACE_LIBRARY)
    target_include_directories(${target} INTERFACE $<BUILD_INTERFACE:${dir}>)
  else()
    target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${dir}>)
  endif()
endfunction()

# ---------------------------------------------------------------- core (no ROS)
add_library(hfsd_core
  src/core/cloud_view.cpp
  src/core/params.cpp
  src/core/param_table.cpp
  src/core/range_image.cpp
  src/core/surface_normals.cpp
  src/core/detector.cpp
  src/core/paper_method.cpp
  src/core/local_method.cpp
  src/core/consensus.cpp
  src/core/slope_terrain.cpp
  src/core/shared_points.cpp
  src/core/local_walk.cpp
  src/core/surface_class.cpp
  src/core/occupancy_grid.cpp
  src/core/grid_rays.cpp
  src/core/obstacle_clusters.cpp
  src/core/stage_times.cpp
)
# OpenCV's include directories come with its imported targets (${OpenCV_LIBS}).
target_include_directories(hfsd_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
# Its internal headers sit next to its sources (src/core/*.hpp, included as "simd.hpp"): no
# include directory of src/ at all.
target_include_directories(hfsd_core SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIR})
target_link_libraries(hfsd_core PUBLIC ${OpenCV_LIBS})
set_target_properties(hfsd_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# No errno from sqrt and no FP traps: lets the hot loops vectorise. Neither changes a
# result (no reassociation). No contraction into FMA either (-ffp-contract=off): the
# AVX-512F clones would otherwise fuse multiply-adds and round differently, so every clone
# and the paper mode stay bit-exact.
target_compile_options(hfsd_core PRIVATE -fno-math-errno -fno-trapping-math -ffp-contract=off)

# The core's SIMD helpers (src/core/simd.hpp: target_clones, AVX2 / AVX-512 paths) for the
# parts that need them: "core/simd.hpp" and no other header of the core.
add_library(hfsd_simd INTERFACE)
hfsd_part_headers(hfsd_simd core/simd.hpp)
target_link_libraries(hfsd_core PRIVATE $<BUILD_INTERFACE:hfsd_simd>)
# The ROS layer's parameter rows (src/ros/nodelet_params.*: the wrapper's, the fusion
# nodelet's), plain C++: the nodelets, hfsd_node, the generator of the derived files and the
# tests use them, with or without catkin.
add_library(hfsd_nodelet_params STATIC src/ros/nodelet_params.cpp)
hfsd_part_headers(hfsd_nodelet_params ros)  # "ros/..."
target_link_libraries(hfsd_nodelet_params PUBLIC hfsd_core)
set_target_properties(hfsd_nodelet_params PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ROS-free reading and writing (KITTI .bin/.label, PCD, packed points), private headers src/io/*.hpp.
add_library(hfsd_io STATIC src/io/points.cpp src/io/kitti.cpp src/io/pcd.cpp)
hfsd_part_headers(hfsd_io io)  # "io/..."
target_include_directories(hfsd_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(hfsd_io PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(hfsd_io PUBLIC hfsd_core PRIVATE hfsd_pcl ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})
set_target_properties(hfsd_io PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Each part of the package has its own fragment (paths relative to this directory).
include(cmake/sim.cmake)
include(cmake/tools.cmake)
include(cmake/pcl.cmake)
if(HFSD_WITH_PYTHON)
  include(cmake/python.cmake)
endif()
if(HFSD_WITH_ROS)
  include(cmake/ros.cmake)
endif()

# ---------------------------------------------------------------- install
install(DIRECTORY include/hfsd DESTINATION ${HFSD_INSTALL_INCLUDE})
if(HFSD_WITH_ROS)
  install(FILES nodelets.xml DESTINATION ${HFSD_INSTALL_SHARE})
  install(DIRECTORY launch config rviz cfg DESTINATION ${HFSD_INSTALL_SHARE})
endif()

# ---------------------------------------------------------------- tests
# CATKIN_ENABLE_TESTING spelt out: catkin_lint checks that tests sit inside such a condition.
if((HFSD_WITH_ROS AND CATKIN_ENABLE_TESTING) OR (NOT HFSD_WITH_ROS AND HFSD_BUILD_TESTS))
  if(NOT HFSD_WITH_ROS)
    enable_testing()
  endif()
  add_subdirectory(test)
  if(HFSD_WITH_ROS)
    # roslaunch-check on every launch file: XML, packages and node types found, declared deps.
    find_package(roslaunch REQUIRED)
    roslaunch_add_file_check(launch)
  endif()
endif()
