#include "export/gltf_export.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include "core/error.h"
#include "core/files.h"

namespace facecap {

namespace {

// One binary buffer; every view starts on a 4-byte boundary (glTF's alignment rule for floats).
class BufferBuilder {
 public:
  explicit BufferBuilder(tinygltf::Model* model) : model_(model) {}

  // Appends bytes as a new buffer view; target 0 = none (sparse data, animation data).
  int View(const void* data, size_t bytes, int target) {
    auto& buffer = model_->buffers[0].data;
    buffer.resize((buffer.size() + 3) / 4 * 4, 0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = buffer.size();
    view.byteLength = bytes;
    if (target != 0) view.target = target;
    const auto* p = static_cast<const uint8_t*>(data);
    buffer.insert(buffer.end(), p, p + bytes);
    model_->bufferViews.push_back(view);
    return static_cast<int>(model_->bufferViews.size()) - 1;
  }

  int Accessor(int view, int component, int type, size_t count, std::vector<double> min = {},
               std::vector<double> max = {}) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.byteOffset = 0;
    a.componentType = component;
    a.type = type;
    a.count = count;
    a.minValues = std::move(min);
    a.maxValues = std::move(max);
    model_->accessors.push_back(a);
    return static_cast<int>(model_->accessors.size()) - 1;
  }

 private:
  tinygltf::Model* model_;
};

void Bounds(const std::vector<float>& xyz, std::vector<double>* min, std::vector<double>* max) {
  *min = {0, 0, 0};
  *max = {0, 0, 0};
  for (size_t i = 0; i < xyz.size(); i += 3) {
    for (size_t c = 0; c < 3; ++c) {
      (*min)[c] = i == 0 ? xyz[i + c] : std::min<double>((*min)[c], xyz[i + c]);
      (*max)[c] = i == 0 ? xyz[i + c] : std::max<double>((*max)[c], xyz[i + c]);
    }
  }
}

// The node rotation (x, y, z, w) that turns the world's up axis into glTF's +y.
std::vector<double> NodeRotation(const std::string& up) {
  if (up == "-y") return {1, 0, 0, 0};                             // 180 degrees about x
  if (up == "+z") return {-std::sqrt(0.5), 0, 0, std::sqrt(0.5)};  // -90 degrees about x
  return {};
}

}  // namespace

const OptionTable<GlbOptions>& GlbOptions::Describe() {
  using O = GlbOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("frame_stride", &O::frame_stride, Between(1, 1e6),
               "glb: every k-th frame (and the last) becomes a morph target")
          .Add("sparse_epsilon_mm", &O::sparse_epsilon_mm, Between(0, 1e4),
               "glb: displacements shorter than this are dropped (0 = lossless), mm")
          .Choice("up", &O::up, {{"+y", "+y"}, {"-y", "-y"}, {"+z", "+z"}},
                  "glb: the world axis that is up (+y: the face frame's, -y: OpenCV's camera "
                  "frame)")
          .Choice("interpolation", &O::interpolation, {{"linear", "linear"}, {"step", "step"}},
                  "glb: linear blends between keys or each frame held");
  return table;
}

void GlbOptions::Check() const { Describe().CheckRanges(*this, "glb"); }

GlbStats WriteGlb(const std::string& path, const MeshSequence& sequence, double mm_per_unit,
                  double frames_per_second, const GlbOptions& options) {
  options.Check();
  if (sequence.num_frames() < 1 || sequence.num_vertices() < 1) {
    throw InvalidInput("the sequence to write to " + path + " is empty");
  }
  if (!(frames_per_second > 0) || !std::isfinite(frames_per_second)) {
    throw InvalidInput("frame rate for " + path + " must be positive, not " +
                       FormatNumber(frames_per_second));
  }
  if (!(mm_per_unit > 0) || !std::isfinite(mm_per_unit)) {
    throw InvalidInput("mm_per_unit must be positive, not " + FormatNumber(mm_per_unit));
  }
  const double metres_per_unit = mm_per_unit / 1000.0;
  const int num_vertices = sequence.num_vertices();
  const Triangles triangles = MeshTriangles(sequence.topology());

  std::vector<int> frames;
  for (int f = 0; f < sequence.num_frames(); f += options.frame_stride) frames.push_back(f);
  if (frames.back() != sequence.num_frames() - 1) frames.push_back(sequence.num_frames() - 1);

  auto scaled = [&](int f) {
    std::vector<float> xyz(size_t(num_vertices) * 3);
    const auto frame = sequence.Frame(f);
    for (int v = 0; v < num_vertices; ++v) {
      for (int c = 0; c < 3; ++c) {
        xyz[size_t(v) * 3 + size_t(c)] = static_cast<float>(frame(v, c) * metres_per_unit);
      }
    }
    return xyz;
  };

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "facecap export";
  model.buffers.emplace_back();
  BufferBuilder b(&model);

  const std::vector<float> base = scaled(0);
  std::vector<double> min, max;
  Bounds(base, &min, &max);
  const int position =
      b.Accessor(b.View(base.data(), base.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                 TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, size_t(num_vertices), min, max);
  std::vector<uint32_t> indices(size_t(triangles.size()));
  for (Eigen::Index i = 0; i < triangles.size(); ++i)
    indices[size_t(i)] = uint32_t(triangles.data()[i]);
  const int index_accessor =
      b.Accessor(b.View(indices.data(), indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                 TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices.size());

  tinygltf::Primitive primitive;
  primitive.attributes["POSITION"] = position;
  primitive.indices = index_accessor;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;

  GlbStats stats;
  const double epsilon_m = options.sparse_epsilon_mm / 1000.0;
  std::vector<tinygltf::Value> names;
  for (size_t k = 1; k < frames.size(); ++k) {
    const std::vector<float> frame = scaled(frames[k]);
    std::vector<float> delta(frame.size());
    std::vector<uint32_t> kept;
    for (int v = 0; v < num_vertices; ++v) {
      double length2 = 0;
      for (size_t c = 0; c < 3; ++c) {
        const size_t i = size_t(v) * 3 + c;
        delta[i] = frame[i] - base[i];
        length2 += double(delta[i]) * delta[i];
      }
      const bool moves = epsilon_m > 0 ? std::sqrt(length2) >= epsilon_m : length2 > 0;
      if (moves) {
        kept.push_back(uint32_t(v));
      } else {
        for (size_t c = 0; c < 3; ++c) delta[size_t(v) * 3 + c] = 0.0f;
      }
    }
    Bounds(delta, &min, &max);
    int accessor;
    // glTF requires sparse.count >= 1: a target that does not move at all is dense zeros.
    if (!kept.empty() && kept.size() * 4 < size_t(num_vertices) * 3) {
      // Sparse: no base view (zeros), the kept vertices' indices and displacements.
      std::vector<float> values;
      values.reserve(kept.size() * 3);
      for (uint32_t v : kept) {
        for (size_t c = 0; c < 3; ++c) values.push_back(delta[size_t(v) * 3 + c]);
      }
      accessor = b.Accessor(-1, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                            size_t(num_vertices), min, max);
      const int index_view = b.View(kept.data(), kept.size() * 4, 0);
      const int value_view = b.View(values.data(), values.size() * 4, 0);
      auto& a = model.accessors[size_t(accessor)];
      a.sparse.isSparse = true;
      a.sparse.count = static_cast<int>(kept.size());
      a.sparse.indices.bufferView = index_view;
      a.sparse.indices.byteOffset = 0;
      a.sparse.indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
      a.sparse.values.bufferView = value_view;
      a.sparse.values.byteOffset = 0;
      ++stats.sparse_targets;
    } else {
      accessor = b.Accessor(b.View(delta.data(), delta.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                            TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, size_t(num_vertices),
                            min, max);
    }
    primitive.targets.push_back({{"POSITION", accessor}});
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%04d", frames[k]);
    names.emplace_back(std::string(name));
  }
  const int num_targets = static_cast<int>(frames.size()) - 1;

  tinygltf::Mesh mesh;
  mesh.name = "face";
  mesh.primitives.push_back(primitive);
  mesh.weights.assign(size_t(num_targets), 0.0);
  if (num_targets > 0) {
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(names);
    mesh.extras = tinygltf::Value(extras);
  }
  model.meshes.push_back(mesh);

  tinygltf::Node node;
  node.name = "face";
  node.mesh = 0;
  node.rotation = NodeRotation(options.up);
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.name = "facecap";
  scene.nodes = {0};
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  if (num_targets > 0) {
    std::vector<float> times, weights;
    for (size_t k = 0; k < frames.size(); ++k) {
      times.push_back(static_cast<float>(frames[k] / frames_per_second));
      for (int t = 0; t < num_targets; ++t) weights.push_back(int(k) - 1 == t ? 1.0f : 0.0f);
    }
    const int input =
        b.Accessor(b.View(times.data(), times.size() * 4, 0), TINYGLTF_COMPONENT_TYPE_FLOAT,
                   TINYGLTF_TYPE_SCALAR, times.size(), {times.front()}, {times.back()});
    const int output =
        b.Accessor(b.View(weights.data(), weights.size() * 4, 0), TINYGLTF_COMPONENT_TYPE_FLOAT,
                   TINYGLTF_TYPE_SCALAR, weights.size());
    tinygltf::Animation animation;
    animation.name = "performance";
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = output;
    sampler.interpolation = options.interpolation == "step" ? "STEP" : "LINEAR";
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = 0;
    channel.target_node = 0;
    channel.target_path = "weights";
    animation.channels.push_back(channel);
    model.animations.push_back(animation);
    stats.duration_s = times.back();
  }
  model.buffers[0].data.resize((model.buffers[0].data.size() + 3) / 4 * 4, 0);

  WriteAtomically(path, [&](std::ostream& out) {
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToStream(&model, out, false, true)) {
      throw IoError("cannot write " + path + ": tinygltf could not encode the scene");
    }
  });
  stats.num_vertices = num_vertices;
  stats.num_triangles = static_cast<int>(triangles.rows());
  stats.num_keys = static_cast<int>(frames.size());
  stats.num_targets = num_targets;
  std::error_code ec;
  stats.file_bytes = size_t(std::filesystem::file_size(path, ec));
  return stats;
}

}  // namespace facecap
