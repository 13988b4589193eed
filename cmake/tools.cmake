# Tools on top of the core: hfsd_eval (accuracy on labelled scans), hfsd_bench (stage timing)
# and their small library hfsd_eval_lib. PCL is used here only (never in hfsd_core).
add_library(hfsd_eval_lib STATIC
  src/tools/eval/metrics.cpp
  src/tools/eval/frame.cpp
  src/tools/eval/sim_frame.cpp
  src/tools/eval/ransac_baseline.cpp
  src/tools/eval/birds_eye.cpp
  src/tools/eval/tool_params.cpp
  src/tools/eval/cli.cpp
  src/tools/eval/breakdown.cpp
)
hfsd_part_headers(hfsd_eval_lib tools/eval)  # "tools/eval/..."
target_include_directories(hfsd_eval_lib SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(hfsd_eval_lib PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(hfsd_eval_lib PUBLIC hfsd_core hfsd_io ${OpenCV_LIBS} PRIVATE
  ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES} ${PCL_SAMPLE_CONSENSUS_LIBRARIES} ${PCL_SEGMENTATION_LIBRARIES})
set_target_properties(hfsd_eval_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Simulated inputs (--sim) for both tools.
target_link_libraries(hfsd_eval_lib PUBLIC hfsd_sim)  # tools/eval/frame.hpp names sim/defaults.hpp

foreach(tool hfsd_eval hfsd_bench)
  add_executable(${tool} src/tools/${tool}.cpp)
  target_link_libraries(${tool} PRIVATE hfsd_eval_lib hfsd_core ${OpenCV_LIBS})
  set_target_properties(${tool} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HFSD_BIN_DIR})
  install(TARGETS ${tool} RUNTIME DESTINATION ${HFSD_INSTALL_BIN})
endforeach()
