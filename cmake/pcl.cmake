# hfsd_pcl: hfsd::FreeSpaceSegmentation<PointT>, the core as a pcl::PCLBase segmentation class
# (include/hfsd/pcl/), precompiled for the common point types; a plain CMake package config so
# projects outside catkin can find_package(hfsd CONFIG) and link hfsd::hfsd_pcl, from this
# build tree (-Dhfsd_DIR=<build dir>) or from an install (<prefix>/lib/cmake/hfsd); the
# segment_pcd example (examples/segment_pcd) and test_pcl.
# Only PCL's component libraries are linked: ${PCL_LIBRARIES} would pull in all of VTK.
if(NOT CMAKE_C_COMPILER_LOADED)
  enable_language(C)  # PCL io -> VTK -> MPI::MPI_C (see cmake/tools.cmake)
endif()
find_package(PCL REQUIRED COMPONENTS common io)

add_library(hfsd_pcl src/pcl/free_space_segmentation.cpp)
target_link_libraries(hfsd_pcl PUBLIC hfsd_core ${PCL_COMMON_LIBRARIES})
set_target_properties(hfsd_pcl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---------------------------------------------------------------- plain CMake package config
# hfsdTargets.cmake (hfsd::hfsd_core, hfsd::hfsd_pcl) + hfsdConfig.cmake, written into the build
# tree at configure time and installed into lib/cmake/hfsd. Catkin's own hfsdConfig.cmake lives
# in share/hfsd/cmake, which find_package searches after lib/cmake/hfsd, and catkin finds it
# with explicit paths, so the two do not meet.
set(HFSD_CMAKE_CONFIG_DESTINATION ${CATKIN_GLOBAL_LIB_DESTINATION}/cmake/hfsd)
install(TARGETS hfsd_core hfsd_pcl EXPORT hfsdTargets
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
  INCLUDES DESTINATION ${CATKIN_GLOBAL_INCLUDE_DESTINATION})
install(EXPORT hfsdTargets NAMESPACE hfsd:: DESTINATION ${HFSD_CMAKE_CONFIG_DESTINATION})
export(EXPORT hfsdTargets NAMESPACE hfsd:: FILE ${PROJECT_BINARY_DIR}/hfsdTargets.cmake)

# The OpenCV modules hfsd_core links (opencv_core, ...), for the config's find_dependency.
get_target_property(_hfsd_core_libs hfsd_core INTERFACE_LINK_LIBRARIES)
set(HFSD_OPENCV_COMPONENTS "")
foreach(_lib IN LISTS _hfsd_core_libs)
  if(_lib MATCHES "^opencv_(.+)$")
    list(APPEND HFSD_OPENCV_COMPONENTS ${CMAKE_MATCH_1})
  endif()
endforeach()
string(REPLACE ";" " " HFSD_OPENCV_COMPONENTS "${HFSD_OPENCV_COMPONENTS}")
configure_file(cmake/hfsdConfig.cmake.in ${PROJECT_BINARY_DIR}/hfsdConfig.cmake @ONLY)
include(CMakePackageConfigHelpers)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/hfsdConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/hfsdConfig.cmake ${PROJECT_BINARY_DIR}/hfsdConfigVersion.cmake
  DESTINATION ${HFSD_CMAKE_CONFIG_DESTINATION})

# ---------------------------------------------------------------- example (also built here)
add_executable(hfsd_segment_pcd examples/segment_pcd/segment_pcd.cpp)
target_link_libraries(hfsd_segment_pcd PRIVATE hfsd_pcl ${PCL_IO_LIBRARIES})
set_target_properties(hfsd_segment_pcd PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS hfsd_segment_pcd RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

# ---------------------------------------------------------------- tests
# test_pcl also configures and builds examples/segment_pcd as a separate CMake project against
# this build tree (find_package(hfsd CONFIG) with -Dhfsd_DIR), so `make run_tests` (CI)
# builds the example the way a user outside catkin would.
if(CATKIN_ENABLE_TESTING AND TARGET hfsd_sim)
  catkin_add_gtest(test_pcl test/test_pcl.cpp)
  if(TARGET test_pcl)
    target_link_libraries(test_pcl hfsd_pcl hfsd_sim ${PCL_IO_LIBRARIES} ${GTEST_MAIN_LIBRARIES})
    add_dependencies(test_pcl hfsd_segment_pcd)
    set(_hfsd_example_flags "")
    if(HFSD_SANITIZE)
      set(_hfsd_example_flags "-fsanitize=address,undefined -fno-omit-frame-pointer")
    endif()
    target_compile_definitions(test_pcl PRIVATE
      HFSD_CMAKE_COMMAND="${CMAKE_COMMAND}"
      HFSD_C_COMPILER="${CMAKE_C_COMPILER}"
      HFSD_CXX_COMPILER="${CMAKE_CXX_COMPILER}"
      HFSD_EXAMPLE_FLAGS="${_hfsd_example_flags}"
      HFSD_EXAMPLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}/examples/segment_pcd"
      HFSD_EXAMPLE_BINARY_DIR="${PROJECT_BINARY_DIR}/example_segment_pcd"
      HFSD_CONFIG_DIR="${PROJECT_BINARY_DIR}"
      HFSD_SEGMENT_PCD="$<TARGET_FILE:hfsd_segment_pcd>")
  endif()
endif()
