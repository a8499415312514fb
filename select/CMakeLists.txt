# Ceres (the range-of-motion curve fit) stays private: no select header includes it.
find_package(Ceres REQUIRED)

add_library(facecap_select
  feature_points_file.cc
  hk_classification.cc
  motion.cc
  range_of_motion.cc
  sequence_analysis.cc
  segmentation.cc
  selection.cc
  selection_picture.cc
  select_stage.cc
)
# facecap_interpolate (interpolate/): the rom-greedy strategy's layout and interpolant (select_stage.h
# holds its options).
target_link_libraries(facecap_select
  PUBLIC facecap_core facecap_interpolate
  PRIVATE TBB::tbb nlohmann_json::nlohmann_json Ceres::ceres facecap_warnings)
