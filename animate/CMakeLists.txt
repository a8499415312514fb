# animate/: dense motion from the feature points (marker-influence weights after performance
# capture, reconstruction, evaluation against held-out performances), retargeting through the
# anthropometric landmarks, and the exporters (C3D, PC2, glTF).

# Exporters (C3D, PC2, glTF binary) and `facecap export`. tinygltf is Debian's shared library
# (libtinygltf-dev: tiny_gltf.h + libtinygltf.so, built with stb): no TINYGLTF_IMPLEMENTATION here.
find_package(TinyGLTF REQUIRED)
add_library(facecap_export
  c3d.cc
  export_stage.cc
  feature_points_file.cc
  gltf_export.cc
)
target_link_libraries(facecap_export
  PUBLIC facecap_core
  PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json facecap_warnings)

# The interpolants and the layouts made for them, on facecap_core alone: influence weights, the
# training-free RBF, the geodesic cut, sensor placement (DEIM) and rom-greedy. Below both
# facecap_select (its rom-greedy strategy, select/select_stage.cc) and facecap_animate.
add_library(facecap_interpolate
  geodesic_cut.cc
  greedy_placement.cc
  influence.cc
  rbf.cc
  sensor_placement.cc
)
target_link_libraries(facecap_interpolate
  PUBLIC facecap_core
  PRIVATE TBB::tbb facecap_warnings)

# `facecap evaluate animate` (issue 8 items 1-3), on the interpolants and select/'s strategies.
# OpenCV (the plot) stays private: no animate header includes it.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
add_library(facecap_animate
  evaluate_animate.cc
)
target_link_libraries(facecap_animate
  PUBLIC facecap_core facecap_interpolate facecap_select
  PRIVATE facecap_capture TBB::tbb nlohmann_json::nlohmann_json opencv_core opencv_imgproc
          facecap_warnings)

# `facecap animate SESSION` (animate/animate_stage.h): weights trained on the tracked take, the
# dense sequence from its own, a C3D's or another capture's feature-point trajectories.
target_sources(facecap_animate PRIVATE animate_stage.cc)
target_link_libraries(facecap_animate PRIVATE facecap_export)

# Retargeting onto another face (animate/retarget.h, issue 8 item 4): landmark warp, projection,
# transfer of the feature points' motion, the target's dense motion from the RBF.
add_library(facecap_retarget retarget.cc)
target_link_libraries(facecap_retarget
  PUBLIC facecap_core facecap_animate facecap_export
  PRIVATE facecap_landmarks facecap_reconstruct TBB::tbb nlohmann_json::nlohmann_json
          facecap_warnings)
