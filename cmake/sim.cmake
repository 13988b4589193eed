# hfsd_sim: labelled synthetic LiDAR (pure C++17 + Eigen on top of hfsd_core and hfsd_io, no
# ROS; its headers are private, src/sim/*.hpp) and the `hfsd_sim` command-line tool. Static: the tools and tests link it, nothing installed depends on it.
add_library(hfsd_sim STATIC
  src/sim/scene.cpp
  src/sim/scenes.cpp
  src/sim/simulate.cpp
  src/sim/pack.cpp
)
target_link_libraries(hfsd_sim PUBLIC hfsd_core hfsd_io)
hfsd_part_headers(hfsd_sim sim)  # "sim/..."
set_target_properties(hfsd_sim PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The executable's target name cannot be `hfsd_sim` (the library has it); the file is.
add_executable(hfsd_sim_tool src/tools/hfsd_sim.cpp)
target_include_directories(hfsd_sim_tool SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(hfsd_sim_tool PRIVATE hfsd_sim hfsd_io)
set_target_properties(hfsd_sim_tool PROPERTIES OUTPUT_NAME hfsd_sim RUNTIME_OUTPUT_DIRECTORY ${HFSD_BIN_DIR})
install(TARGETS hfsd_sim_tool RUNTIME DESTINATION ${HFSD_INSTALL_BIN})
