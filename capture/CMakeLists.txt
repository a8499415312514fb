add_library(facecap_capture
  canonical_face.cc
)
target_include_directories(facecap_capture PUBLIC ${PROJECT_SOURCE_DIR})
# Where to look for node_modules/@mediapipe/face_mesh (installed by scripts/setup.sh).
target_compile_definitions(facecap_capture PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(facecap_capture
  PUBLIC facecap_core
  PRIVATE OpenMeshTools TBB::tbb facecap_warnings)
