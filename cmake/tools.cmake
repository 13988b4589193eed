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

# The files derived from the parameter tables (cfg/HFSD.cfg, config/hfsd.yaml, README.md's
# tables): hfsd_gen_params writes them into a source tree or checks them (target gen_params,
# ./scripts/gen_params.sh); test_params fails while a checked-in one differs.
add_library(hfsd_param_files STATIC src/tools/param_files.cpp)
target_include_directories(hfsd_param_files PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)  # "tools/..."
target_link_libraries(hfsd_param_files PUBLIC hfsd_nodelet_params hfsd_core)
add_executable(hfsd_gen_params src/tools/hfsd_gen_params.cpp)
target_link_libraries(hfsd_gen_params PRIVATE hfsd_param_files)
set_target_properties(hfsd_gen_params PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HFSD_BIN_DIR})
install(TARGETS hfsd_gen_params RUNTIME DESTINATION ${HFSD_INSTALL_BIN})
add_custom_target(gen_params COMMAND hfsd_gen_params --write ${PROJECT_SOURCE_DIR}
                  COMMENT "cfg/HFSD.cfg, config/hfsd.yaml and README.md's parameter tables from the tables" VERBATIM)
