#include "export/export_stage.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/files.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/sequence.h"
#include "core/session_layout.h"
#include "core/yaml_config.h"
#include "export/c3d.h"
#include "select/feature_points_file.h"

namespace facecap {

namespace fs = std::filesystem;

namespace {

const std::set<std::string> kFormats = {"c3d", "pc2", "glb", "obj", "ply"};

bool Has(const std::vector<std::string>& formats, const std::string& f) {
  for (const auto& x : formats) {
    if (x == f) return true;
  }
  return false;
}

// session.yaml's session.frames_per_second, when the file and the key exist. Only this key is
// read: the session's own validation belongs to the stages that use the whole config.
std::optional<double> SessionRate(const std::string& session) {
  const std::string path = SessionPath(session, SessionFile::kSessionYaml);
  if (!FileExists(path)) return std::nullopt;
  const YamlConfig config(path);
  const YAML::Node s = config.root()["session"];
  if (!s || !s.IsMap()) return std::nullopt;
  double fps = 0;
  if (!config.Get(s, "session", "frames_per_second", &fps)) return std::nullopt;
  if (!(fps > 0 && fps <= 1000)) {
    config.Fail(s["frames_per_second"], "session.frames_per_second", "must be in (0, 1000]");
  }
  return fps;
}

}  // namespace

std::vector<std::string> ParseExportFormats(const std::string& text) {
  std::vector<std::string> formats;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item.empty()) continue;
    if (!kFormats.count(item)) {
      throw InvalidInput("unknown export format '" + item + "': use c3d, pc2, glb, obj or ply");
    }
    if (Has(formats, item)) throw InvalidInput("export format '" + item + "' is given twice");
    formats.push_back(item);
  }
  if (formats.empty()) throw InvalidInput("no export format: give --format c3d,pc2,glb[,obj]");
  return formats;
}

const OptionTable<ExportOptions>& ExportOptions::Describe() {
  using O = ExportOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("formats", &O::formats, "comma-separated: c3d, pc2, glb, obj, ply")
          .Choice("sequence", &O::sequence,
                  {{"reconstruct", "reconstruct"}, {"animate", "animate"}},
                  "the tracked sequence or animate/'s reconstruction from the points")
          .Add(
              "max_point_offset_mm", &O::max_point_offset_mm, Above(0, 1e4),
              "c3d: a feature point this far from its vertex in every frame is of another mesh, mm")
          .Nest("glb", &O::glb, GlbOptions::Describe());
  return table;
}

void ExportOptions::Check() const {
  Describe().CheckRanges(*this, "export");
  ParseExportFormats(formats);
  glb.Check();
}

void ExportInputs::Check() const {
  if (session.empty()) throw InvalidInput("no session folder");
  RequireFolder(session, "session folder");
  if (frames_per_second && !(*frames_per_second > 0 && *frames_per_second <= 1000)) {
    throw InvalidInput("--fps must be in (0, 1000], not " + FormatNumber(*frames_per_second));
  }
  if (mm_per_unit && !(*mm_per_unit > 0 && std::isfinite(*mm_per_unit))) {
    throw InvalidInput("--mm-per-unit must be positive, not " + FormatNumber(*mm_per_unit));
  }
}

std::string ExportResult::ToText() const {
  std::ostringstream out;
  out << "export: " << num_frames << " frames of " << num_vertices << " vertices at "
      << FormatNumber(frames_per_second) << " fps (from " << rate_source << ")";
  if (num_points > 0) out << ", " << num_points << " feature points";
  out << "\n";
  if (glb.num_keys > 0) {
    out << "  glb: " << glb.num_targets << " morph targets (" << glb.sparse_targets << " sparse), "
        << FormatNumber(glb.duration_s) << " s\n";
  }
  for (const auto& [name, bytes] : files) {
    if (name.find('/') != std::string::npos) continue;
    out << "  " << out_dir << "/" << name << "  " << bytes << " bytes\n";
  }
  size_t frame_files = 0, frame_bytes = 0;
  for (const auto& [name, bytes] : files) {
    if (name.find('/') != std::string::npos) {
      ++frame_files;
      frame_bytes += bytes;
    }
  }
  if (frame_files > 0) {
    out << "  " << frame_files << " per-frame meshes, " << frame_bytes << " bytes\n";
  }
  return out.str();
}

ExportResult RunExport(const ExportInputs& inputs, const ExportOptions& options) {
  inputs.Check();
  options.Check();
  const std::vector<std::string> formats = ParseExportFormats(options.formats);
  const std::string session = fs::path(inputs.session).lexically_normal().string();
  const bool default_sequence = inputs.sequence.empty();
  const bool animated = options.sequence == "animate";
  const std::string sequence_path =
      default_sequence
          ? SessionPath(session, animated ? SessionFile::kAnimatedSequence : SessionFile::kSequence)
          : inputs.sequence;
  const std::string cache_path =
      !inputs.cache.empty() ? inputs.cache
      : default_sequence
          ? SessionPath(session,
                        animated ? SessionFile::kAnimatedCache : SessionFile::kSequenceCache)
          : "";
  if (default_sequence && !FileExists(sequence_path)) {
    throw IoError("no sequence to export: " + sequence_path + " does not exist (run facecap " +
                  (animated ? "animate" : "reconstruct") + ", or give --sequence)");
  }
  if (!cache_path.empty() && !FileExists(cache_path)) {
    throw IoError("point cache " + cache_path + " does not exist");
  }
  const bool want_c3d = Has(formats, "c3d");
  const std::string points_path = inputs.feature_points.empty()
                                      ? SessionPath(session, SessionFile::kFeaturePoints)
                                      : inputs.feature_points;
  if (want_c3d && !FileExists(points_path)) {
    throw IoError("c3d needs feature points: " + points_path +
                  " does not exist (run facecap select, or give --feature-points)");
  }

  const std::string out_dir =
      inputs.out_dir.empty() ? SessionPath(session, SessionFolder::kExport) : inputs.out_dir;
  const OutputFolderOptions out_options{"export",
                                        inputs.force,
                                        {sequence_path, cache_path, want_c3d ? points_path : ""},
                                        false,
                                        inputs.out_dir.empty() ? "" : "--out"};
  {
    const fs::path parent = fs::absolute(out_dir).lexically_normal().parent_path();
    if (fs::is_directory(parent)) CheckOutputFolder(out_dir, out_options);  // before the work
  }

  MeshSequence sequence = LoadSequence(sequence_path, cache_path);
  if (sequence.num_frames() < 1) throw InvalidInput(sequence_path + " has no frames");
  ExportResult result;
  result.num_frames = sequence.num_frames();
  result.num_vertices = sequence.num_vertices();
  if (!cache_path.empty()) result.start_frame = ReadPc2StartFrame(cache_path);

  if (inputs.frames_per_second) {
    result.frames_per_second = *inputs.frames_per_second;
    result.rate_source = "--fps";
  } else if (const auto rate = SessionRate(session)) {
    result.frames_per_second = *rate;
    result.rate_source = RelativePath(SessionFile::kSessionYaml);
  } else {
    result.frames_per_second = sequence.sample_rate();
    result.rate_source = cache_path.empty() ? "default" : fs::path(cache_path).filename().string();
  }
  sequence.set_sample_rate(static_cast<float>(result.frames_per_second));

  FeaturePointsFile points;
  double mm_per_unit = inputs.mm_per_unit.value_or(1.0);
  if (want_c3d) {
    points = ReadFeaturePoints(points_path);
    if (points.points.empty()) throw InvalidInput(points_path + " lists no feature points");
    if (!inputs.mm_per_unit) mm_per_unit = points.mm_per_unit;
    CheckFeaturePointsFit(points, sequence, options.max_point_offset_mm / mm_per_unit, points_path,
                          sequence_path);
    result.num_points = static_cast<int>(points.points.size());
  }

  std::error_code ec;
  const fs::path parent = fs::absolute(out_dir).lexically_normal().parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw IoError("cannot create " + parent.string() + ": " + ec.message());
  StagingFolder staging(out_dir, out_options);
  result.out_dir = out_dir;
  auto record = [&](const std::string& name) {
    result.files.push_back({name, size_t(fs::file_size(staging.File(name)))});
  };

  if (want_c3d) {
    MarkerTrajectories t;
    t.labels = FeaturePointLabels(points);
    for (size_t i = 0; i < points.points.size(); ++i) {
      const FeaturePointEntry& p = points.points[i];
      std::string d = "vertex " + std::to_string(p.vertex);
      if (!p.role.empty()) d += ", " + p.role;
      if (p.segment >= 0) d += ", segment " + std::to_string(p.segment);
      t.descriptions.push_back(d.substr(0, 80));
    }
    t.units = "mm";
    t.frame_rate = static_cast<float>(result.frames_per_second);
    t.first_frame = std::max(1, static_cast<int>(std::lround(result.start_frame)) + 1);
    t.num_frames = sequence.num_frames();
    t.xyz.reserve(size_t(t.num_frames) * points.points.size() * 3);
    for (int f = 0; f < sequence.num_frames(); ++f) {
      const auto frame = sequence.Frame(f);
      for (const auto& p : points.points) {
        for (int c = 0; c < 3; ++c) {
          t.xyz.push_back(static_cast<float>(frame(p.vertex, c) * mm_per_unit));
        }
      }
    }
    WriteC3d(staging.File("feature_points.c3d"), t);
    record("feature_points.c3d");
  }
  if (Has(formats, "pc2")) {
    WriteMesh(staging.File("sequence.ply"), sequence.FrameMesh(0));
    WriteSequencePc2(staging.File("sequence.pc2"), sequence, result.start_frame);
    record("sequence.ply");
    record("sequence.pc2");
  }
  if (Has(formats, "glb")) {
    result.glb = WriteGlb(staging.File("sequence.glb"), sequence, mm_per_unit,
                          result.frames_per_second, options.glb);
    record("sequence.glb");
  }
  for (const char* format : {"obj", "ply"}) {
    if (!Has(formats, format)) continue;
    fs::create_directories(staging.File(format), ec);
    if (ec) throw IoError("cannot create " + staging.File(format) + ": " + ec.message());
    for (int f = 0; f < sequence.num_frames(); ++f) {
      char name[32];
      std::snprintf(name, sizeof(name), "%s/frame_%04d.%s", format, f, format);
      WriteMesh(staging.File(name), sequence.FrameMesh(f));
      record(name);
    }
  }
  staging.Commit();
  return result;
}

}  // namespace facecap
