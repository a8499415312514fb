#include "core/sequence.h"

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/files.h"
#include "core/log.h"
#include "core/mesh_check.h"
#include "core/mesh_io.h"

namespace facecap {
namespace fs = std::filesystem;

FrameRange FrameRange::Parse(const std::string& text) {
  const auto colon = text.find(':');
  if (colon == std::string::npos) {
    throw InvalidInput("frame range '" + text + "' must look like a:b, a: or :b");
  }
  auto parse = [&](const std::string& part, int fallback) {
    if (part.empty()) return fallback;
    size_t used = 0;
    int value = 0;
    try {
      value = std::stoi(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != part.size() || value < 0) {
      throw InvalidInput("frame range '" + text + "': '" + part + "' is not a frame number");
    }
    return value;
  };
  FrameRange range;
  range.begin = parse(text.substr(0, colon), 0);
  range.end = parse(text.substr(colon + 1), -1);
  if (range.end >= 0 && range.end <= range.begin) {
    throw InvalidInput("frame range '" + text + "' is empty");
  }
  return range;
}

MeshSequence::MeshSequence(Mesh topology) : topology_(std::move(topology)) {
  PositionsF frame0 = MeshPositions(topology_).cast<float>();
  AddFrame(frame0);
}

Eigen::Map<const PositionsF> MeshSequence::Frame(int f) const {
  if (f < 0 || f >= num_frames_) {
    throw InvalidInput("frame " + std::to_string(f) + " is outside the sequence of " +
                       std::to_string(num_frames_) + " frames");
  }
  return Eigen::Map<const PositionsF>(positions_.data() + size_t(f) * num_vertices() * 3,
                                      num_vertices(), 3);
}

Eigen::Map<PositionsF> MeshSequence::MutableFrame(int f) {
  if (f < 0 || f >= num_frames_) {
    throw InvalidInput("frame " + std::to_string(f) + " is outside the sequence of " +
                       std::to_string(num_frames_) + " frames");
  }
  return Eigen::Map<PositionsF>(positions_.data() + size_t(f) * num_vertices() * 3,
                                num_vertices(), 3);
}

void MeshSequence::AddFrame(const PositionsF& positions) {
  if (positions.rows() != num_vertices()) {
    throw InvalidInput("frame " + std::to_string(num_frames_) + " has " +
                       std::to_string(positions.rows()) + " points, the topology has " +
                       std::to_string(num_vertices()) + " vertices");
  }
  CheckFinitePositions(positions.data(), positions.rows(),
                       "frame " + std::to_string(num_frames_));
  positions_.insert(positions_.end(), positions.data(), positions.data() + positions.size());
  ++num_frames_;
}

void MeshSequence::Clear() {
  positions_.clear();
  num_frames_ = 0;
}

Mesh MeshSequence::FrameMesh(int f) const {
  Mesh mesh = topology_;
  SetMeshPositions(mesh, PositionsF(Frame(f)));
  return mesh;
}

void MeshSequence::Restrict(const FrameRange& range) {
  const int end = range.end < 0 ? num_frames_ : range.end;
  if (range.begin >= num_frames_ || end > num_frames_ || end <= range.begin) {
    throw InvalidInput("frames " + std::to_string(range.begin) + ":" + std::to_string(end) +
                       " lie outside the sequence of " + std::to_string(num_frames_) + " frames");
  }
  const size_t stride = size_t(num_vertices()) * 3;
  std::vector<float> kept(positions_.begin() + range.begin * stride,
                          positions_.begin() + end * stride);
  positions_ = std::move(kept);
  num_frames_ = end - range.begin;
}

namespace {
constexpr char kPc2Magic[12] = {'P', 'O', 'I', 'N', 'T', 'C', 'A', 'C', 'H', 'E', '2', '\0'};
}

PointCache ReadPc2(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open the point cache (missing or unreadable)");
  char magic[12];
  int32_t version = 0, num_points = 0, num_samples = 0;
  float start = 0, rate = 0;
  in.read(magic, 12);
  in.read(reinterpret_cast<char*>(&version), 4);
  in.read(reinterpret_cast<char*>(&num_points), 4);
  in.read(reinterpret_cast<char*>(&start), 4);
  in.read(reinterpret_cast<char*>(&rate), 4);
  in.read(reinterpret_cast<char*>(&num_samples), 4);
  if (!in) throw IoError(path + ": truncated PC2 header");
  if (std::memcmp(magic, kPc2Magic, 12) != 0) {
    throw InvalidInput(path + ": not a PC2 point cache (no POINTCACHE2 signature)");
  }
  if (version != 1) {
    throw InvalidInput(path + ": PC2 version " + std::to_string(version) + " (facecap reads 1)");
  }
  if (num_points <= 0 || num_samples <= 0) {
    throw InvalidInput(path + ": PC2 header has " + std::to_string(num_points) + " points and " +
                       std::to_string(num_samples) + " samples");
  }
  PointCache cache;
  cache.num_points = num_points;
  cache.num_samples = num_samples;
  cache.start_frame = start;
  cache.sample_rate = rate;
  const uint64_t count = uint64_t(num_points) * uint64_t(num_samples) * 3;
  in.seekg(0, std::ios::end);
  const uint64_t file_size = static_cast<uint64_t>(in.tellg());
  const uint64_t expected = 32 + count * 4;
  if (file_size < expected) {
    throw IoError(path + ": truncated PC2 (" + std::to_string(file_size) + " bytes, header says " +
                  std::to_string(expected) + ")");
  }
  in.seekg(32);
  cache.xyz.resize(count);
  in.read(reinterpret_cast<char*>(cache.xyz.data()), count * 4);
  if (!in) throw IoError(path + ": truncated PC2 data");
  for (uint64_t i = 0; i < count; ++i) {
    if (!std::isfinite(cache.xyz[i])) {
      const uint64_t point = i / 3;
      throw InvalidInput(path + ": sample " + std::to_string(point / num_points) + ", point " +
                         std::to_string(point % num_points) + " has a non-finite coordinate");
    }
  }
  return cache;
}

float ReadPc2StartFrame(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char header[32];
  if (!in.read(header, 32)) return 0.0f;
  float start = 0;
  std::memcpy(&start, header + 20, 4);
  return std::isfinite(start) ? start : 0.0f;
}

void WritePc2(const std::string& path, const PointCache& cache) {
  if (cache.xyz.size() != size_t(cache.num_points) * cache.num_samples * 3) {
    throw InvalidInput("cannot write " + path + ": point cache data does not match its header");
  }
  WriteAtomically(path, [&](std::ostream& out) {
    const int32_t version = 1, num_points = cache.num_points, num_samples = cache.num_samples;
    out.write(kPc2Magic, 12);
    out.write(reinterpret_cast<const char*>(&version), 4);
    out.write(reinterpret_cast<const char*>(&num_points), 4);
    out.write(reinterpret_cast<const char*>(&cache.start_frame), 4);
    out.write(reinterpret_cast<const char*>(&cache.sample_rate), 4);
    out.write(reinterpret_cast<const char*>(&num_samples), 4);
    out.write(reinterpret_cast<const char*>(cache.xyz.data()), cache.xyz.size() * 4);
  });
}

void WriteSequencePc2(const std::string& path, const MeshSequence& sequence, float start_frame) {
  PointCache cache;
  cache.start_frame = start_frame;
  cache.num_points = sequence.num_vertices();
  cache.num_samples = sequence.num_frames();
  cache.sample_rate = sequence.sample_rate();
  cache.xyz.reserve(size_t(cache.num_points) * cache.num_samples * 3);
  for (int f = 0; f < sequence.num_frames(); ++f) {
    const auto frame = sequence.Frame(f);
    cache.xyz.insert(cache.xyz.end(), frame.data(), frame.data() + frame.size());
  }
  WritePc2(path, cache);
}

std::vector<std::string> ExpandMeshFiles(const std::string& spec) {
  std::vector<std::string> files;
  std::error_code ec;
  if (fs::is_directory(spec, ec)) {
    for (const auto& entry : fs::directory_iterator(spec)) {
      const std::string ext = FileExtension(entry.path().string());
      if (entry.is_regular_file() && (ext == "ply" || ext == "obj")) {
        files.push_back(entry.path().string());
      }
    }
    if (files.empty()) throw IoError(spec + ": the folder holds no .ply or .obj files");
  } else if (spec.find_first_of("*?[") != std::string::npos) {
    glob_t matches;
    const int rc = glob(spec.c_str(), 0, nullptr, &matches);
    if (rc == 0) {
      for (size_t i = 0; i < matches.gl_pathc; ++i) files.emplace_back(matches.gl_pathv[i]);
    }
    globfree(&matches);
    if (files.empty()) throw IoError(spec + ": no file matches the pattern");
  } else {
    if (!fs::exists(spec, ec)) throw IoError(spec + ": no such file or folder");
    files.push_back(spec);
  }
  std::sort(files.begin(), files.end());
  return files;
}

MeshSequence LoadSequence(const std::string& spec, const std::string& cache_path,
                          const FrameRange& range) {
  const std::vector<std::string> files = ExpandMeshFiles(spec);
  MeshSequence sequence(ReadMesh(files[0]));
  if (!cache_path.empty()) {
    if (files.size() > 1) {
      throw InvalidInput("a PC2 cache goes with one topology mesh, but " + spec + " names " +
                         std::to_string(files.size()) + " files");
    }
    const PointCache cache = ReadPc2(cache_path);
    if (cache.num_points != sequence.num_vertices()) {
      throw InvalidInput(cache_path + " has " + std::to_string(cache.num_points) +
                         " points per frame, the topology " + files[0] + " has " +
                         std::to_string(sequence.num_vertices()) + " vertices");
    }
    sequence.Clear();
    sequence.set_sample_rate(cache.sample_rate);
    const size_t stride = size_t(cache.num_points) * 3;
    for (int s = 0; s < cache.num_samples; ++s) {
      sequence.AddFrame(Eigen::Map<const PositionsF>(cache.xyz.data() + s * stride,
                                                     cache.num_points, 3));
    }
  } else if (files.size() > 1) {
    const Triangles reference = MeshTriangles(sequence.topology());
    Progress progress("reading frames", static_cast<int64_t>(files.size()));
    progress.Advance();
    for (size_t i = 1; i < files.size(); ++i) {
      const Mesh frame = ReadMesh(files[i]);
      if (frame.n_vertices() != sequence.topology().n_vertices()) {
        throw TopologyError(files[i] + " (frame " + std::to_string(i) + ") has " +
                            std::to_string(frame.n_vertices()) + " vertices, frame 0 (" + files[0] +
                            ") has " + std::to_string(sequence.topology().n_vertices()));
      }
      const Triangles triangles = MeshTriangles(frame);
      const Eigen::Index common = std::min(triangles.rows(), reference.rows());
      // A triangle may start at any of its corners; the winding must agree.
      auto same = [](const Eigen::RowVector3i& a, const Eigen::RowVector3i& b) {
        for (int r = 0; r < 3; ++r) {
          if (a[0] == b[r] && a[1] == b[(r + 1) % 3] && a[2] == b[(r + 2) % 3]) return true;
        }
        return false;
      };
      for (Eigen::Index f = 0; f < common; ++f) {
        if (!same(triangles.row(f), reference.row(f))) {
          throw TopologyError(files[i] + " (frame " + std::to_string(i) + "): face " +
                              std::to_string(f) + " differs from frame 0 (" +
                              std::to_string(triangles(f, 0)) + " " +
                              std::to_string(triangles(f, 1)) + " " +
                              std::to_string(triangles(f, 2)) + " instead of " +
                              std::to_string(reference(f, 0)) + " " +
                              std::to_string(reference(f, 1)) + " " +
                              std::to_string(reference(f, 2)) + ")");
        }
      }
      if (triangles.rows() != reference.rows()) {
        throw TopologyError(files[i] + " (frame " + std::to_string(i) + ") has " +
                            std::to_string(triangles.rows()) + " faces, frame 0 has " +
                            std::to_string(reference.rows()) + "; face " + std::to_string(common) +
                            " is the first that differs");
      }
      sequence.AddFrame(MeshPositions(frame).cast<float>());
      progress.Advance();
    }
  }
  if (range.begin != 0 || range.end >= 0) sequence.Restrict(range);
  return sequence;
}

}  // namespace facecap
