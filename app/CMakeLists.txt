add_executable(facecap
  main.cc
  command_capture.cc
  command_curvature.cc
  command_demo.cc
  command_landmarks.cc
  command_evaluate.cc
  command_reconstruct.cc
  command_register.cc
  command_select.cc
  command_synth.cc
)
target_link_libraries(facecap PRIVATE facecap_core facecap_capture facecap_select CLI11::CLI11 nlohmann_json::nlohmann_json facecap_warnings)
# The executable sits at the top of the build folder: build/facecap.
set_target_properties(facecap PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# The demo finds configs/synth/default.yaml in the source tree.
target_compile_definitions(facecap PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(facecap PRIVATE facecap_reconstruct)
target_link_libraries(facecap PRIVATE facecap_landmarks)
target_sources(facecap PRIVATE command_export.cc command_animate.cc)
target_link_libraries(facecap PRIVATE facecap_export)
target_link_libraries(facecap PRIVATE facecap_animate)
# facecap run: the stage table, session config sections, resume, report (app/pipeline.h).
add_library(facecap_pipeline pipeline.cc pipeline_stages.cc run_config.cc report.cc)
target_sources(facecap_pipeline PRIVATE report_renders.cc stage_options.cc)
target_include_directories(facecap_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_pipeline
  PUBLIC facecap_core facecap_capture facecap_reconstruct facecap_landmarks facecap_select
  PRIVATE nlohmann_json::nlohmann_json yaml-cpp facecap_warnings)
target_sources(facecap PRIVATE command_run.cc)
# The animate, evaluate-animate and export stages of the run (their options are in RunConfig).
target_link_libraries(facecap_pipeline PUBLIC facecap_animate facecap_export)
target_link_libraries(facecap PRIVATE facecap_pipeline)
# facecap retarget (animate/retarget.h).
target_sources(facecap PRIVATE command_retarget.cc)
target_link_libraries(facecap PRIVATE facecap_retarget)
# The retarget stage of the run (its options are in RunConfig).
target_sources(facecap_pipeline PRIVATE retarget_stage.cc retarget_report.cc)
target_link_libraries(facecap_pipeline PUBLIC facecap_retarget)
