# reconstruct/: from synchronized, calibrated footage to one tracked mesh sequence (COLMAP
# workspace and tools, OpenCV dense stereo, cleanup of the reference frame's mesh, tracking into
# one topology, non-rigid registration of independently meshed frames). OpenCV stays private:
# no reconstruct header includes it.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d video)
find_package(SQLite3 REQUIRED)  # reading COLMAP's database.db (feature_matching.cc)

add_library(facecap_reconstruct
  colmap_dense.cc
  colmap_model.cc
  colmap_runner.cc
  evaluate_reconstruct.cc
  feature_matching.cc
  mesh_cleanup.cc
  reconstruct_stage.cc
  register.cc
  rig_check.cc
  stereo.cc
  tracking.cc
)
target_include_directories(facecap_reconstruct PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_reconstruct
  PUBLIC facecap_core facecap_capture
  PRIVATE OpenMeshTools TBB::tbb SQLite::SQLite3 ${OpenCV_LIBS} facecap_warnings)
target_include_directories(facecap_reconstruct SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
