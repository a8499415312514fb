# OpenCV stays out of capture's headers: camera rig IO (FileStorage) and the ChArUco board only.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d aruco videoio)

add_library(facecap_capture
  appearance.cc
  calibration.cc
  capture_stage.cc
  camera_rig.cc
  canonical_face.cc
  charuco_board.cc
  expressions.cc
  rig_renderer.cc
  session.cc
  sync.cc
  synth_session.cc
  target_face.cc
  video.cc
)
target_include_directories(facecap_capture PUBLIC ${PROJECT_SOURCE_DIR})
# Where to look for node_modules/@mediapipe/face_mesh (installed by scripts/setup.sh).
target_compile_definitions(facecap_capture PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(facecap_capture
  PUBLIC facecap_core
  PRIVATE OpenMeshTools TBB::tbb yaml-cpp nlohmann_json::nlohmann_json ${OpenCV_LIBS} facecap_warnings)
target_include_directories(facecap_capture SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# Ceres (the calibration's bundle adjustment) stays private: no capture header includes it.
find_package(Ceres REQUIRED)
target_link_libraries(facecap_capture PRIVATE Ceres::ceres)

# OpenCV for code outside this folder that checks capture against OpenCV (tests comparing with
# cv::projectPoints, ChArUco detection): find_package's imported targets are directory-scoped.
add_library(facecap_opencv INTERFACE)
target_link_libraries(facecap_opencv INTERFACE ${OpenCV_LIBS})
target_include_directories(facecap_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
