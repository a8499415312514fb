# pipeline/: `facecap run`: the stage table, session.yaml's stage sections (RunConfig), the
# shared CLI options of the stages, resume by fingerprints, the staging folders, the report stage.
add_library(facecap_pipeline
  pipeline.cc
  pipeline_stages.cc
  retarget_stage.cc
  run_config.cc
  stage_options.cc
)
target_include_directories(facecap_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_pipeline
  PUBLIC facecap_core facecap_capture facecap_reconstruct facecap_landmarks facecap_select
         facecap_export facecap_animate facecap_report
  PRIVATE nlohmann_json::nlohmann_json yaml-cpp facecap_warnings)
