# export/: the exporters (C3D, PC2, glTF binary) and `facecap export`. tinygltf is Debian's
# shared library (libtinygltf-dev: tiny_gltf.h + libtinygltf.so, built with stb): no
# TINYGLTF_IMPLEMENTATION here.
find_package(TinyGLTF REQUIRED)
add_library(facecap_export
  c3d.cc
  export_stage.cc
  gltf_export.cc
)
target_include_directories(facecap_export PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_export
  PUBLIC facecap_core facecap_select
  PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json facecap_warnings)
