# Tools on top of the core: hfsd_eval (accuracy on labelled scans), hfsd_bench (stage timing)
# and their small library hfsd_eval_lib. PCL is used here only (never in hfsd_core).
# PCL's config finds VTK, whose VTK::mpi target needs MPI::MPI_C, which FindMPI only makes with
# the C language enabled (the project is CXX only): without it, configuring fails.
if(NOT CMAKE_C_COMPILER_LOADED)
  enable_language(C)
endif()
find_package(PCL REQUIRED COMPONENTS common io sample_consensus segmentation)

add_library(hfsd_eval_lib STATIC
  src/tools/eval/kitti_io.cpp
  src/tools/eval/metrics.cpp
  src/tools/eval/frame.cpp
  src/tools/eval/sim_frame.cpp
  src/tools/eval/ransac_baseline.cpp
  src/tools/eval/birds_eye.cpp
  src/tools/eval/stage_timer.cpp
  src/tools/eval/tool_params.cpp
  src/tools/eval/cli.cpp
  src/tools/eval/breakdown.cpp
)
target_include_directories(hfsd_eval_lib PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_include_directories(hfsd_eval_lib SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(hfsd_eval_lib PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(hfsd_eval_lib PUBLIC hfsd_core ${OpenCV_LIBS} PRIVATE
  ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES} ${PCL_SAMPLE_CONSENSUS_LIBRARIES} ${PCL_SEGMENTATION_LIBRARIES})
set_target_properties(hfsd_eval_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(TARGET hfsd_sim)
  # Simulated inputs (--sim) for both tools.
  target_link_libraries(hfsd_eval_lib PRIVATE hfsd_sim)
  target_compile_definitions(hfsd_eval_lib PRIVATE HFSD_HAVE_SIM=1)
endif()

foreach(tool hfsd_eval hfsd_bench)
  add_executable(${tool} src/tools/${tool}.cpp)
  target_link_libraries(${tool} PRIVATE hfsd_eval_lib hfsd_core ${OpenCV_LIBS})
  set_target_properties(${tool} PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
  install(TARGETS ${tool} RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
endforeach()

if(CATKIN_ENABLE_TESTING)
  catkin_add_gtest(test_eval test/test_eval.cpp)
  if(TARGET test_eval)
    target_link_libraries(test_eval hfsd_eval_lib hfsd_core ${GTEST_MAIN_LIBRARIES})
    # The shared data set lives next to the project: ${HFSD_SOURCE_DIR}/../shared/data.
    target_compile_definitions(test_eval PRIVATE HFSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
endif()
