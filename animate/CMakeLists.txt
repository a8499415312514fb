# animate/: dense motion from the feature points (`facecap animate`: marker-influence weights
# trained on a take, the dense sequence from feature-point trajectories), `facecap evaluate
# animate` (the interpolants and select/'s strategies on held-out performances), and retargeting
# onto another face through the anthropometric landmarks. OpenCV (the plot) stays private.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
add_library(facecap_animate
  animate_stage.cc
  evaluate_animate.cc
  retarget.cc
)
target_include_directories(facecap_animate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_animate
  PUBLIC facecap_core facecap_interpolate facecap_select facecap_export
  PRIVATE facecap_capture facecap_landmarks facecap_reconstruct TBB::tbb
          nlohmann_json::nlohmann_json opencv_core opencv_imgproc facecap_warnings)
