# hfsd_pcl: hfsd::FreeSpaceSegmentation<PointT>, the core as a pcl::PCLBase segmentation class
# (include/hfsd/pcl/), precompiled for the common point types, and hfsd::checkPcdFile (what a
# PCD file must pass before PCL's reader sees it; hfsd_io and segment_pcd use it); a plain CMake package config so
# projects outside catkin can find_package(hfsd CONFIG) and link hfsd::hfsd_pcl, from this
# build tree (-Dhfsd_DIR=<build dir>) or from an install (<prefix>/lib/cmake/hfsd); the
# segment_pcd example (examples/segment_pcd).
# Only PCL's component libraries are linked: ${PCL_LIBRARIES} would pull in all of VTK.
add_library(hfsd_pcl src/pcl/free_space_segmentation.cpp src/pcl/pcd_check.cpp)
target_link_libraries(hfsd_pcl PUBLIC hfsd_core ${PCL_COMMON_LIBRARIES})
set_target_properties(hfsd_pcl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---------------------------------------------------------------- plain CMake package config
# hfsdTargets.cmake (hfsd::hfsd_core, hfsd::hfsd_pcl) + hfsdConfig.cmake, written into the build
# tree at configure time and installed into lib/cmake/hfsd. Catkin's own hfsdConfig.cmake lives
# in share/hfsd/cmake, which find_package searches after lib/cmake/hfsd, and catkin finds it
# with explicit paths, so the two do not meet.
install(TARGETS hfsd_core hfsd_pcl EXPORT hfsdTargets
  ARCHIVE DESTINATION ${HFSD_INSTALL_LIB}
  LIBRARY DESTINATION ${HFSD_INSTALL_LIB}
  RUNTIME DESTINATION ${HFSD_INSTALL_BIN}
  INCLUDES DESTINATION ${HFSD_INSTALL_INCLUDE})
install(EXPORT hfsdTargets NAMESPACE hfsd:: DESTINATION ${HFSD_INSTALL_CMAKE})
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
#catkin_lint: ignore_once missing_file (write_basic_package_version_file writes it; catkin_lint does not know that command)
install(FILES ${PROJECT_BINARY_DIR}/hfsdConfig.cmake ${PROJECT_BINARY_DIR}/hfsdConfigVersion.cmake
  DESTINATION ${HFSD_INSTALL_CMAKE})

# ---------------------------------------------------------------- example (also built here)
add_executable(hfsd_segment_pcd examples/segment_pcd/segment_pcd.cpp)
target_link_libraries(hfsd_segment_pcd PRIVATE hfsd_pcl ${PCL_IO_LIBRARIES})
set_target_properties(hfsd_segment_pcd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HFSD_BIN_DIR})
install(TARGETS hfsd_segment_pcd RUNTIME DESTINATION ${HFSD_INSTALL_BIN})
