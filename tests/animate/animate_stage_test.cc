// `facecap animate SESSION` as a stage on a small synthetic session: the canonical face refined to
// about 2 000 vertices performs a 48-frame range of motion (the "tracked" take: the truth plus
// 0.05 mm of tracking noise) and a 30-frame speech-like take (another capture of the same face);
// 5 % of the vertices, the landmarks among them, are the feature points. Trained on the tracked
// take, the stage reconstructs its own trajectories, those of a C3D written by `facecap export`
// (round trip; in metres and reordered too) and those of the other capture, each against the
// ground truth; every error case is one exception and writes nothing; the command prints one line.
//
// One TEST: the performances are the expensive part; each check is a SCOPED_TRACE section.
#include "animate/animate_stage.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "core/error.h"
#include "core/geometry.h"
#include "core/mesh_io.h"
#include "core/sequence.h"
#include "export/c3d.h"
#include "export/export_stage.h"
#include "interpolate/sensor_placement.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"
#include "synth/synth_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Fixture {
  MeshSequence rom;     // the true range of motion
  MeshSequence speech;  // the true speech-like take, same topology
  std::vector<int> points;
  std::vector<std::string> names;  // landmark names ("" for the others)
};

Fixture MakeFixture() {
  Fixture f;
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 2000, 3);
  const ExpressionModel model(face);
  f.rom = Perform(model, RangeOfMotionTimeline(48, CompactRangeOfMotionPoses()));
  f.speech = Perform(model, SpeechLikeTimeline(30, 7));
  for (const auto& [name, canonical] : SynthCanonicalLandmarks()) {
    f.points.push_back(model.CanonicalVertex(canonical));
    f.names.push_back(name);
  }
  const int n = static_cast<int>(std::lround(0.05 * f.rom.num_vertices()));
  PadWithFarthestPoints(BuildAdjacency(f.rom.topology()), f.rom.Frame(0).cast<double>(), n,
                        &f.points);
  f.names.resize(f.points.size());
  return f;
}

// The truth plus Gaussian noise of sigma mm per coordinate (what tracking gives).
MeshSequence Noisy(const MeshSequence& s, double sigma, uint32_t seed) {
  MeshSequence out = s;
  std::mt19937 random(seed);
  std::normal_distribution<float> noise(0.0f, static_cast<float>(sigma));
  for (int f = 0; f < out.num_frames(); ++f) {
    auto x = out.MutableFrame(f);
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] += noise(random);
  }
  return out;
}

// SESSION/reconstruct/sequence.{ply,pc2} and SESSION/select/feature_points.json.
void WriteSession(const std::string& s, const MeshSequence& tracked, const Fixture& f,
                  const std::vector<int>& points) {
  fs::create_directories(s + "/reconstruct");
  fs::create_directories(s + "/select");
  WriteMesh(s + "/reconstruct/sequence.ply", tracked.FrameMesh(0));
  WriteSequencePc2(s + "/reconstruct/sequence.pc2", tracked, 7.0f);
  json doc;
  doc["strategy"] = "fps";
  doc["mm_per_unit"] = 1.0;
  doc["points"] = json::array();
  for (size_t i = 0; i < points.size(); ++i) {
    json e = {{"vertex", points[i]}, {"role", f.names[i].empty() ? "farthest" : "landmark"}};
    if (!f.names[i].empty()) e["name"] = f.names[i];
    if (points[i] < tracked.num_vertices()) {
      const auto x = tracked.Frame(0).row(points[i]);
      e["position"] = {x(0), x(1), x(2)};
    }
    doc["points"].push_back(e);
  }
  std::ofstream(s + "/select/feature_points.json") << doc.dump(1);
}

// RMS over every vertex and frame of the distance between two sequences of one topology, mm.
double Rms(const MeshSequence& a, const MeshSequence& b) {
  EXPECT_EQ(a.num_frames(), b.num_frames());
  double sum = 0;
  size_t count = 0;
  for (int f = 0; f < std::min(a.num_frames(), b.num_frames()); ++f) {
    sum += (a.Frame(f) - b.Frame(f)).cast<double>().rowwise().squaredNorm().sum();
    count += a.num_vertices();
  }
  return std::sqrt(sum / count);
}

// The RMS motion of a take: its distance from its own frame 0 (what "no animation" would err).
double MotionRms(const MeshSequence& s) {
  double sum = 0;
  for (int f = 0; f < s.num_frames(); ++f) {
    sum += (s.Frame(f) - s.Frame(0)).cast<double>().rowwise().squaredNorm().sum();
  }
  return std::sqrt(sum / (double(s.num_frames()) * s.num_vertices()));
}

double MaxDifference(const MeshSequence& a, const MeshSequence& b) {
  double m = 0;
  for (int f = 0; f < a.num_frames(); ++f) {
    m = std::max(m, double((a.Frame(f) - b.Frame(f)).cwiseAbs().maxCoeff()));
  }
  return m;
}

MeshSequence Animated(const std::string& dir) {
  return LoadSequence(dir + "/sequence.ply", dir + "/sequence.pc2");
}

// Runs the job expecting exception E whose message contains every one of `parts`, and that the
// output folder was not written.
template <typename E>
void ExpectRefused(const AnimateJob& job, const std::vector<std::string>& parts) {
  try {
    RunAnimate(job);
    ADD_FAILURE() << "no error";
  } catch (const E& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(job.out_dir.empty() ? job.session + "/animate" : job.out_dir));
}

TEST(AnimateStage, TrainReconstructRoundTripsAndErrors) {
  testing::TempDir dir;
  const Fixture f = MakeFixture();
  const int V = f.rom.num_vertices(), N = static_cast<int>(f.points.size());
  ASSERT_GT(V, 1500);
  const MeshSequence tracked = Noisy(f.rom, 0.05, 3);
  const std::string s = dir.File("s");
  WriteSession(s, tracked, f, f.points);
  // Reference figures: the motion itself, and the noise the tracked take carries.
  const double rom_motion = MotionRms(f.rom), speech_motion = MotionRms(f.speech);
  ASSERT_GT(rom_motion, 1.0);
  ASSERT_GT(speech_motion, 0.5);

  AnimateJob job;
  job.session = s;
  MeshSequence own;
  {
    SCOPED_TRACE("the session's own trajectories: the dense take back, near the truth");
    const AnimateResult r = RunAnimate(job);
    EXPECT_EQ(r.num_vertices, V);
    EXPECT_EQ(r.num_points, N);
    EXPECT_EQ(r.k, 4);
    EXPECT_EQ(r.training_frames, 48);
    EXPECT_EQ(r.frames, 48);
    EXPECT_EQ(r.source, "tracked");
    for (const char* file : {"weights.bin", "animate.json", "sequence.ply", "sequence.pc2"}) {
      EXPECT_TRUE(fs::is_regular_file(s + "/animate/" + file)) << file;
    }
    own = Animated(s + "/animate");
    ASSERT_EQ(own.num_vertices(), V);
    ASSERT_EQ(own.num_frames(), 48);
    EXPECT_EQ(ReadPc2(s + "/animate/sequence.pc2").start_frame, 7.0f);
    // Against the truth: 5 % of a 1 800-vertex face with k = 4 leaves a model error of about
    // 0.17 mm (4 % of the 4.2 mm motion; measured: 0.165), the noise mostly averaged out.
    const double truth_rms = Rms(own, f.rom);
    EXPECT_LT(truth_rms, 0.25) << "motion RMS " << rom_motion;
    EXPECT_LT(truth_rms, 0.06 * rom_motion);
    // The fit against the tracked frames is what animate.json says, and includes the noise.
    EXPECT_NEAR(r.fit.rms_mm, Rms(own, tracked), 1e-4);
    EXPECT_GT(r.fit.rms_mm, 0.05);
    EXPECT_GE(r.fit.p95_mm, r.fit.rms_mm);
    EXPECT_GE(r.fit.max_mm, r.fit.p95_mm);
    // Left-out frames (every 5th: 9 of 48): worse than in-sample, still far below the motion.
    EXPECT_EQ(r.left_out.frames, 9);
    EXPECT_EQ(r.left_out_training_frames, 39);
    EXPECT_LT(r.left_out.rms_mm, 0.1 * rom_motion);
    // Stored bytes and compression as documented (12 + 40k bytes per vertex and more).
    EXPECT_EQ(r.weights_bytes, static_cast<int64_t>(fs::file_size(s + "/animate/weights.bin")));
    EXPECT_EQ(r.weights_bytes, ReadInfluenceWeights(s + "/animate/weights.bin").StoredBytes());
    EXPECT_NEAR(r.compression,
                double(48) * V * 12 / (double(48) * N * 12 + double(r.weights_bytes)), 1e-9);
    std::ifstream in(s + "/animate/animate.json");
    const json j = json::parse(in);
    EXPECT_EQ(j["points"].get<int>(), N);
    EXPECT_NEAR(j["fit"]["training_frames"]["rms_mm"].get<double>(), r.fit.rms_mm, 1e-12);
    EXPECT_EQ(j["fit"]["left_out_frames"]["frames"].get<int>(), 9);
    EXPECT_EQ(j["bytes"]["weights"].get<int64_t>(), r.weights_bytes);
    EXPECT_NE(r.ToText().find("left-out frames"), std::string::npos);
  }
  {
    SCOPED_TRACE("a C3D written by facecap export: the same animation (mm, m, any order)");
    ExportInputs e;
    e.session = s;
    ExportOptions c3d;
    c3d.formats = "c3d";
    RunExport(e, c3d);
    job.trajectories = s + "/export/feature_points.c3d";
    job.out_dir = dir.File("from_c3d");
    const AnimateResult r = RunAnimate(job);
    EXPECT_EQ(r.source, "c3d");
    const MeshSequence a = Animated(job.out_dir);
    EXPECT_LT(MaxDifference(a, own), 1e-3);
    EXPECT_EQ(ReadPc2(job.out_dir + "/sequence.pc2").start_frame, 7.0f);

    // The same markers in metres, in reverse order.
    C3dFile c = ReadC3d(job.trajectories);
    MarkerTrajectories m = c.points;
    m.units = "m";
    std::reverse(m.labels.begin(), m.labels.end());
    m.descriptions.clear();
    const int n = m.num_points();
    for (int fr = 0; fr < m.num_frames; ++fr) {
      for (int i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
          m.xyz[(size_t(fr) * n + i) * 3 + k] =
              c.points.xyz[(size_t(fr) * n + (n - 1 - i)) * 3 + k] / 1000.0f;
        }
      }
    }
    WriteC3d(dir.File("metres.c3d"), m);
    job.trajectories = dir.File("metres.c3d");
    job.out_dir = dir.File("from_metres");
    RunAnimate(job);
    EXPECT_LT(MaxDifference(Animated(job.out_dir), own), 1e-3);
  }
  {
    SCOPED_TRACE("another capture of the same face: the speech take from its feature points");
    const MeshSequence& other = f.speech;
    WriteMesh(dir.File("speech.ply"), other.FrameMesh(0));
    WriteSequencePc2(dir.File("speech.pc2"), other, 100.0f);
    job.trajectories.clear();
    job.sequence = dir.File("speech.ply");
    job.cache = dir.File("speech.pc2");
    job.out_dir = dir.File("from_speech");
    const AnimateResult r = RunAnimate(job);
    EXPECT_EQ(r.source, "sequence");
    EXPECT_EQ(r.frames, 30);
    const MeshSequence a = Animated(job.out_dir);
    ASSERT_EQ(a.num_frames(), 30);
    EXPECT_EQ(ReadPc2(job.out_dir + "/sequence.pc2").start_frame, 100.0f);
    // A performance the weights never saw, trained on a noisy range of motion: measured 0.102 mm
    // RMS, 7 % of the take's own 1.4 mm motion.
    const double rms = Rms(a, f.speech);
    EXPECT_LT(rms, 0.15) << "speech motion RMS " << speech_motion;
    EXPECT_LT(rms, 0.1 * speech_motion);
    EXPECT_NEAR(r.against_sequence.rms_mm, rms, 1e-3);
    job.sequence.clear();
    job.cache.clear();
  }

  // Error cases: one exception each, nothing written.
  job.out_dir.clear();
  fs::remove_all(s + "/animate");
  {
    SCOPED_TRACE("too few training frames for k");
    AnimateJob k8 = job;
    k8.options.k = 16;  // needs 49 frames; the take has 48
    ExpectRefused<InvalidInput>(k8, {"k = 16", "needs at least 49 training frames", "has 48"});
  }
  {
    SCOPED_TRACE("a C3D with other marker names or counts, or a NaN");
    C3dFile c = ReadC3d(s + "/export/feature_points.c3d");
    MarkerTrajectories renamed = c.points;
    renamed.labels[5] = "somebody_else";
    WriteC3d(dir.File("renamed.c3d"), renamed);
    AnimateJob bad = job;
    bad.trajectories = dir.File("renamed.c3d");
    ExpectRefused<InvalidInput>(
        bad, {"'" + c.points.labels[5] + "' is missing", "has " + std::to_string(N) + " markers",
              std::to_string(N) + " feature points"});

    MarkerTrajectories fewer = c.points;
    fewer.labels.pop_back();
    fewer.descriptions.clear();
    fewer.xyz.clear();
    for (int fr = 0; fr < c.points.num_frames; ++fr) {
      for (int i = 0; i < N - 1; ++i) {
        for (int k = 0; k < 3; ++k) fewer.xyz.push_back(c.points.xyz[(size_t(fr) * N + i) * 3 + k]);
      }
    }
    WriteC3d(dir.File("fewer.c3d"), fewer);
    bad.trajectories = dir.File("fewer.c3d");
    ExpectRefused<InvalidInput>(bad, {"'" + c.points.labels.back() + "' is missing",
                                      "has " + std::to_string(N - 1) + " markers"});

    MarkerTrajectories more = c.points;
    more.labels.push_back("extra_marker");
    more.descriptions.clear();
    more.xyz.clear();
    for (int fr = 0; fr < c.points.num_frames; ++fr) {
      for (int i = 0; i <= N; ++i) {
        for (int k = 0; k < 3; ++k) {
          more.xyz.push_back(c.points.xyz[(size_t(fr) * N + std::min(i, N - 1)) * 3 + k]);
        }
      }
    }
    WriteC3d(dir.File("more.c3d"), more);
    bad.trajectories = dir.File("more.c3d");
    ExpectRefused<InvalidInput>(bad, {"'extra_marker' is not one",
                                      "has " + std::to_string(N + 1) + " markers"});

    MarkerTrajectories nan = c.points;
    nan.xyz[(size_t(12) * N + 3) * 3 + 1] = std::nanf("");
    WriteC3d(dir.File("nan.c3d"), nan);
    bad.trajectories = dir.File("nan.c3d");
    ExpectRefused<InvalidInput>(bad, {"'" + c.points.labels[3] + "'", "frame 12"});

    MarkerTrajectories inches = c.points;
    inches.units = "in";
    WriteC3d(dir.File("inches.c3d"), inches);
    bad.trajectories = dir.File("inches.c3d");
    ExpectRefused<InvalidInput>(bad, {"POINT:UNITS is 'in'"});
  }
  {
    SCOPED_TRACE("another capture of another topology");
    const Mesh coarse = RefineFace(LoadCanonicalFace(), 468).mesh;
    WriteMesh(dir.File("coarse.ply"), coarse);
    AnimateJob bad = job;
    bad.sequence = dir.File("coarse.ply");
    ExpectRefused<TopologyError>(bad, {"is not in the topology", std::to_string(V) + " vertices"});
  }
  {
    SCOPED_TRACE("feature points outside the topology");
    std::vector<int> outside = f.points;
    outside[7] = V + 10;
    WriteSession(s, tracked, f, outside);
    ExpectRefused<TopologyError>(job, {"vertex " + std::to_string(V + 10), "another mesh"});
    WriteSession(s, tracked, f, f.points);
  }
  {
    SCOPED_TRACE("missing inputs name the stage that writes them");
    fs::rename(s + "/select/feature_points.json", dir.File("fp.json"));
    ExpectRefused<IoError>(job, {"feature_points.json", "facecap select"});
    fs::rename(dir.File("fp.json"), s + "/select/feature_points.json");
    fs::rename(s + "/reconstruct/sequence.pc2", dir.File("seq.pc2"));
    ExpectRefused<IoError>(job, {"reconstruct/sequence.pc2", "facecap reconstruct"});
    fs::rename(dir.File("seq.pc2"), s + "/reconstruct/sequence.pc2");
  }
  {
    SCOPED_TRACE("the command: a summary, or one error line and exit 1");
    std::string out;
    ASSERT_EQ(testing::RunFacecap("animate " + s + " -q --holdout-every 0", &out), 0) << out;
    EXPECT_NE(out.find("fit             training frames"), std::string::npos) << out;
    EXPECT_NE(out.find("not measured (holdout_every = 0)"), std::string::npos) << out;
    // session.yaml's animate: section, then the flags over it; a bad key there is refused.
    std::ofstream(s + "/session.yaml") << "session: {name: tiny}\nanimate: {holdout_every: 0}\n";
    ASSERT_EQ(testing::RunFacecap("animate " + s + " -q", &out), 0) << out;
    EXPECT_NE(out.find("not measured (holdout_every = 0)"), std::string::npos) << out;
    ASSERT_EQ(testing::RunFacecap("animate " + s + " -q --holdout-every 4", &out), 0) << out;
    EXPECT_NE(out.find("(every 4th, 12 frames"), std::string::npos) << out;
    std::ofstream(s + "/session.yaml") << "session: {name: tiny}\nanimate: {kk: 3}\n";
    fs::remove_all(s + "/animate");
    EXPECT_EQ(testing::RunFacecap("animate " + s + " -q", &out), 1) << out;
    EXPECT_NE(out.find("session.yaml:2: animate.kk: unknown key"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(s + "/animate"));
    fs::remove(s + "/session.yaml");
    EXPECT_EQ(testing::RunFacecap("animate " + s + " --k 16 -q", &out), 1) << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
    EXPECT_NE(out.find("facecap animate: error: "), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(s + "/animate"));
  }
}

}  // namespace
}  // namespace facecap
