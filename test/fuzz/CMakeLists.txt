# libFuzzer harnesses (scripts/fuzz.sh builds this with clang; not part of the catkin build).
# The core, the PointCloud2 conversion, the detector nodelet's per-cloud functions and the file
# readers (src/io, hfsd::checkPcd) are compiled here again with coverage instrumentation and
# ASan + UBSan; OpenCV, PCL and the ROS libraries (gcc-built, libstdc++ like clang's default)
# are used as installed.
cmake_minimum_required(VERSION 3.16)
# C as well as C++: Debian's PCL io config finds VTK, whose MPI target needs the C compiler.
project(hfsd_fuzz C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz harnesses need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
endif()

find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(Eigen3 REQUIRED)
find_package(PCL REQUIRED COMPONENTS common io)
set(HFSD_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
file(GLOB HFSD_CORE_SOURCES ${HFSD_ROOT}/src/core/*.cpp)

# Every UBSan finding aborts (libFuzzer then reports it with the input).
# HFSD_FUZZ_COVERAGE: source-based coverage instead of the sanitizers, to measure which lines
# the corpus reaches (scripts/fuzz.sh --coverage).
option(HFSD_FUZZ_COVERAGE "Build the harnesses with coverage mapping instead of sanitizers" OFF)
if(HFSD_FUZZ_COVERAGE)
  set(SANITIZE -fprofile-instr-generate -fcoverage-mapping)
  add_link_options(-fprofile-instr-generate)
else()
  set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
endif()

# The nodelet's functions without a node (no dynamic_reconfigure, no catkin build needed).
set(HFSD_ROS_SOURCES cloud_conversion.cpp grid_conversion.cpp nodelet_settings.cpp nodelet_params.cpp nodelet_outputs.cpp
                     nodelet_cloud.cpp)
list(TRANSFORM HFSD_ROS_SOURCES PREPEND ${HFSD_ROOT}/src/ros/)
add_library(hfsd_core_fuzz STATIC ${HFSD_CORE_SOURCES} ${HFSD_ROS_SOURCES})
target_include_directories(hfsd_core_fuzz PUBLIC ${HFSD_ROOT}/include ${HFSD_ROOT}/src ${OpenCV_INCLUDE_DIRS})
target_include_directories(hfsd_core_fuzz SYSTEM PUBLIC ${EIGEN3_INCLUDE_DIR})
# The same math flags as the real build (CMakeLists.txt), so the fuzzed code is that code.
target_compile_options(hfsd_core_fuzz PRIVATE -fno-math-errno -fno-trapping-math)
target_compile_options(hfsd_core_fuzz PUBLIC ${SANITIZE} -fsanitize=fuzzer-no-link)
target_link_libraries(hfsd_core_fuzz PUBLIC ${OpenCV_LIBS} roscpp_serialization rostime)
if(NOT HFSD_FUZZ_COVERAGE)
  target_link_options(hfsd_core_fuzz PUBLIC -fsanitize=address,undefined)
endif()

# The file readers: KITTI .bin/.label, PCD (hfsd::checkPcd, then PCL's reader).
add_library(hfsd_io_fuzz STATIC ${HFSD_ROOT}/src/io/points.cpp ${HFSD_ROOT}/src/io/kitti.cpp ${HFSD_ROOT}/src/io/pcd.cpp
                                ${HFSD_ROOT}/src/pcl/pcd_check.cpp)
target_include_directories(hfsd_io_fuzz SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(hfsd_io_fuzz PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(hfsd_io_fuzz PUBLIC hfsd_core_fuzz PRIVATE ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})

foreach(harness detector cloud_msg wire pcd kitti)
  add_executable(fuzz_${harness} fuzz_${harness}.cpp)
  target_link_libraries(fuzz_${harness} PRIVATE hfsd_core_fuzz)
  target_link_options(fuzz_${harness} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_pcd PRIVATE hfsd_io_fuzz)
target_link_libraries(fuzz_kitti PRIVATE hfsd_io_fuzz)

# Plain programs that write the seed corpus (corpus/ is committed; these document it).
add_executable(make_seeds make_seeds.cpp)
target_link_libraries(make_seeds PRIVATE roscpp_serialization rostime)
add_executable(make_file_seeds make_file_seeds.cpp)
target_include_directories(make_file_seeds SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(make_file_seeds PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(make_file_seeds PRIVATE ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})
