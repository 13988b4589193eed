# Every test of the package, registered here. With ROS: catkin's gtest and rostest macros
# (scripts/test.sh runs them through `make run_tests`); without: plain gtest executables
# registered with ctest. Tests that use ../shared/data find it through HFSD_SOURCE_DIR and
# skip with a printed reason when it is absent.

if(HFSD_WITH_ROS)
  set(HFSD_GTEST_MAIN ${GTEST_MAIN_LIBRARIES})
else()
  find_package(GTest REQUIRED)
  set(HFSD_GTEST_MAIN GTest::gtest_main)
endif()

# hfsd_gtest(name libraries...): test_<unit>.cpp here, linked with the libraries.
function(hfsd_gtest name)
  if(HFSD_WITH_ROS)
    catkin_add_gtest(${name} ${name}.cpp)
  else()
    add_executable(${name} ${name}.cpp)
    add_test(NAME ${name} COMMAND ${name})
  endif()
  target_link_libraries(${name} ${ARGN} ${HFSD_GTEST_MAIN})
  target_compile_definitions(${name} PRIVATE HFSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

# ---------------------------------------------------------------- core, simulator, tools
hfsd_gtest(test_core hfsd_core)
target_include_directories(test_core PRIVATE ${PROJECT_SOURCE_DIR}/src)  # the fused normals kernel ("core/...")
hfsd_gtest(test_params hfsd_param_files hfsd_nodelet_params hfsd_core)  # the tables against cfg, yaml, README, core checks
hfsd_gtest(test_robustness hfsd_core)    # bad input the core must survive (no valid return, huge clouds)
hfsd_gtest(test_memory hfsd_core)        # its own executable: peak RSS while a hostile cloud is refused
hfsd_gtest(test_simd hfsd_core)          # hand-written AVX-512 paths against the portable loops
target_include_directories(test_simd PRIVATE ${PROJECT_SOURCE_DIR}/src)  # internal headers ("core/...")
hfsd_gtest(test_scenes hfsd_core hfsd_sim)
hfsd_gtest(test_local hfsd_core hfsd_sim)
hfsd_gtest(test_surface hfsd_core)      # the ground's surface class (paved / terrain) and the grid's terrain choices
hfsd_gtest(test_reference hfsd_core hfsd_sim)  # method paper against the paper's equations written out
hfsd_gtest(test_threads hfsd_core hfsd_sim)    # Params::threads: same results on any number of bands
hfsd_gtest(test_alloc hfsd_core hfsd_sim)      # its own executable: it replaces the global operator new
hfsd_gtest(test_grid hfsd_core hfsd_sim)
hfsd_gtest(test_drops hfsd_core hfsd_sim hfsd_io)   # drop edges in the grid: dock, pit, stairs, ramp; road cells of real scans
hfsd_gtest(test_sim hfsd_sim)
hfsd_gtest(test_eval hfsd_eval_lib hfsd_core)
hfsd_gtest(test_sources)  # no function in src/ or include/ over 150 lines (scripts/long_functions.py)
# The file readers on bad files (test/bad_files.hpp, the fuzz seeds): one-line refusals, no
# allocation of the declared size. Its own executable: it replaces the global operator new.
hfsd_gtest(test_io hfsd_io hfsd_pcl ${PCL_IO_LIBRARIES})

# The tools' flags agree (frame spacing default, --sensor, hfsd_eval's --method error), run as
# child processes.
hfsd_gtest(test_tool_flags hfsd_sim hfsd_core)
add_dependencies(test_tool_flags hfsd_sim_tool hfsd_eval hfsd_bench hfsd_segment_pcd)
target_compile_definitions(test_tool_flags PRIVATE HFSD_SIM_TOOL="$<TARGET_FILE:hfsd_sim_tool>"
                           HFSD_EVAL="$<TARGET_FILE:hfsd_eval>" HFSD_BENCH="$<TARGET_FILE:hfsd_bench>"
                           HFSD_SEGMENT_PCD="$<TARGET_FILE:hfsd_segment_pcd>")

# Every kind of bad file (test/bad_files.hpp) through hfsd_eval, hfsd_bench and
# hfsd_segment_pcd as child processes: exit 1, one line naming the file and the problem.
hfsd_gtest(test_tool_files)
add_dependencies(test_tool_files hfsd_eval hfsd_bench hfsd_segment_pcd)
target_compile_definitions(test_tool_files PRIVATE HFSD_EVAL="$<TARGET_FILE:hfsd_eval>"
                           HFSD_BENCH="$<TARGET_FILE:hfsd_bench>" HFSD_SEGMENT_PCD="$<TARGET_FILE:hfsd_segment_pcd>")

# ---------------------------------------------------------------- PCL class and its example
# test_pcl also configures and builds examples/segment_pcd as a separate CMake project against
# this build tree (find_package(hfsd CONFIG) with -Dhfsd_DIR), as a user outside catkin would.
hfsd_gtest(test_pcl hfsd_pcl hfsd_sim ${PCL_IO_LIBRARIES})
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

if(NOT HFSD_WITH_ROS)
  return()
endif()

# ---------------------------------------------------------------- the package itself
# catkin_lint -W2 finds nothing; roslaunch --ros-args: every launch arg has a default and a doc.
hfsd_gtest(test_package)

# The nodelet's per-cloud function with recycled output messages: nothing allocated per cloud
# once sized, a held message never written, the index outputs. Its own executable: it
# replaces the global operator new and the malloc family.
hfsd_gtest(test_output_pool hfsd_ros_conversion hfsd_sim)
# splitByLabel on its own: the dense outputs' bytes and mapped x/y/z, every point size and run length.
hfsd_gtest(test_cloud_conversion hfsd_ros_conversion)
# The nodelets' tf queue on its own (no master, simulated ros::Time): a cloud released once its
# transform comes, dropped with its reason when older than tf keeps, after the timeout, from a full queue.
hfsd_gtest(test_tf_queue hfsd_ros_conversion)

# ---------------------------------------------------------------- rostest integration tests
find_package(rostest REQUIRED)
find_package(rosgraph_msgs REQUIRED)  # /rosout records (ros/ros_test_util.hpp)

# hfsd_rostest(name launch sources... [NEEDS targets...]): a gtest run by rostest from ros/<launch>.
function(hfsd_rostest name launch)
  cmake_parse_arguments(R "" "" "SOURCES;NEEDS" ${ARGN})
  add_rostest_gtest(${name} ros/${launch} ${R_SOURCES})
  target_link_libraries(${name} hfsd_ros_conversion hfsd_core ${catkin_LIBRARIES})
  target_include_directories(${name} SYSTEM PRIVATE ${rosgraph_msgs_INCLUDE_DIRS})
  add_dependencies(${name} ${R_NEEDS})
endfunction()

# In one process: nodelet::Loader in the test executable (zero-copy, lazy, tf, bad clouds,
# dynamic_reconfigure, two instances).
hfsd_rostest(test_ros_nodelet nodelet.test SOURCES ros/test_nodelet.cpp ros/test_clouds.cpp
             NEEDS hfsd_nodelet ${PROJECT_NAME}_gencfg)
target_link_libraries(test_ros_nodelet hfsd_sim)  # a simulated hall for `labelled`, the dock for drop_edges
# use_sim_time and a clock jumping back (a looping rosbag), in-process.
hfsd_rostest(test_ros_time_jump time_jump.test SOURCES ros/test_time_jump.cpp ros/test_clouds.cpp NEEDS hfsd_nodelet)
# Soak: 10,000 clouds, 100 load/unload cycles, a 4-thread manager with two instances, in-process.
hfsd_rostest(test_ros_soak soak.test SOURCES ros/test_soak.cpp ros/test_clouds.cpp NEEDS hfsd_nodelet)
# The tf queue: tf 0.3 s late blocks no thread of a 2-thread manager (another nodelet keeps
# its 50 Hz); a full queue drops the oldest cloud, counted. In-process.
hfsd_rostest(test_ros_tf_filter tf_filter.test SOURCES ros/test_tf_filter.cpp ros/test_clouds.cpp NEEDS hfsd_nodelet)
# Recycled output messages: messages an in-process subscriber keeps (zero-copy) while 100 more
# clouds pass are never written again. In-process.
hfsd_rostest(test_ros_pool pool.test SOURCES ros/test_pool.cpp ros/test_clouds.cpp NEEDS hfsd_nodelet)
# hfsd_replay and hfsd_demo_monitor as child processes: --help, unknown arguments (also of
# hfsd_node, hfsd_label_view, hfsd_manager_check), a failure
# named on stderr with exit 1, demo.launch ending when the replay dies.
hfsd_rostest(test_ros_executables executables.test SOURCES ros/test_executables.cpp
             NEEDS hfsd_nodelet hfsd_replay hfsd_demo_monitor hfsd_node hfsd_label_view hfsd_manager_check)
target_compile_definitions(test_ros_executables PRIVATE HFSD_REPLAY="$<TARGET_FILE:hfsd_replay>"
                           HFSD_DEMO_MONITOR="$<TARGET_FILE:hfsd_demo_monitor>" HFSD_NODE="$<TARGET_FILE:hfsd_node>"
                           HFSD_LABEL_VIEW="$<TARGET_FILE:hfsd_label_view>"
                           HFSD_MANAGER_CHECK="$<TARGET_FILE:hfsd_manager_check>" HFSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# `rosrun hfsd <exe> --help` through the real rosrun (Debian's /usr/bin/rosrun) for every
# executable, in the environment of `source devel/setup.bash`: exit 0, the usage, this build's file.
catkin_add_gtest(test_rosrun ros/test_rosrun.cpp)
add_dependencies(test_rosrun hfsd_node hfsd_replay hfsd_sim_tool hfsd_eval hfsd_bench hfsd_segment_pcd
                 hfsd_label_view hfsd_manager_check hfsd_demo_monitor)
target_compile_definitions(test_rosrun PRIVATE HFSD_NODE="$<TARGET_FILE:hfsd_node>"
  HFSD_REPLAY="$<TARGET_FILE:hfsd_replay>" HFSD_SIM="$<TARGET_FILE:hfsd_sim_tool>" HFSD_EVAL="$<TARGET_FILE:hfsd_eval>"
  HFSD_BENCH="$<TARGET_FILE:hfsd_bench>" HFSD_SEGMENT_PCD="$<TARGET_FILE:hfsd_segment_pcd>"
  HFSD_LABEL_VIEW="$<TARGET_FILE:hfsd_label_view>" HFSD_MANAGER_CHECK="$<TARGET_FILE:hfsd_manager_check>"
  HFSD_DEMO_MONITOR="$<TARGET_FILE:hfsd_demo_monitor>")
if(HFSD_SANITIZE)
  target_compile_definitions(test_rosrun PRIVATE HFSD_SANITIZE_BUILD)
endif()
# `rostopic echo -n1` (the real rostopic, a child process) of every output of the nodelet and
# of /diagnostics: demo.launch's replay of the simulated dock, the nodelet in its own manager.
hfsd_rostest(test_ros_echo echo.test SOURCES ros/test_echo.cpp NEEDS hfsd_nodelet hfsd_replay)
# Through launch files: a manager process with two instances fed by hfsd_replay.
hfsd_rostest(test_ros_outputs manager.test SOURCES ros/test_outputs.cpp NEEDS hfsd_nodelet hfsd_replay)
# hfsd_node (the nodelet in its own process, no manager): private parameters and remappings
# reach the nodelet; ground/obstacles arrive for the replayed clouds.
add_rostest(ros/node.test DEPENDENCIES test_ros_outputs hfsd_node hfsd_nodelet hfsd_replay)
# hfsd_label_view (the taller label image the rviz configs show): rows repeated, lazy, bad input.
hfsd_rostest(test_ros_label_view label_view.test SOURCES ros/test_label_view.cpp NEEDS hfsd_label_view)
# launch/dual_ouster.launch on the simulated hall: the fused free_space_grid holds both
# sensors' grids; obstacle_clusters arrive.
hfsd_rostest(test_ros_grid dual_grid.test SOURCES ros/test_grid_outputs.cpp NEEDS hfsd_nodelet hfsd_replay)
# launch/pcl_chain.launch: pcl/VoxelGrid in the detector's manager, on obstacles. Debian's
# pcl_ros plugin file names lib/libpcl_ros_*, its libraries are in the multiarch folder, so
# pluginlib (which looks in <each CMAKE_PREFIX_PATH>/lib) cannot load them as shipped: links
# in the devel space's lib/ (on CMAKE_PREFIX_PATH after sourcing devel/setup.bash) fix that
# inside the build tree.
find_library(HFSD_PCL_ROS_FILTERS_LIB pcl_ros_filters)
if(HFSD_PCL_ROS_FILTERS_LIB AND EXISTS "${HFSD_PCL_ROS_FILTERS_LIB}")
  get_filename_component(_pcl_ros_lib_dir ${HFSD_PCL_ROS_FILTERS_LIB} DIRECTORY)
  file(GLOB _pcl_ros_libs ${_pcl_ros_lib_dir}/libpcl_ros_*.so)
  file(MAKE_DIRECTORY ${CATKIN_DEVEL_PREFIX}/lib)
  foreach(_lib ${_pcl_ros_libs})
    get_filename_component(_name ${_lib} NAME)
    if(NOT EXISTS ${CATKIN_DEVEL_PREFIX}/lib/${_name})
      file(CREATE_LINK ${_lib} ${CATKIN_DEVEL_PREFIX}/lib/${_name} SYMBOLIC)
    endif()
  endforeach()
  hfsd_rostest(test_ros_pcl_chain pcl_chain.test SOURCES ros/test_pcl_chain.cpp NEEDS hfsd_nodelet hfsd_replay)
  # pcl/ExtractIndices in the detector's manager on the input cloud and ground_indices: its
  # output is the ground cloud.
  hfsd_rostest(test_ros_extract_indices extract_indices.test SOURCES ros/test_extract_indices.cpp
               NEEDS hfsd_nodelet hfsd_replay)
else()
  set(_reason "libpcl_ros_filters not found (Debian: libpcl-ros-dev)")
  message(WARNING "${_reason}: the pcl_chain and extract_indices rostests are not built; test_skipped_pcl_ros "
                  "reports them as skipped")
  # Two skipped test cases in the closing count of scripts/test.sh, with the reason.
  hfsd_gtest(test_skipped_pcl_ros)
  target_compile_definitions(test_skipped_pcl_ros PRIVATE HFSD_SKIP_REASON="${_reason}")
endif()
# A replay of a real Ouster PCD ($(find hfsd)/../shared/data; skipped with a message without it).
add_rostest(ros/ouster_replay.test DEPENDENCIES test_ros_outputs hfsd_nodelet hfsd_replay)
