# capture/: the real path's first layer: the camera rig (calibration, rig.yaml), the ChArUco
# board's geometry and its detection, session.yaml, video IO, the flash sync, `facecap capture`,
# and the renderer that draws meshes as the rig's cameras record them (the reconstruction's
# overlays, the synthetic rig). OpenCV and Ceres stay private: no capture header includes them.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d aruco videoio)
find_package(Ceres REQUIRED)

add_library(facecap_capture
  calibration.cc
  capture_stage.cc
  camera_rig.cc
  charuco_board.cc
  rig_renderer.cc
  session.cc
  shading.cc
  sync.cc
  triangulation.cc
  video.cc
)
target_include_directories(facecap_capture PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_capture
  PUBLIC facecap_core
  PRIVATE TBB::tbb yaml-cpp nlohmann_json::nlohmann_json ${OpenCV_LIBS} Ceres::ceres
          facecap_warnings)
target_include_directories(facecap_capture SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
