# app/: the facecap executable: main.cc (the command table and the error boundary) and one
# command_*.cc per command, each parsing its flags and calling a stage. It sits at the top of the
# build folder: build/facecap.
add_executable(facecap
  main.cc
  command_animate.cc
  command_capture.cc
  command_curvature.cc
  command_demo.cc
  command_evaluate.cc
  command_export.cc
  command_landmarks.cc
  command_reconstruct.cc
  command_register.cc
  command_retarget.cc
  command_run.cc
  command_select.cc
  command_synth.cc
)
target_link_libraries(facecap PRIVATE facecap_pipeline facecap_synth CLI11::CLI11
  nlohmann_json::nlohmann_json facecap_warnings)
set_target_properties(facecap PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# The demo finds configs/synth/default.yaml in the source tree.
target_compile_definitions(facecap PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
