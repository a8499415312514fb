// The single-stage commands on a session take their options from session.yaml's section, with the
// flags given overriding it, and refuse a bad config as `facecap run` does
// (pipeline/stage_options.h); an Options::Check() error names its section once; and the report's
// renders of the reconstruction (report/report_renders.h): the frames they show, ground-truth error
// colours from the evaluation's vertex_errors.json, plain shading without, one framing for all.
//
// Small synthetic data only (a face-like surface of ~2 000 vertices, a few frames): a few seconds.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/landmarks_file.h"
#include "core/mesh_io.h"
#include "core/sequence.h"
#include "core/synthetic_surfaces.h"
#include "reconstruct/evaluate_reconstruct.h"
#include "report/report_renders.h"
#include "tests/support/session_text.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::RunFacecap;

// The session blocks: two cameras whose videos are never opened by the checks below.
const char* kSessionBlocks =
    "session: {name: t, length_unit: mm}\n"
    "cameras:\n"
    "  - {name: cam00, video: videos/cam00.avi}\n"
    "  - {name: cam01, video: videos/cam01.avi}\n"
    "calibration: {rig: rig.yaml}\n"
    "sync: {method: none}\n";

// 1-based line of the first line of `text` that starts with `prefix`.
int LineOf(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.rfind(prefix, 0) == 0) return n;
  }
  return -1;
}

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

int CountPoints(const std::string& feature_points_json) {
  std::ifstream in(feature_points_json);
  return static_cast<int>(nlohmann::json::parse(in)["points"].size());
}

// SESSION/reconstruct/sequence.ply + .pc2 and SESSION/landmarks/landmarks.json from a face-like
// sequence: what `facecap select SESSION` reads.
void WriteSelectInputs(const std::string& s) {
  const FaceLikeSequence face = MakeFaceLikeSequence(2000, 3);
  fs::create_directories(s + "/reconstruct");
  fs::create_directories(s + "/landmarks");
  WriteMesh(s + "/reconstruct/sequence.ply", face.sequence.FrameMesh(0));
  WriteSequencePc2(s + "/reconstruct/sequence.pc2", face.sequence);
  LandmarkSet set;
  for (const auto& [name, v] :
       {std::pair<std::string, int>("endocanthion_left", face.endocanthion_left),
        {"endocanthion_right", face.endocanthion_right}}) {
    Landmark l;
    l.name = name;
    l.vertex = v;
    set.landmarks.push_back(l);
  }
  WriteLandmarks(s + "/landmarks/landmarks.json", set);
}

TEST(StageCommands, SessionSectionThenFlags) {
  testing::TempDir dir;
  const std::string s = dir.File("s");
  fs::create_directories(s);
  WriteSelectInputs(s);
  std::string out;
  {
    SCOPED_TRACE("the select: section sets the stage's options");
    WriteText(s + "/session.yaml", std::string(kSessionBlocks) +
                                       "select:\n"
                                       "  selection: {num_points: 40, strategy: fps}\n"
                                       "  write_picture: false\n");
    ASSERT_EQ(RunFacecap("select " + s + " -q", &out), 0) << out;
    EXPECT_EQ(CountPoints(s + "/select/feature_points.json"), 40);
    EXPECT_FALSE(fs::exists(s + "/select/selection.png"));  // write_picture: false
    EXPECT_NE(out.find("wrote " + fs::absolute(s).string() + "/select/"), std::string::npos) << out;
  }
  {
    SCOPED_TRACE("a flag given overrides the section; the others stay the section's");
    ASSERT_EQ(RunFacecap("select " + s + " --points 30 -q", &out), 0) << out;
    EXPECT_EQ(CountPoints(s + "/select/feature_points.json"), 30);
    std::ifstream in(s + "/select/feature_points.json");
    EXPECT_EQ(nlohmann::json::parse(in)["strategy"], "fps");
    EXPECT_FALSE(fs::exists(s + "/select/selection.png"));
  }
  {
    SCOPED_TRACE("a bad key is refused by every stage command as by facecap run");
    const std::string text = std::string(kSessionBlocks) +
                             "select:\n"
                             "  selection: {num_points: 40}\n"
                             "capture:\n"
                             "  calibration_strid: 2\n";
    WriteText(s + "/session.yaml", text);
    const std::string expected = fs::absolute(s).string() + "/session.yaml:" +
                                 std::to_string(LineOf(text, "  calibration_strid")) +
                                 ": capture.calibration_strid: unknown key (known: ";
    const auto before = fs::last_write_time(s + "/select/feature_points.json");
    for (const std::string command :
         {"capture", "reconstruct", "landmarks", "select", "evaluate reconstruct", "run"}) {
      EXPECT_EQ(RunFacecap(command + " " + s, &out), 1) << command << "\n" << out;
      const std::string first = "facecap " + command.substr(0, command.find(' ')) + ": error: ";
      EXPECT_EQ(out.rfind(first + expected, 0), 0u) << command << "\n" << out;
      EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << command << "\n" << out;
    }
    for (const char* folder : {"capture", "evaluation", "report"}) {
      EXPECT_FALSE(fs::exists(s + "/" + folder)) << folder;
    }
    EXPECT_EQ(fs::last_write_time(s + "/select/feature_points.json"), before);
    EXPECT_EQ(CountPoints(s + "/select/feature_points.json"), 30);
  }
  {
    SCOPED_TRACE("a value out of its range is refused at its key's line");
    const std::string text = std::string(kSessionBlocks) +
                             "landmarks:\n"
                             "  mesh_only_warning_mm: 0\n";
    WriteText(s + "/session.yaml", text);
    ASSERT_EQ(RunFacecap("landmarks " + s, &out), 1) << out;
    EXPECT_EQ(out, "facecap landmarks: error: " + fs::absolute(s).string() +
                       "/session.yaml:" + std::to_string(LineOf(text, "  mesh_only_warning_mm")) +
                       ": landmarks.mesh_only_warning_mm: must be > 0 and <= 10000, got 0\n");
    // The same range reached through a flag (the flag takes it from the same table).
    WriteText(s + "/session.yaml", kSessionBlocks);
    ASSERT_EQ(RunFacecap("landmarks " + s + " --frames 0", &out), 2) << out;
    EXPECT_EQ(out, "facecap landmarks: error: --frames: must be 1 .. 1000000, got 0 (see --help)\n");
  }
  {
    SCOPED_TRACE("an Options::Check() error names its section once");
    const std::string text = std::string(kSessionBlocks) +
                             "animate:\n"
                             "  holdout_every: 1\n";
    WriteText(s + "/session.yaml", text);
    ASSERT_EQ(RunFacecap("landmarks " + s, &out), 1) << out;
    EXPECT_EQ(out, "facecap landmarks: error: " + fs::absolute(s).string() +
                       "/session.yaml:" + std::to_string(LineOf(text, "animate:")) +
                       ": animate: holdout_every must be 0 (none) or at least 2 (got 1)\n");
  }
  {
    SCOPED_TRACE("the session form refuses the file form's flags; the file form needs them");
    EXPECT_EQ(RunFacecap("select " + s + " --out elsewhere", &out), 2) << out;
    EXPECT_NE(out.find("--out goes without SESSION"), std::string::npos) << out;
    EXPECT_EQ(RunFacecap("select --points 5 --out " + dir.File("o"), &out), 2) << out;
    EXPECT_NE(out.find("--sequence is required without SESSION"), std::string::npos) << out;
  }
}

TEST(ShowcaseFrames, FirstLargestMotionLast) {
  PointCache cache;
  cache.num_points = 2;
  cache.num_samples = 5;
  // Frame f moves both points by w[f] mm along y: the largest motion is frame 2.
  const double w[5] = {0, 1, 3, 2, 0.5};
  for (int f = 0; f < 5; ++f) {
    for (int v = 0; v < 2; ++v) {
      cache.xyz.insert(cache.xyz.end(), {float(v), float(w[f]), 0.0f});
    }
  }
  std::vector<ShowcaseFrame> frames = ShowcaseFrames(cache, 0);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].index, 0);
  EXPECT_EQ(frames[0].role, "first");
  EXPECT_EQ(frames[1].index, 2);
  EXPECT_EQ(frames[1].role, "largest motion");
  EXPECT_NEAR(frames[1].motion_rms_mm, 3.0, 1e-6);
  EXPECT_EQ(frames[2].index, 4);
  EXPECT_EQ(frames[2].role, "last");
  // Anchored at frame 2, frame 0 and frame 4 are farthest (3 and 2.5): frame 0 is both.
  frames = ShowcaseFrames(cache, 2);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].role, "first, largest motion");
  EXPECT_EQ(frames[1].index, 4);
  EXPECT_THROW(ShowcaseFrames(cache, 5), InvalidInput);
  EXPECT_THROW(ShowcaseFrames(PointCache{}, 0), InvalidInput);
}

// Pixels of the mesh area (below the title) that are clearly red / blue / not grey, and the
// topmost and bottommost rows with anything drawn.
struct Pixels {
  int red = 0, blue = 0, coloured = 0, top = -1, bottom = -1;
};
Pixels Count(const Image& image) {
  Pixels p;
  for (int y = 48; y < 48 + kRenderSize; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const Rgb c = image.At(x, y);
      if (c != Rgb{255, 255, 255}) {
        if (p.top < 0) p.top = y;
        p.bottom = y;
      }
      p.red += c[0] > c[1] + 60 && c[0] > c[2] + 60;
      p.blue += c[2] > c[0] + 60 && c[2] > c[1] + 30;
      p.coloured += std::abs(c[0] - c[1]) > 12 || std::abs(c[1] - c[2]) > 12;
    }
  }
  return p;
}

TEST(ReconstructionRenders, ErrorColoursWithGroundTruthPlainWithout) {
  testing::TempDir dir;
  const std::string s = dir.File("s");
  fs::create_directories(s + "/reconstruct");
  fs::create_directories(s + "/evaluation/reconstruct");
  const FaceLikeSequence face = MakeFaceLikeSequence(2000, 1);
  const Mesh mesh = face.sequence.FrameMesh(0);
  const PositionsD p0 = MeshPositions(mesh);
  const int n = static_cast<int>(p0.rows());
  WriteMesh(s + "/reconstruct/reference.ply", mesh);
  WriteMesh(s + "/reconstruct/sequence.ply", mesh);
  // Five tracked frames from synchronized frame 10, moving up (+y) by w[f] times a tenth of the
  // face's height: the largest motion is frame 12.
  const double height = p0.col(1).maxCoeff() - p0.col(1).minCoeff();
  const double w[5] = {0, 0.5, 1, 0.5, 0.2};
  PointCache cache;
  cache.num_points = n;
  cache.num_samples = 5;
  cache.start_frame = 10;
  for (int f = 0; f < 5; ++f) {
    for (int v = 0; v < n; ++v) {
      cache.xyz.insert(cache.xyz.end(),
                       {float(p0(v, 0)), float(p0(v, 1) + 0.1 * height * w[f]), float(p0(v, 2))});
    }
  }
  WritePc2(s + "/reconstruct/sequence.pc2", cache);

  // The evaluation's per-vertex errors: the reference half outside (+), half inside (-); the
  // frames all outside.
  nlohmann::json errors;
  errors["colour_limit_mm"] = 0.5;
  std::vector<double> reference(n), outside(n, 0.5);
  const double mid = 0.5 * (p0.col(0).maxCoeff() + p0.col(0).minCoeff());
  for (int v = 0; v < n; ++v) reference[v] = p0(v, 0) > mid ? 0.5 : -0.5;
  errors["reference"] = {{"frame", 10},
                         {"signed_error_mm", reference},
                         {"geometry", {{"rms_mm", 0.5}, {"p95_mm", 0.5}, {"max_mm", 0.5}}}};
  errors["frames"] = nlohmann::json::array();
  for (const auto& [index, role] :
       {std::pair<int, std::string>(0, "first"), {2, "largest motion"}, {4, "last"}}) {
    errors["frames"].push_back({{"index", index},
                                {"frame", 10 + index},
                                {"role", role},
                                {"motion_rms_mm", 0.1 * height * w[index]},
                                {"geometry", {{"rms_mm", 0.5}, {"p95_mm", 0.5}, {"max_mm", 0.5}}},
                                {"signed_error_mm", outside}});
  }
  const std::string errors_path = s + "/evaluation/reconstruct/vertex_errors.json";
  std::ofstream(errors_path) << errors.dump();

  std::string note;
  {
    SCOPED_TRACE("with the evaluation's errors: coloured, with a colour bar");
    const std::vector<ReportPicture> pictures = ReconstructionRenders(s, &note);
    EXPECT_EQ(note, "");
    ASSERT_EQ(pictures.size(), 4u);
    const char* names[] = {"render_reference.png", "render_frame_0010.png", "render_frame_0012.png",
                           "render_frame_0014.png"};
    for (size_t k = 0; k < 4; ++k) {
      EXPECT_EQ(pictures[k].file, names[k]);
      EXPECT_EQ(pictures[k].image.width, kRenderSize);
      EXPECT_EQ(pictures[k].image.height, kRenderSize + 48 + 64);
    }
    EXPECT_NE(pictures[2].caption.find("largest motion"), std::string::npos);
    const Pixels ref = Count(pictures[0].image), first = Count(pictures[1].image),
                 largest = Count(pictures[2].image);
    // The reference: both halves at full colour; a frame: red only.
    EXPECT_GT(ref.red, 5000);
    EXPECT_GT(ref.blue, 5000);
    EXPECT_GT(first.red, 10000);
    EXPECT_EQ(first.blue, 0);
    // One framing: the frame that moved up by a tenth of the face is drawn higher by a tenth of
    // the face's drawn height (each render fitted on its own would draw both at the same place).
    const double expected_shift = 0.1 * (first.bottom - first.top);
    EXPECT_GT(expected_shift, 20);
    EXPECT_NEAR(first.top - largest.top, expected_shift, 0.15 * expected_shift);
  }
  {
    SCOPED_TRACE("errors that do not match the meshes: plain, and said");
    errors["reference"]["signed_error_mm"] = std::vector<double>(n - 1, 0.5);
    for (auto& f : errors["frames"]) f["signed_error_mm"] = std::vector<double>(3, 0.5);
    std::ofstream(errors_path) << errors.dump();
    const std::vector<ReportPicture> pictures = ReconstructionRenders(s, &note);
    EXPECT_NE(note.find("does not match the meshes"), std::string::npos) << note;
    ASSERT_EQ(pictures.size(), 4u);
    EXPECT_EQ(pictures[0].image.height, kRenderSize + 48);
  }
  {
    SCOPED_TRACE("without ground truth: plain shading, frames chosen the same way");
    fs::remove(errors_path);
    const std::vector<ReportPicture> pictures = ReconstructionRenders(s, &note);
    EXPECT_NE(note.find("plain renders"), std::string::npos) << note;
    ASSERT_EQ(pictures.size(), 4u);
    EXPECT_EQ(pictures[2].file, "render_frame_0012.png");
    for (const ReportPicture& p : pictures) {
      EXPECT_EQ(p.image.height, kRenderSize + 48);
      const Pixels c = Count(p.image);
      EXPECT_GT(c.top, 0) << p.file;       // the mesh is drawn
      EXPECT_EQ(c.coloured, 0) << p.file;  // in grey
    }
  }
  {
    SCOPED_TRACE("nothing reconstructed: no picture, and a note naming the stage");
    fs::remove_all(s + "/reconstruct");
    EXPECT_TRUE(ReconstructionRenders(s, &note).empty());
    EXPECT_NE(note.find("`facecap reconstruct` writes them"), std::string::npos) << note;
  }
}

TEST(ReportBarChart, OneBarPerLabelAndBadInput) {
  const Image chart = BarChart("t", {"a", "bb"}, {1.0, 2.0}, "s", 1.5);
  EXPECT_EQ(chart.width, 700);
  EXPECT_GT(chart.height, 40);
  EXPECT_THROW(BarChart("t", {"a"}, {1.0, 2.0}, "s"), InvalidInput);
  EXPECT_THROW(BarChart("t", {}, {}, "s"), InvalidInput);
}

}  // namespace
}  // namespace facecap
