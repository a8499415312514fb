find_package(PNG REQUIRED)

add_library(facecap_core
  curvature.cc
  curvature_stage.cc
  files.cc
  geometry.cc
  image.cc
  json_file.cc
  landmarks_file.cc
  log.cc
  mesh.cc
  mesh_check.cc
  mesh_io.cc
  option_json.cc
  option_table.cc
  output_folder.cc
  ply.cc
  process.cc
  render.cc
  rigid.cc
  sequence.cc
  session_layout.cc
  session_lock.cc
  stats.cc
  surface_locator.cc
  synthetic_surfaces.cc
  yaml_config.cc
)
target_include_directories(facecap_core PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(facecap_core PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_definitions(facecap_core PUBLIC _USE_MATH_DEFINES)
target_link_libraries(facecap_core
  PUBLIC Eigen3::Eigen OpenMeshCore yaml-cpp
  PRIVATE TBB::tbb PNG::PNG nlohmann_json::nlohmann_json facecap_warnings)
