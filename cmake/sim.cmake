# hfsd_sim: labelled synthetic LiDAR (pure C++17 + Eigen on top of hfsd_core, no ROS/PCL),
# the `hfsd_sim` command-line tool (PCL only for writing PCD files) and its tests.

add_library(hfsd_sim
  src/sim/scene.cpp
  src/sim/scenes.cpp
  src/sim/simulate.cpp
  src/sim/pack.cpp
)
target_link_libraries(hfsd_sim PUBLIC hfsd_core)
target_include_directories(hfsd_sim PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)  # "sim/..." (private headers)
set_target_properties(hfsd_sim PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The executable's target name cannot be `hfsd_sim` (the library has it); the file is.
# Debian's PCL config pulls in VTK, whose VTK::mpi target needs MPI's C component: without
# the C language enabled, configuring fails with "MPI::MPI_C ... target was not found".
if(NOT CMAKE_C_COMPILER_LOADED)
  enable_language(C)
endif()
find_package(PCL REQUIRED COMPONENTS common io)
add_executable(hfsd_sim_tool src/tools/hfsd_sim.cpp)
target_include_directories(hfsd_sim_tool SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(hfsd_sim_tool PRIVATE hfsd_sim ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})
set_target_properties(hfsd_sim_tool PROPERTIES
  OUTPUT_NAME hfsd_sim
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})

install(TARGETS hfsd_sim
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS hfsd_sim_tool RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_sim test/test_sim.cpp)
  if(TARGET test_sim)
    target_link_libraries(test_sim hfsd_sim ${GTEST_MAIN_LIBRARIES})
  endif()
endif()
