// The .glb writer, read back with tinygltf: mesh (positions in metres, indices), one morph target
// per exported frame holding the displacement from frame 0, the weights animation, sparse
// targets, the frame stride and the node rotation.
#include "export/gltf_export.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/export/export_fixture.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

using testing::TempDir;

tinygltf::Model Load(const std::string& path) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, path)) << err;
  EXPECT_TRUE(err.empty()) << err;
  return model;
}

// The accessor's values as floats (component type FLOAT), sparse substitution applied.
std::vector<float> Floats(const tinygltf::Model& m, int index) {
  const tinygltf::Accessor& a = m.accessors[size_t(index)];
  EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
  const size_t width = a.type == TINYGLTF_TYPE_VEC3 ? 3 : 1;
  std::vector<float> out(a.count * width, 0.0f);
  if (a.bufferView >= 0) {
    const auto& view = m.bufferViews[size_t(a.bufferView)];
    std::memcpy(out.data(), &m.buffers[size_t(view.buffer)].data[view.byteOffset + a.byteOffset],
                out.size() * 4);
  }
  if (a.sparse.isSparse) {
    const auto& iv = m.bufferViews[size_t(a.sparse.indices.bufferView)];
    const auto& vv = m.bufferViews[size_t(a.sparse.values.bufferView)];
    EXPECT_EQ(a.sparse.indices.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
    const auto* idx = reinterpret_cast<const uint32_t*>(
        &m.buffers[size_t(iv.buffer)].data[iv.byteOffset + size_t(a.sparse.indices.byteOffset)]);
    const auto* val = reinterpret_cast<const float*>(
        &m.buffers[size_t(vv.buffer)].data[vv.byteOffset + size_t(a.sparse.values.byteOffset)]);
    for (int i = 0; i < a.sparse.count; ++i) {
      for (size_t c = 0; c < width; ++c) out[idx[i] * width + c] = val[size_t(i) * width + c];
    }
  }
  return out;
}

TEST(GltfExport, MeshTargetsAndAnimationReadBack) {
  TempDir dir;
  const MeshSequence s = testing::MakeBulgingSheet();
  const GlbStats stats = WriteGlb(dir.File("a.glb"), s, 1.0, 25.0);
  EXPECT_EQ(stats.num_vertices, 30);
  EXPECT_EQ(stats.num_triangles, 40);
  EXPECT_EQ(stats.num_keys, 5);
  EXPECT_EQ(stats.num_targets, 4);
  EXPECT_EQ(stats.file_bytes, std::filesystem::file_size(dir.File("a.glb")));
  const tinygltf::Model m = Load(dir.File("a.glb"));
  ASSERT_EQ(m.meshes.size(), 1u);
  const tinygltf::Primitive& p = m.meshes[0].primitives[0];
  EXPECT_EQ(p.attributes.size(), 1u);  // POSITION only: no normals, no texture coordinates
  EXPECT_EQ(p.mode, TINYGLTF_MODE_TRIANGLES);
  const std::vector<float> base = Floats(m, p.attributes.at("POSITION"));
  ASSERT_EQ(base.size(), 90u);
  for (int v = 0; v < 30; ++v) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(base[size_t(v * 3 + c)], s.Frame(0)(v, c) * 1e-3, 1e-7);  // metres
    }
  }
  const auto& pa = m.accessors[size_t(p.attributes.at("POSITION"))];
  EXPECT_NEAR(pa.maxValues[2], 0.6025, 1e-6);
  EXPECT_EQ(m.accessors[size_t(p.indices)].count, 120u);
  ASSERT_EQ(p.targets.size(), 4u);
  for (int t = 0; t < 4; ++t) {
    const std::vector<float> d = Floats(m, p.targets[size_t(t)].at("POSITION"));
    for (int v = 0; v < 30; ++v) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(base[size_t(v * 3 + c)] + d[size_t(v * 3 + c)], s.Frame(t + 1)(v, c) * 1e-3,
                    1e-7);
      }
    }
  }
  EXPECT_EQ(m.meshes[0].weights.size(), 4u);
  EXPECT_EQ(m.meshes[0].extras.Get("targetNames").Get(0).Get<std::string>(), "frame_0001");
  ASSERT_EQ(m.animations.size(), 1u);
  const auto& sampler = m.animations[0].samplers[0];
  EXPECT_EQ(sampler.interpolation, "LINEAR");
  EXPECT_EQ(m.animations[0].channels[0].target_path, "weights");
  const std::vector<float> times = Floats(m, sampler.input);
  ASSERT_EQ(times.size(), 5u);
  EXPECT_FLOAT_EQ(times[4], 4.0f / 25.0f);
  const std::vector<float> w = Floats(m, sampler.output);
  ASSERT_EQ(w.size(), 5u * 4u);
  for (int k = 0; k < 5; ++k) {
    for (int t = 0; t < 4; ++t) EXPECT_EQ(w[size_t(k * 4 + t)], k - 1 == t ? 1.0f : 0.0f);
  }
  EXPECT_TRUE(m.nodes[0].rotation.empty());
}

TEST(GltfExport, SparseTargetsDropSmallDisplacements) {
  TempDir dir;
  const MeshSequence s = testing::MakeBulgingSheet();
  GlbOptions o;
  o.sparse_epsilon_mm = 1.4;  // frame 1 moves most vertices by less than 1.4 mm
  const GlbStats stats = WriteGlb(dir.File("s.glb"), s, 1.0, 25.0, o);
  EXPECT_GE(stats.sparse_targets, 1);
  const tinygltf::Model m = Load(dir.File("s.glb"));
  const tinygltf::Primitive& p = m.meshes[0].primitives[0];
  for (int t = 0; t < 4; ++t) {
    const std::vector<float> d = Floats(m, p.targets[size_t(t)].at("POSITION"));
    for (int v = 0; v < 30; ++v) {
      const Eigen::Vector3d true_d =
          (s.Frame(t + 1).row(v) - s.Frame(0).row(v)).transpose().cast<double>() * 1e-3;
      const Eigen::Vector3d got(d[size_t(v * 3)], d[size_t(v * 3 + 1)], d[size_t(v * 3 + 2)]);
      if (true_d.norm() >= 1.4e-3) {
        EXPECT_NEAR((got - true_d).norm(), 0.0, 1e-7);
      } else {
        EXPECT_EQ(got.norm(), 0.0);
      }
    }
  }
}

TEST(GltfExport, FrameStrideKeepsTheLastFrameAndTheTiming) {
  TempDir dir;
  const MeshSequence s = testing::MakeBulgingSheet();
  GlbOptions o;
  o.frame_stride = 3;
  o.up = "-y";
  o.interpolation = "step";
  const GlbStats stats = WriteGlb(dir.File("k.glb"), s, 1.0, 30.0, o);
  EXPECT_EQ(stats.num_keys, 3);  // frames 0, 3, 4
  const tinygltf::Model m = Load(dir.File("k.glb"));
  const std::vector<float> times = Floats(m, m.animations[0].samplers[0].input);
  EXPECT_EQ(times, (std::vector<float>{0.0f, 0.1f, 4.0f / 30.0f}));
  EXPECT_EQ(m.animations[0].samplers[0].interpolation, "STEP");
  EXPECT_EQ(m.nodes[0].rotation, (std::vector<double>{1, 0, 0, 0}));
}

TEST(GltfExport, RefusesBadOptions) {
  TempDir dir;
  const MeshSequence s = testing::MakeBulgingSheet();
  GlbOptions o;
  o.frame_stride = 0;
  EXPECT_THROW(WriteGlb(dir.File("x.glb"), s, 1.0, 25.0, o), InvalidInput);
  o = {};
  o.up = "up";
  EXPECT_THROW(WriteGlb(dir.File("x.glb"), s, 1.0, 25.0, o), InvalidInput);
  EXPECT_THROW(WriteGlb(dir.File("x.glb"), s, 1.0, 0.0), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir.File("x.glb")));
}

}  // namespace
}  // namespace facecap
