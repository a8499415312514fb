// libFuzzer target: facecap::ReadMesh on PLY files (ASCII and binary), then the PLY checker
// (core/ply.h) straight from memory with the point-cloud requirements (no faces needed, as for
// COLMAP's fused.ply) and ReadPlyScalars on every element without lists. See
// tests/fuzz/fuzz_input.h; corpus in tests/fuzz/corpus/ply/.
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "core/mesh_io.h"
#include "core/ply.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static facecap::fuzz::InputFile input("x.ply");
  const std::string& path = input.Write(data, size);
  try {
    facecap::MeshReadReport report;
    facecap::VertexProperties attributes;
    (void)facecap::ReadMesh(path, {}, &report, &attributes);
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);  // the expected outcome for bad input
  }
  const char* bytes = reinterpret_cast<const char*>(data);
  try {
    const facecap::PlyHeader header = facecap::ParsePlyHeader(bytes, size, path);
    facecap::PlyMeshRequirements requirements;
    requirements.faces = false;
    facecap::CheckPlyBody(bytes, size, header, path, requirements);
    for (const facecap::PlyElement& element : header.elements) {
      bool has_list = false;
      for (const auto& property : element.properties) has_list |= property.is_list;
      if (!has_list) (void)facecap::ReadPlyScalars(bytes, size, header, element.name, path);
    }
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);
  }
  return 0;
}
