# A project outside catkin that uses hfsd through its plain CMake package config:
#   cmake -S examples/segment_pcd -B build_example -Dhfsd_DIR=<hfsd build dir or <prefix>/lib/cmake/hfsd>
#   cmake --build build_example && build_example/segment_pcd scan.pcd --out-dir /tmp
cmake_minimum_required(VERSION 3.16)
# C as well as C++: Debian's PCL io config finds VTK, whose MPI target needs the C compiler.
project(segment_pcd LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(hfsd CONFIG REQUIRED)                     # hfsd::hfsd_pcl
find_package(PCL REQUIRED COMPONENTS common io)        # for reading and writing PCD files

add_executable(segment_pcd segment_pcd.cpp)
target_link_libraries(segment_pcd PRIVATE hfsd::hfsd_pcl ${PCL_IO_LIBRARIES})
