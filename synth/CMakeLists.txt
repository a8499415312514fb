# synth/: the synthetic capture rig with exact ground truth (`facecap synth`): the canonical face
# and its expressions, the skin, the target faces for retargeting, the calibration board's
# trajectory, and the session writer. Beside reconstruct/ and landmarks/, never below them: only
# app/, the tests and the benchmarks use it.
add_library(facecap_synth
  appearance.cc
  calibration_trajectory.cc
  canonical_face.cc
  expression_fields.cc
  expression_geometry.cc
  expressions.cc
  synth_session.cc
  target_face.cc
  timelines.cc
)
target_include_directories(facecap_synth PUBLIC ${PROJECT_SOURCE_DIR})
# Where to look for node_modules/@mediapipe/face_mesh (installed by scripts/setup.sh).
target_compile_definitions(facecap_synth PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(facecap_synth
  PUBLIC facecap_core facecap_capture
  PRIVATE OpenMeshTools TBB::tbb yaml-cpp nlohmann_json::nlohmann_json facecap_warnings)
