# landmarks/: anthropometric landmarks (above all the inner eye corners) and the scale of the
# mesh: 2D landmarks per view (dlib's HOG detector and 68-point model), multi-view triangulation
# snapped onto the tracked mesh, the mesh-only geometric fallback, mm per unit from the
# intercanthal width. dlib stays private and inside face_detector.cc: no landmarks header
# includes it.
find_package(dlib REQUIRED)

add_library(facecap_landmarks
  face_detector.cc
  mesh_landmarks.cc
  landmarks_stage.cc
  multiview_landmarks.cc
)
target_include_directories(facecap_landmarks PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_landmarks
  PUBLIC facecap_core facecap_capture
  PRIVATE dlib::dlib TBB::tbb nlohmann_json::nlohmann_json facecap_warnings)
