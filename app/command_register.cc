#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/error.h"
#include "core/files.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/sequence.h"
#include "reconstruct/register.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

std::vector<double> ParseSchedule(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    size_t used = 0;
    double value = 0;
    try {
      value = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size()) {
      throw InvalidInput("--stiffness '" + text + "': '" + item +
                         "' is not a number (give a decreasing list such as 2,0.5,0.1,0.01)");
    }
    values.push_back(value);
  }
  return values;
}

// landmarks.json files: a folder's *.json in name order, or what a glob or file names.
std::vector<std::string> ExpandLandmarkFiles(const std::string& spec) {
  std::error_code ec;
  if (!fs::is_directory(spec, ec)) return ExpandMeshFiles(spec);
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(spec)) {
    if (entry.is_regular_file() && FileExtension(entry.path().string()) == "json") {
      files.push_back(entry.path().string());
    }
  }
  if (files.empty()) throw IoError(spec + ": the folder holds no .json files");
  std::sort(files.begin(), files.end());
  return files;
}

// The per-frame figures as JSON (report.json beside the sequence when asked for).
std::string ReportJson(const SequenceRegistration& r, const SequenceRegistrationOptions& options) {
  nlohmann::json frames = nlohmann::json::array();
  for (const FrameRegistration& f : r.frames) {
    frames.push_back({{"frame", f.frame},
                      {"source", f.source},
                      {"target_vertices", f.target_vertices},
                      {"target_triangles", f.target_triangles},
                      {"rms_distance_mm", f.rms_distance_mm},
                      {"max_distance_mm", f.max_distance_mm},
                      {"kept_percent", f.kept_percent},
                      {"iterations", f.iterations},
                      {"seconds", f.seconds}});
  }
  const NonrigidIcpOptions& o = options.icp;
  nlohmann::json report = {{"written_by", "facecap register"},
                           {"vertices", r.sequence.num_vertices()},
                           {"frames", frames},
                           {"options",
                            {{"stiffness", o.stiffness},
                             {"max_distance_mm", o.max_distance_mm},
                             {"max_normal_angle_deg", o.max_normal_angle_deg},
                             {"reject_target_boundary", o.reject_target_boundary},
                             {"landmark_weight", o.landmark_weight},
                             {"rigid_iterations", o.rigid_iterations},
                             {"mm_per_unit", o.mm_per_unit}}}};
  return report.dump(2) + "\n";
}

}  // namespace

int RunRegisterCommand(int argc, char** argv) {
  CLI::App app(
      "Register independently meshed frames into one topology (optimal step non-rigid "
      "ICP, Amberg et al. 2007; the paper's \"Significance of range of motion\": frame "
      "0's mesh is the template, deformed onto frame 1, the result onto frame 2, ...). "
      "Writes OUT.ply (the topology with frame 0) and OUT.pc2 (every frame), which "
      "`facecap select --sequence OUT.ply --cache OUT.pc2` reads.",
      "register");
  std::string meshes, landmarks, out, report, schedule;
  SequenceRegistrationOptions options;
  bool keep_boundary = false, quiet = false, verbose = false;
  app.add_option("--meshes", meshes,
                 "Per-frame meshes: a folder or a glob ('frames/*.ply'), frames in file-name "
                 "order (zero-pad the numbers)")
      ->required();
  app.add_option("--out", out, "Output topology OUT.ply; OUT.pc2 is written beside it")->required();
  app.add_option("--landmarks", landmarks,
                 "One landmarks.json per mesh (folder or glob, same order): frame 0's give "
                 "template vertices, the others positions; matched by name");
  app.add_option("--mm-per-unit", options.icp.mm_per_unit, "Millimetres per mesh unit")
      ->capture_default_str();
  app.add_option("--stiffness", schedule,
                 "Stiffness schedule, decreasing (default 2,1,0.5,0.25,0.1,0.05,0.025,0.01,0.005)");
  app.add_option("--max-distance-mm", options.icp.max_distance_mm,
                 "Reject correspondences farther than this")
      ->capture_default_str();
  app.add_option("--max-normal-deg", options.icp.max_normal_angle_deg,
                 "Reject correspondences whose normals differ by more than this")
      ->capture_default_str();
  app.add_flag("--keep-boundary", keep_boundary,
               "Keep correspondences on the target's boundary (rejected by default)");
  app.add_option("--rigid-iterations", options.icp.rigid_iterations,
                 "Rigid ICP iterations before each frame's non-rigid steps (0 = none)")
      ->capture_default_str();
  app.add_option("--landmark-weight", options.icp.landmark_weight,
                 "Weight of each landmark relative to the whole surface")
      ->capture_default_str();
  app.add_option("--fps", options.frames_per_second, "Frames per second of the PC2")
      ->capture_default_str();
  app.add_option("--report", report, "Also write the per-frame figures as JSON");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);

  // Everything that can be checked before the long computation is checked first.
  if (FileExtension(out) != "ply") {
    throw InvalidInput("--out " + out + ": the topology is written as PLY, give a .ply name");
  }
  const fs::path out_path(out);
  const std::string folder = out_path.parent_path().string();
  if (!folder.empty() && !fs::is_directory(folder)) {
    throw IoError("cannot write " + out + ": folder " + folder + " does not exist");
  }
  const std::string cache = (out_path.parent_path() / (out_path.stem().string() + ".pc2")).string();
  if (!report.empty()) {
    const std::string report_folder = fs::path(report).parent_path().string();
    if (!report_folder.empty() && !fs::is_directory(report_folder)) {
      throw IoError("cannot write " + report + ": folder " + report_folder + " does not exist");
    }
  }
  if (!schedule.empty()) options.icp.stiffness = ParseSchedule(schedule);
  options.icp.reject_target_boundary = !keep_boundary;
  options.Check();
  const std::vector<std::string> files = ExpandMeshFiles(meshes);
  std::vector<std::string> landmark_files;
  if (!landmarks.empty()) landmark_files = ExpandLandmarkFiles(landmarks);
  {
    // Outputs replace only files facecap wrote, never an input (core/output_folder.h).
    std::vector<std::string> inputs = files;
    inputs.insert(inputs.end(), landmark_files.begin(), landmark_files.end());
    CheckOutputFile(out, "register", inputs);
    CheckOutputFile(cache, "register", inputs);
    if (!report.empty()) CheckOutputFile(report, "register", inputs);
  }

  const SequenceRegistration result = RegisterMeshFiles(files, options, landmark_files);

  // Every output is complete under a temporary name before any takes its final name: a failure
  // on the way leaves none of them behind (and an earlier run's files untouched).
  const std::string tmp_cache = TemporaryPathFor(cache);
  const std::string tmp_report = report.empty() ? "" : TemporaryPathFor(report);
  auto remove_temporaries = [&]() {
    std::error_code ignored;
    fs::remove(tmp_cache, ignored);
    if (!tmp_report.empty()) fs::remove(tmp_report, ignored);
  };
  try {
    WriteSequencePc2(tmp_cache, result.sequence);
    if (!report.empty()) WriteTextAtomically(tmp_report, ReportJson(result, options));
    WriteMesh(out, result.sequence.topology());
  } catch (...) {
    remove_temporaries();
    throw;
  }
  std::error_code ec;
  fs::rename(tmp_cache, cache, ec);
  if (!ec && !tmp_report.empty()) fs::rename(tmp_report, report, ec);
  if (ec) {
    remove_temporaries();
    std::error_code ignored;
    fs::remove(out, ignored);
    throw IoError("cannot write " + cache + ": " + ec.message());
  }
  if (!quiet) std::printf("%s", result.ToText().c_str());
  std::printf("wrote %s and %s (%d frames, %d vertices)%s%s\n", out.c_str(), cache.c_str(),
              result.sequence.num_frames(), result.sequence.num_vertices(),
              report.empty() ? "" : ", ", report.c_str());
  return 0;
}

}  // namespace facecap
