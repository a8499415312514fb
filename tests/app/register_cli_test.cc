// `facecap register` as a user runs it: per-frame meshes of one face with different topologies in,
// SEQ.ply + SEQ.pc2 out, which `facecap select` accepts; per-frame landmarks; and bad input, which
// must end in one error line, a non-zero exit and no output file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/landmarks_file.h"
#include "core/mesh_io.h"
#include "core/sequence.h"
#include "reconstruct/register.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::RunFacecap;
using testing::TempDir;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::set<std::string> FolderEntries(const std::string& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) {
    names.insert(entry.path().filename().string());
  }
  return names;
}

const CanonicalFace& Canonical() {
  static const CanonicalFace face = LoadCanonicalFace();
  return face;
}

std::vector<double> JawDrop(double weight) {
  std::vector<double> weights(ExpressionNames().size(), 0.0);
  weights[size_t(ExpressionIndex("jaw_drop"))] = weight;
  return weights;
}

Mesh WithPositions(Mesh mesh, const PositionsF& positions) {
  SetMeshPositions(mesh, positions);
  return mesh;
}

class RegisterCli : public ::testing::Test {
 protected:
  // Runs a command that must fail; checks the one error line (the only line with -q; without,
  // with `also_verbose`, progress lines may come before it) and that nothing was written.
  void ExpectFailure(const std::string& arguments, const std::string& expected,
                     const std::string& why, bool also_verbose = false) {
    for (const bool quiet : {true, false}) {
      if (!quiet && !also_verbose) continue;
      SCOPED_TRACE(why + ": facecap " + arguments + (quiet ? " -q" : ""));
      const std::set<std::string> before = FolderEntries(dir_.path());
      std::string output;
      const int code = RunFacecap(arguments + (quiet ? " -q" : ""), &output);
      EXPECT_GT(code, 0) << "succeeded, or killed by a signal";
      const std::vector<std::string> lines = Lines(output);
      ASSERT_FALSE(lines.empty());
      if (quiet) {
        EXPECT_EQ(lines.size(), 1u) << "output:\n" << output;
      }
      int errors = 0;
      for (const std::string& line : lines) errors += line.find("error") != std::string::npos;
      EXPECT_EQ(errors, 1) << "output:\n" << output;
      EXPECT_EQ(lines.back().rfind("facecap register: error: ", 0), 0u) << lines.back();
      EXPECT_NE(lines.back().find(expected), std::string::npos) << lines.back();
      EXPECT_EQ(FolderEntries(dir_.path()), before) << "a file was left behind";
    }
  }

  // Writes the canonical face (468 vertices) as frames/f_000.ply ... with `frames` frames, each
  // moved by 0.5 mm along x from the one before: small and fast, for the error paths.
  void WriteSmallFrames(int frames) {
    fs::create_directory(dir_.File("small"));
    for (int f = 0; f < frames; ++f) {
      Mesh mesh = Canonical().mesh;
      for (const auto v : mesh.vertices()) mesh.point(v).x() += 0.5 * f;
      WriteMesh(SmallFrame(f), mesh);
    }
  }
  std::string SmallFrame(int f) const {
    char name[32];
    std::snprintf(name, sizeof name, "small/f_%03d.ply", f);
    return dir_.File(name);
  }

  TempDir dir_;
};

TEST_F(RegisterCli, HelpNamesTheOptions) {
  std::string output;
  ASSERT_EQ(RunFacecap("--help", &output), 0);
  EXPECT_NE(output.find("register"), std::string::npos) << output;
  ASSERT_EQ(RunFacecap("register --help", &output), 0);
  for (const char* option : {"--meshes", "--out", "--landmarks", "--mm-per-unit", "--stiffness",
                             "--max-distance-mm", "--report"}) {
    EXPECT_NE(output.find(option), std::string::npos) << option << "\n" << output;
  }
}

TEST_F(RegisterCli, RegistersIndependentMeshesIntoASequenceThatSelectReads) {
  // Frame 0: the face refined to 1 833 vertices (the template); frames 1 and 2: the same face
  // refined to 5 425 vertices (another topology), the jaw opening to 0.2 and 0.4.
  const RefinedFace a = RefineFace(Canonical(), 1900, 1, 0.0, 0.0);
  const RefinedFace b = RefineFace(Canonical(), 5600, 1, 0.0, 0.0);
  const ExpressionModel model_a(a), model_b(b);
  fs::create_directory(dir_.File("frames"));
  const double weights[3] = {0.0, 0.2, 0.4};
  std::vector<PositionsF> truth;
  for (int f = 0; f < 3; ++f) {
    const Mesh mesh = f == 0 ? a.mesh : WithPositions(b.mesh, model_b.Pose(JawDrop(weights[f])));
    WriteMesh(dir_.File("frames/f_00" + std::to_string(f) + ".ply"), mesh);
    truth.push_back(model_a.Pose(JawDrop(weights[f])));
  }

  std::string output;
  const std::string out = dir_.File("seq.ply");
  ASSERT_EQ(RunFacecap("register --meshes '" + dir_.File("frames/f_*.ply") + "' --out " + out +
                           " --report " + dir_.File("report.json"),
                       &output),
            0)
      << output;
  EXPECT_NE(output.find("wrote " + out + " and " + dir_.File("seq.pc2")), std::string::npos)
      << output;
  // Only the outputs were added: no temporary file left behind.
  EXPECT_EQ(FolderEntries(dir_.path()),
            (std::set<std::string>{"frames", "seq.ply", "seq.pc2", "report.json"}));

  const MeshSequence sequence = LoadSequence(out, dir_.File("seq.pc2"));
  ASSERT_EQ(sequence.num_frames(), 3);
  ASSERT_EQ(sequence.num_vertices(), int(a.mesh.n_vertices()));
  EXPECT_EQ(sequence.topology().n_faces(), a.mesh.n_faces());
  EXPECT_LT((sequence.Frame(0) - MeshPositions(a.mesh).cast<float>()).cwiseAbs().maxCoeff(), 1e-4);
  for (int f = 1; f < 3; ++f) {
    const Mesh target = ReadMesh(dir_.File("frames/f_00" + std::to_string(f) + ".ply"));
    const SurfaceLocator surface(MeshTriangles(target), MeshPositions(target));
    // Surface distance where the closest point is not on the target's boundary (beyond it, as
    // under the opened jaw's outline, the template has no surface to lie on).
    double surface_sum = 0, error_sum = 0;
    int on_surface = 0;
    for (int v = 0; v < sequence.num_vertices(); ++v) {
      const Eigen::Vector3d p = sequence.Frame(f).row(v).cast<double>().transpose();
      const SurfaceLocator::Hit hit = surface.Closest(p);
      if (!hit.on_boundary) surface_sum += hit.distance * hit.distance, ++on_surface;
      error_sum += (sequence.Frame(f).row(v) - truth[size_t(f)].row(v)).squaredNorm();
    }
    const double surface_rms = std::sqrt(surface_sum / on_surface);
    const double error_rms = std::sqrt(error_sum / sequence.num_vertices());
    const double motion_rms =
        std::sqrt((truth[size_t(f)] - truth[0]).rowwise().squaredNorm().mean());
    // Measured: surface 0.005 / 0.004 mm RMS; correspondence 0.60 / 1.13 mm RMS at 1.78 / 3.56
    // mm RMS of jaw motion (34 % / 32 %: the jaw opens downwards along the chin's front, motion
    // along the surface that geometry sees only in part, see reconstruct/register.h).
    std::printf("frame %d: surface %.4f mm RMS, correspondence %.3f mm RMS, motion %.3f mm RMS\n",
                f, surface_rms, error_rms, motion_rms);
    EXPECT_LT(surface_rms, 0.02) << "frame " << f;
    EXPECT_LT(error_rms, 0.45 * motion_rms) << "frame " << f;
  }

  std::ifstream report_file(dir_.File("report.json"));
  const nlohmann::json report = nlohmann::json::parse(report_file);
  ASSERT_EQ(report["frames"].size(), 3u);
  EXPECT_EQ(report["vertices"], int(a.mesh.n_vertices()));
  EXPECT_EQ(report["frames"][2]["target_vertices"], int(b.mesh.n_vertices()));
  EXPECT_LT(report["frames"][2]["rms_distance_mm"].get<double>(), 0.05);
  EXPECT_GT(report["frames"][2]["kept_percent"].get<double>(), 90.0);

  // The selection stage takes the result as it is.
  ASSERT_EQ(
      RunFacecap("select --sequence " + out + " --cache " + dir_.File("seq.pc2") +
                     " --mm-per-unit 1 --points 40 --no-picture -q --out " + dir_.File("select"),
                 &output),
      0)
      << output;
  EXPECT_TRUE(fs::exists(dir_.File("select/feature_points.json")));
}

TEST_F(RegisterCli, LandmarkFilesGuideTheRegistration) {
  WriteSmallFrames(2);
  // Frame 0 names template vertices; frame 1 gives positions: the mouth corners and the chin
  // pulled 2 mm further than the 0.5 mm the whole face moved.
  fs::create_directory(dir_.File("lm"));
  const Mesh frame1 = ReadMesh(SmallFrame(1));
  LandmarkSet on_template, on_frame1;
  for (const int v : {61, 291, 152}) {
    on_template.landmarks.push_back({"p" + std::to_string(v), v, std::nullopt});
    on_frame1.landmarks.push_back({"p" + std::to_string(v), -1,
                                   Eigen::Vector3d(frame1.point(frame1.vertex_handle(unsigned(v))) +
                                                   Eigen::Vector3d(0, -2, 0))});
  }
  on_frame1.landmarks.push_back({"unmatched", -1, Eigen::Vector3d(0, 0, 0)});  // ignored
  WriteLandmarks(dir_.File("lm/f_000.json"), on_template);
  WriteLandmarks(dir_.File("lm/f_001.json"), on_frame1);
  std::string output;
  ASSERT_EQ(RunFacecap("register -q --meshes " + dir_.File("small") + " --landmarks " +
                           dir_.File("lm") + " --landmark-weight 1 --out " + dir_.File("seq.ply"),
                       &output),
            0)
      << output;
  const MeshSequence sequence = LoadSequence(dir_.File("seq.ply"), dir_.File("seq.pc2"));
  ASSERT_EQ(sequence.num_frames(), 2);
  for (const int v : {61, 291, 152}) {
    const Eigen::Vector3d got = sequence.Frame(1).row(v).cast<double>().transpose();
    const Eigen::Vector3d wanted =
        frame1.point(frame1.vertex_handle(unsigned(v))) + Eigen::Vector3d(0, -2, 0);
    // Pulled most of the way to the landmark (the surface holds it back where the landmark
    // leaves the surface).
    EXPECT_LT((got - wanted).norm(), 0.8) << "vertex " << v;
  }
  // Vertices far from the landmarks just follow the surface's 0.5 mm motion.
  const int forehead = 10;  // MediaPipe's top of the forehead
  EXPECT_NEAR(sequence.Frame(1)(forehead, 0) - sequence.Frame(0)(forehead, 0), 0.5, 0.2);

  ExpectFailure("register --meshes " + dir_.File("small") + " --landmarks '" +
                    dir_.File("lm/f_000.json") + "' --out " + dir_.File("other.ply"),
                "1 landmark files for 2 meshes", "one landmark file for two meshes");
}

TEST_F(RegisterCli, BadInputEndsInOneErrorLineAndWritesNothing) {
  WriteSmallFrames(2);
  const std::string out = " --out " + dir_.File("seq.ply");
  ExpectFailure("register --meshes '" + dir_.File("small/none_*.ply") + "'" + out,
                "no file matches the pattern", "no files");
  ExpectFailure("register --meshes " + dir_.File("missing_folder") + out, "no such file",
                "a folder that does not exist");
  ExpectFailure("register --meshes " + dir_.File("small") + " --out " + dir_.File("seq.obj"),
                "give a .ply name", "an OBJ output");
  ExpectFailure(
      "register --meshes " + dir_.File("small") + " --out " + dir_.File("nowhere/seq.ply"),
      "does not exist", "an output folder that does not exist");
  ExpectFailure("register --meshes " + dir_.File("small") + out + " --stiffness 1,2",
                "stiffness[1] = 2", "an increasing stiffness schedule");
  ExpectFailure("register --meshes " + dir_.File("small") + out + " --stiffness 1,x",
                "'x' is not a number", "a stiffness that is not a number");

  // An unreadable frame, then a frame with a NaN coordinate: the error names the file.
  {
    std::ofstream garbage(SmallFrame(2));
    garbage << "ply\nformat ascii 1.0\nelement vertex 3\nthis is not a mesh\n";
  }
  ExpectFailure("register --meshes " + dir_.File("small") + out, "f_002.ply", "a broken mesh");
  fs::remove(SmallFrame(2));
  Mesh nan_mesh = Canonical().mesh;
  nan_mesh.point(nan_mesh.vertex_handle(7)).y() = std::nan("");
  WriteMesh(SmallFrame(2), nan_mesh);
  ExpectFailure("register --meshes " + dir_.File("small") + out, "f_002.ply", "a NaN", true);
  fs::remove(SmallFrame(2));

  // A frame that does not overlap the template (other units): the error names it.
  Mesh far = Canonical().mesh;
  for (const auto v : far.vertices()) far.point(v) *= 10.0;
  WriteMesh(SmallFrame(2), far);
  ExpectFailure("register --meshes " + dir_.File("small") + out, "f_002.ply (frame 2)",
                "a frame in other units");
}

}  // namespace
}  // namespace facecap
