// The synthetic session: its folder holds what a capture session delivers plus ground truth that
// agrees with the footage (the flash where sync.json says, each performance frame filmed as the
// ground-truth mesh renders), the same seed gives the same files, bad options and configs are
// refused with the field (and the file line), and nothing half-written is ever left behind.
#include "synth/synth_session.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "capture/rig_renderer.h"
#include "capture/video.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/landmarks_file.h"
#include "core/mesh_io.h"
#include "core/sequence.h"
#include "synth/appearance.h"
#include "synth/canonical_face.h"
#include "tests/support/session_text.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

// A small, quick session: 2 cameras at 160x120, a 6-frame keyframed jaw drop.
SynthOptions SmallOptions() {
  SynthOptions o;
  o.vertices = 3000;
  o.texture_size = 512;
  o.rig.camera_count = 2;
  o.rig.width = 160;
  o.rig.height = 120;
  o.supersample = 1;
  o.frames = 6;
  o.timeline_yaml =
      "keyframes:\n  - {frame: 0, field: jaw_drop, weight: 0}\n"
      "  - {frame: 5, field: jaw_drop, weight: 1}\n";
  o.heldout_frames = 4;
  o.calibration_frames = 4;
  o.lead_in_frames = 4;
  o.flash_frame = 2;
  o.max_offset_frames = 1;
  o.noise_sigma = 1.0;
  return o;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<Image> ReadAllFrames(const std::string& path) {
  VideoReader reader(path);
  std::vector<Image> frames;
  Image frame;
  while (reader.Read(&frame)) frames.push_back(frame);
  return frames;
}

double MeanGrey(const Image& image) {
  double sum = 0;
  for (uint8_t v : image.rgb) sum += v;
  return sum / image.rgb.size();
}

double MeanAbsDifference(const Image& a, const Image& b) {
  double sum = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
  return sum / a.rgb.size();
}

class SynthSessionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    summary_ = new SynthSummary(RunSynthSession(SmallOptions(), Session()));
  }
  static void TearDownTestSuite() {
    delete summary_;
    delete dir_;
  }
  static std::string Session() { return dir_->File("session"); }
  static std::string File(const std::string& name) { return Session() + "/" + name; }

  static testing::TempDir* dir_;
  static SynthSummary* summary_;
};
testing::TempDir* SynthSessionTest::dir_ = nullptr;
SynthSummary* SynthSessionTest::summary_ = nullptr;

TEST_F(SynthSessionTest, WritesTheSessionFolder) {
  const SynthOptions o = SmallOptions();
  for (const char* name :
       {"session.yaml", "synth.json", "videos/cam00.avi", "videos/cam01.avi",
        "videos/calibration/cam00.avi", "videos/calibration/cam01.avi", "ground_truth/rig.yaml",
        "ground_truth/sync.json", "ground_truth/sequence.ply", "ground_truth/sequence.pc2",
        "ground_truth/landmarks.json", "ground_truth/expressions.json",
        "ground_truth/heldout/sequence.pc2", "ground_truth/heldout/expressions.json",
        "ground_truth/texture.png", "ground_truth/cameras.png"}) {
    EXPECT_TRUE(fs::is_regular_file(File(name))) << name;
  }
  // Nothing but the session in the parent: no temporary folder left.
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir_->path())) entries += (void(e), 1);
  EXPECT_EQ(entries, 1);

  for (const char* camera : {"cam00", "cam01"}) {
    const VideoInfo face = ProbeVideo(File(std::string("videos/") + camera + ".avi"));
    EXPECT_EQ(face.width, 160);
    EXPECT_EQ(face.height, 120);
    EXPECT_EQ(face.frame_count, o.lead_in_frames + o.frames);
    EXPECT_EQ(face.fourcc, "FFV1");
    EXPECT_EQ(ProbeVideo(File(std::string("videos/calibration/") + camera + ".avi")).frame_count,
              o.lead_in_frames + o.calibration_frames);
  }
  // The ground-truth rig is the arc rig of the options.
  ArcRigOptions rig_options = o.rig;
  rig_options.seed = o.seed;
  const CameraRig truth = MakeArcRig(rig_options);
  const CameraRig rig = ReadRigYaml(File("ground_truth/rig.yaml"));
  ASSERT_EQ(rig.cameras.size(), 2u);
  for (int c = 0; c < 2; ++c) {
    EXPECT_TRUE(rig.cameras[c].K.isApprox(truth.cameras[c].K, 1e-12));
    EXPECT_TRUE(rig.cameras[c].R.isApprox(truth.cameras[c].R, 1e-12));
    EXPECT_TRUE(rig.cameras[c].t.isApprox(truth.cameras[c].t, 1e-12));
  }
  // Every performance frame and every held-out frame, one topology.
  const MeshSequence sequence =
      LoadSequence(File("ground_truth/sequence.ply"), File("ground_truth/sequence.pc2"));
  EXPECT_EQ(sequence.num_frames(), o.frames);
  EXPECT_EQ(sequence.num_vertices(), summary_->vertices);
  const MeshSequence heldout =
      LoadSequence(File("ground_truth/sequence.ply"), File("ground_truth/heldout/sequence.pc2"));
  EXPECT_EQ(heldout.num_frames(), o.heldout_frames);
  // The jaw drops over the performance: the chin moves down by many millimetres.
  const LandmarkSet landmarks = ReadLandmarks(File("ground_truth/landmarks.json"));
  const Landmark* chin = landmarks.Find("gnathion");
  ASSERT_NE(chin, nullptr);
  const double drop = sequence.Frame(0)(chin->vertex, 1) - sequence.Frame(5)(chin->vertex, 1);
  EXPECT_GT(drop, 10.0);
  EXPECT_NEAR(
      (sequence.Frame(0).row(chin->vertex).cast<double>().transpose() - *chin->position).norm(),
      0.0, 1e-5);
  for (const auto& [name, id] : SynthCanonicalLandmarks()) {
    const Landmark* l = landmarks.Find(name);
    ASSERT_NE(l, nullptr) << name;
    EXPECT_GE(l->vertex, 0);
    EXPECT_LT(l->vertex, sequence.num_vertices());
  }
  const nlohmann::json expressions =
      nlohmann::json::parse(ReadFile(File("ground_truth/expressions.json")));
  EXPECT_EQ(expressions["weights"].size(), 6u);
  EXPECT_EQ(expressions["fields"].size(), expressions["weights"][0].size());
}

TEST_F(SynthSessionTest, FlashIsWhereSyncJsonSaysInEveryVideo) {
  const nlohmann::json sync = nlohmann::json::parse(ReadFile(File("ground_truth/sync.json")));
  for (const char* take : {"face", "calibration"}) {
    for (const auto& camera : sync[take]["cameras"]) {
      const std::string name = camera["name"];
      const std::string folder = std::string(take) == "face" ? "videos/" : "videos/calibration/";
      const std::vector<Image> frames = ReadAllFrames(File(folder + name + ".avi"));
      std::vector<double> grey;
      for (const Image& f : frames) grey.push_back(MeanGrey(f));
      const int brightest =
          static_cast<int>(std::max_element(grey.begin(), grey.end()) - grey.begin());
      EXPECT_EQ(brightest, camera["flash_video_frame"].get<int>()) << take << " " << name;
      std::vector<double> others = grey;
      others.erase(others.begin() + brightest);
      std::sort(others.begin(), others.end());
      EXPECT_GT(grey[brightest], 1.3 * others[others.size() / 2]) << take << " " << name;
      // The recording starts before the flash: there is a frame to compare it with.
      EXPECT_GE(camera["flash_video_frame"].get<int>(), 1);
    }
  }
}

// Each camera's video frame first_performance_video_frame + k is ground-truth frame k as that
// camera renders it: the footage and the ground truth agree in time and geometry.
TEST_F(SynthSessionTest, PerformanceFramesAreTheGroundTruthFilmed) {
  const SynthOptions o = SmallOptions();
  const CameraRig rig = ReadRigYaml(File("ground_truth/rig.yaml"));
  const MeshSequence sequence =
      LoadSequence(File("ground_truth/sequence.ply"), File("ground_truth/sequence.pc2"));
  const RefinedFace face = RefineFace(LoadCanonicalFace(), o.vertices, o.seed);
  ASSERT_EQ(face.mesh.n_vertices(), static_cast<size_t>(sequence.num_vertices()));
  const Texture texture(ReadPng(File("ground_truth/texture.png")));
  RigRenderOptions render_options;
  render_options.supersample = o.supersample;
  const RigRenderer renderer(rig, render_options);
  const std::vector<double> gains = MakeExposureGains(2, o.exposure_stops, o.seed);
  const nlohmann::json sync = nlohmann::json::parse(ReadFile(File("ground_truth/sync.json")));
  TexturedMesh mesh;
  mesh.triangles = MeshTriangles(sequence.topology());
  mesh.uv = face.uv;
  for (int c = 0; c < 2; ++c) {
    const std::vector<Image> frames = ReadAllFrames(File("videos/" + rig.cameras[c].name + ".avi"));
    const int first = sync["face"]["cameras"][c]["first_performance_video_frame"];
    for (int k : {0, 5}) {
      mesh.positions_mm = sequence.Frame(k).cast<double>();
      mesh.normals = VertexNormals(mesh.triangles, mesh.positions_mm);
      const Image expected = renderer.Render(c, mesh, texture, {gains[c], 0.0, 0}).image;
      const double same = MeanAbsDifference(frames[first + k], expected);
      // Only the sensor noise (sigma 1 grey level: mean |n| = 0.8) separates them.
      EXPECT_LT(same, 1.0) << rig.cameras[c].name << " frame " << k;
      // The check can fail: the neighbouring frame (the jaw moved) differs clearly.
      const int other = k == 0 ? first + 5 : first;
      EXPECT_GT(MeanAbsDifference(frames[other], expected), same + 0.5);
    }
  }
}

TEST_F(SynthSessionTest, SessionYamlNamesTheVideosAndTheFrames) {
  const std::string yaml = ReadFile(File("session.yaml"));
  for (const char* text : {"videos/cam00.avi", "videos/calibration/cam01.avi", "method: flash",
                           "first: 2", "count: 6", "type: charuco", "DICT_5X5_100"}) {
    EXPECT_NE(yaml.find(text), std::string::npos) << text << " missing in\n" << yaml;
  }
}

TEST_F(SynthSessionTest, TheSameSeedGivesTheSameFiles) {
  const std::string again = dir_->File("again");
  RunSynthSession(SmallOptions(), again);
  int compared = 0;
  for (const auto& entry : fs::recursive_directory_iterator(Session())) {
    if (!entry.is_regular_file() || entry.path().filename() == "synth.json" ||
        entry.path().filename() == "synth.timings.json") {
      continue;
    }
    const fs::path relative = fs::relative(entry.path(), Session());
    if (relative == "session.yaml") continue;  // names its folder
    EXPECT_EQ(ReadFile(entry.path().string()), ReadFile((fs::path(again) / relative).string()))
        << relative;
    ++compared;
  }
  EXPECT_GE(compared, 14);
  SynthOptions other = SmallOptions();
  other.seed = 2;
  const std::string different = dir_->File("seed2");
  RunSynthSession(other, different);
  EXPECT_NE(ReadFile(File("videos/cam00.avi")), ReadFile(different + "/videos/cam00.avi"));
  fs::remove_all(again);
  fs::remove_all(different);
}

TEST(SynthSessionRefusalTest, ExistingFoldersAndBadOptionsLeaveNothingBehind) {
  testing::TempDir dir;
  const std::string session = dir.File("s");
  fs::create_directories(session);
  {
    std::ofstream keep(session + "/keep.txt");
    keep << "user data\n";
  }
  try {
    RunSynthSession(SmallOptions(), session);
    FAIL() << "an existing folder was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("--overwrite"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(session + "/keep.txt"));

  SynthOptions rom = SmallOptions();
  rom.timeline_yaml.clear();  // the compact range of motion needs at least 16 frames
  try {
    RunSynthSession(rom, dir.File("rom"));
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("16 poses"), std::string::npos) << e.what();
  }
  SynthOptions late_flash = SmallOptions();
  late_flash.flash_frame = 1;  // camera offsets up to 1: one camera would start at the flash
  EXPECT_THROW(late_flash.Check(), InvalidInput);
  SynthOptions odd = SmallOptions();
  odd.rig.width = 161;
  EXPECT_THROW(odd.Check(), InvalidInput);
  EXPECT_FALSE(fs::exists(dir.File("rom")));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) entries += (void(e), 1);
  EXPECT_EQ(entries, 1);  // only the user's folder

  // --overwrite never replaces a folder synth did not make (it deleted it).
  try {
    RunSynthSession(SmallOptions(), session, /*overwrite=*/true);
    FAIL() << "--overwrite replaced a folder synth did not write";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("keep.txt"), std::string::npos) << e.what();
  }
  EXPECT_EQ(testing::ReadText(session + "/keep.txt"), "user data\n");
  entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) entries += (void(e), 1);
  EXPECT_EQ(entries, 1);

  // A session synth made is replaced, with what facecap's stages wrote into it; a file a user
  // added to it keeps it from being replaced.
  const std::string made = dir.File("made");
  RunSynthSession(SmallOptions(), made);
  fs::create_directories(made + "/capture");
  {
    std::ofstream marker(made + "/capture/.facecap-output");
    marker << "{\"written_by\": \"facecap capture\", \"files\": [\"rig.yaml\"], \"folders\": []}\n";
    std::ofstream(made + "/capture/rig.yaml") << "x\n";
  }
  std::ofstream(made + "/notes.txt") << "mine\n";
  EXPECT_THROW(RunSynthSession(SmallOptions(), made, /*overwrite=*/true), InvalidInput);
  EXPECT_TRUE(fs::exists(made + "/notes.txt"));
  fs::remove(made + "/notes.txt");
  RunSynthSession(SmallOptions(), made, /*overwrite=*/true);
  EXPECT_TRUE(fs::exists(made + "/session.yaml"));
  EXPECT_FALSE(fs::exists(made + "/capture"));
}

TEST(SynthStartOffsetsTest, OffsetsAreWithinTheRangeStartAtZeroAndDifferPerTake) {
  SynthOptions o;
  o.rig.camera_count = 16;
  const std::vector<int> face = SynthStartOffsets(o, 0), calibration = SynthStartOffsets(o, 1);
  EXPECT_EQ(*std::min_element(face.begin(), face.end()), 0);
  EXPECT_LE(*std::max_element(face.begin(), face.end()), o.max_offset_frames);
  EXPECT_NE(face, calibration);
  o.flash = false;
  for (int s : SynthStartOffsets(o, 0)) EXPECT_EQ(s, 0);
}

// Each ground-truth landmark's canonical vertex lies where its anthropometric definition puts
// it on the canonical face (face frame, mm: +x the face's left, +y up, +z out).
TEST(SynthLandmarksTest, CanonicalIdsAreTheAnthropometricLandmarks) {
  const CanonicalFace face = LoadCanonicalFace();
  auto p = [&](const std::string& name) {
    for (const auto& [n, id] : SynthCanonicalLandmarks()) {
      if (n == name) return Eigen::Vector3d(face.mesh.point(Mesh::VertexHandle(id)).cast<double>());
    }
    ADD_FAILURE() << name;
    return Eigen::Vector3d(0, 0, 0);
  };
  double max_z = -1e9, min_y = 1e9;
  for (const auto v : face.mesh.vertices()) {
    max_z = std::max<double>(max_z, face.mesh.point(v)[2]);
    min_y = std::min<double>(min_y, face.mesh.point(v)[1]);
  }
  for (const double side : {1.0, -1.0}) {
    const std::string s = side > 0 ? "_left" : "_right";
    const Eigen::Vector3d en = p("endocanthion" + s), ex = p("exocanthion" + s),
                          ch = p("cheilion" + s);
    EXPECT_GT(side * ex.x(), side * en.x() + 20) << "exocanthion lateral to endocanthion";
    EXPECT_NEAR(ex.y(), en.y(), 8.0);
    EXPECT_LT(ex.z(), en.z()) << "the outer eye corner lies further back";
    EXPECT_GT(side * ch.x(), 18.0);
    EXPECT_LT(ch.y(), p("subnasale").y() - 10);
    EXPECT_GT(ch.y(), p("gnathion").y() + 15);
    // The lid margins' middles: between the eye's corners, the upper above the lower, each the
    // mirror of the other side's.
    const Eigen::Vector3d ps = p("palpebrale_superius" + s), pi = p("palpebrale_inferius" + s);
    for (const Eigen::Vector3d& lid : {ps, pi}) {
      EXPECT_GT(side * lid.x(), side * en.x() + 5) << "palpebrale" << s;
      EXPECT_LT(side * lid.x(), side * ex.x() - 5) << "palpebrale" << s;
    }
    EXPECT_GT(ps.y(), pi.y() + 2) << "palpebrale" << s << ": the upper lid above the lower";
    EXPECT_NEAR(std::abs(ps.x() - pi.x()), 0.0, 3.0) << "palpebrale" << s;
    if (side < 0) {
      const Eigen::Vector3d mirror = p("palpebrale_superius_left");
      EXPECT_NEAR(ps.x(), -mirror.x(), 0.5);
      EXPECT_NEAR(ps.y(), mirror.y(), 0.5);
    }
  }
  EXPECT_NEAR(p("pronasale").z(), max_z, 1.0) << "the nose tip is the most prominent point";
  EXPECT_NEAR(p("gnathion").y(), min_y, 2.0) << "gnathion is the lowest point of the chin";
  for (const char* midline :
       {"pronasale", "subnasale", "sellion", "labiale_superius", "labiale_inferius", "gnathion"}) {
    EXPECT_NEAR(p(midline).x(), 0.0, 0.5) << midline << " lies on the mid-line";
  }
  // Top to bottom along the mid-line.
  EXPECT_GT(p("sellion").y(), p("pronasale").y());
  EXPECT_GT(p("pronasale").y(), p("subnasale").y());
  EXPECT_GT(p("subnasale").y(), p("labiale_superius").y());
  EXPECT_GT(p("labiale_superius").y(), p("labiale_inferius").y());
  EXPECT_GT(p("labiale_inferius").y(), p("gnathion").y());
  EXPECT_LT(p("subnasale").z(), p("pronasale").z() - 8) << "subnasale lies behind the nose tip";
  EXPECT_NEAR(p("sellion").y(), p("endocanthion_left").y(), 15.0);
}

TEST(SynthConfigTest, ShippedConfigsLoadAndCheck) {
  const SynthOptions demo = LoadSynthConfig(FACECAP_SOURCE_DIR "/configs/synth/default.yaml");
  EXPECT_EQ(demo.rig.camera_count, 4);
  EXPECT_EQ(demo.rig.width, 640);
  EXPECT_EQ(demo.frames, 160);
  const SynthOptions hd = LoadSynthConfig(FACECAP_SOURCE_DIR "/configs/synth/hd.yaml");
  EXPECT_EQ(hd.rig.camera_count, 8);
  EXPECT_EQ(hd.rig.width, 1280);
  EXPECT_EQ(hd.rig.height, 1024);
  // The same rig, face and calibration with a still 2-frame take (the reference frame only).
  const SynthOptions still = LoadSynthConfig(FACECAP_SOURCE_DIR "/configs/synth/hd_reference.yaml");
  EXPECT_EQ(still.rig.camera_count, hd.rig.camera_count);
  EXPECT_EQ(still.rig.width, hd.rig.width);
  EXPECT_EQ(still.rig.arc_degrees, hd.rig.arc_degrees);
  EXPECT_EQ(still.vertices, hd.vertices);
  EXPECT_EQ(still.texture_size, hd.texture_size);
  EXPECT_EQ(still.calibration_frames, hd.calibration_frames);
  EXPECT_EQ(still.seed, hd.seed);
  EXPECT_EQ(still.frames, 2);
  // Natural skin: no speckle, pores at their real scale, one key light with shadows, lossy video.
  const SynthOptions natural = LoadSynthConfig(FACECAP_SOURCE_DIR "/configs/synth/natural.yaml");
  EXPECT_EQ(natural.skin.speckle_coverage, 0.0);
  EXPECT_GE(natural.skin.pore_diameter_mm * 0.6, 0.05);
  EXPECT_LE(natural.skin.pore_diameter_mm * 1.4, 0.2);
  EXPECT_GT(natural.skin.mottle, 0.0);
  EXPECT_GT(natural.skin.subsurface_mm, 0.0);
  EXPECT_EQ(natural.lighting, "key");
  EXPECT_TRUE(natural.shadows);
  EXPECT_GT(natural.specular, 0.0);
  EXPECT_GT(natural.shutter, 0.0);
  EXPECT_GT(natural.white_balance_stops, 0.0);
  EXPECT_EQ(natural.codec, VideoCodec::kMjpg);
  EXPECT_EQ(natural.rig.width, demo.rig.width);
  EXPECT_EQ(natural.frames, demo.frames);
}

// configs/synth/default.yaml documents the defaults: it must hold exactly SynthOptions'.
TEST(SynthConfigTest, DefaultConfigHoldsTheDefaults) {
  const SynthOptions d;
  const SynthOptions c = LoadSynthConfig(FACECAP_SOURCE_DIR "/configs/synth/default.yaml");
  EXPECT_EQ(c.seed, d.seed);
  EXPECT_EQ(c.vertices, d.vertices);
  EXPECT_EQ(c.relief_mm_min, d.relief_mm_min);
  EXPECT_EQ(c.relief_mm_max, d.relief_mm_max);
  EXPECT_EQ(c.frames, d.frames);
  EXPECT_EQ(c.heldout_frames, d.heldout_frames);
  EXPECT_EQ(c.rig.camera_count, d.rig.camera_count);
  EXPECT_EQ(c.rig.width, d.rig.width);
  EXPECT_EQ(c.rig.height, d.rig.height);
  EXPECT_EQ(c.rig.distance_mm, d.rig.distance_mm);
  EXPECT_EQ(c.rig.arc_degrees, d.rig.arc_degrees);
  EXPECT_EQ(c.rig.elevation_degrees, d.rig.elevation_degrees);
  EXPECT_EQ(c.rig.face_fill, d.rig.face_fill);
  EXPECT_EQ(c.rig.k1_max, d.rig.k1_max);
  EXPECT_EQ(c.rig.k2_max, d.rig.k2_max);
  EXPECT_EQ(c.supersample, d.supersample);
  EXPECT_EQ(c.texture_size, d.texture_size);
  EXPECT_EQ(c.noise_sigma, d.noise_sigma);
  EXPECT_EQ(c.exposure_stops, d.exposure_stops);
  EXPECT_EQ(c.white_balance_stops, d.white_balance_stops);
  EXPECT_EQ(c.skin.speckle_coverage, d.skin.speckle_coverage);
  EXPECT_EQ(c.skin.speckle_diameter_min_mm, d.skin.speckle_diameter_min_mm);
  EXPECT_EQ(c.skin.speckle_diameter_max_mm, d.skin.speckle_diameter_max_mm);
  EXPECT_EQ(c.skin.pore_diameter_mm, d.skin.pore_diameter_mm);
  EXPECT_EQ(c.skin.pores_per_mm2, d.skin.pores_per_mm2);
  EXPECT_EQ(c.skin.pore_darkness, d.skin.pore_darkness);
  EXPECT_EQ(c.skin.mottle, d.skin.mottle);
  EXPECT_EQ(c.skin.freckles_per_cm2, d.skin.freckles_per_cm2);
  EXPECT_EQ(c.skin.freckle_darkness, d.skin.freckle_darkness);
  EXPECT_EQ(c.skin.stubble_per_mm2, d.skin.stubble_per_mm2);
  EXPECT_EQ(c.skin.subsurface_mm, d.skin.subsurface_mm);
  EXPECT_EQ(c.skin.subsurface_mix, d.skin.subsurface_mix);
  EXPECT_EQ(c.lighting, d.lighting);
  EXPECT_EQ(c.shadows, d.shadows);
  EXPECT_EQ(c.specular, d.specular);
  EXPECT_EQ(c.specular_exponent, d.specular_exponent);
  EXPECT_EQ(c.shutter, d.shutter);
  EXPECT_EQ(c.shutter_samples, d.shutter_samples);
  EXPECT_EQ(c.calibration_frames, d.calibration_frames);
  EXPECT_EQ(c.board.squares_x, d.board.squares_x);
  EXPECT_EQ(c.board.squares_y, d.board.squares_y);
  EXPECT_EQ(c.board.square_mm, d.board.square_mm);
  EXPECT_EQ(c.board.marker_mm, d.board.marker_mm);
  EXPECT_EQ(c.board.dictionary, d.board.dictionary);
  EXPECT_EQ(c.flash, d.flash);
  EXPECT_EQ(c.lead_in_frames, d.lead_in_frames);
  EXPECT_EQ(c.flash_frame, d.flash_frame);
  EXPECT_EQ(c.max_offset_frames, d.max_offset_frames);
  EXPECT_EQ(c.flash_gain, d.flash_gain);
  EXPECT_EQ(c.codec, d.codec);
  EXPECT_EQ(c.frames_per_second, d.frames_per_second);
  // The config names the built-in range of motion, which an empty timeline means.
  EXPECT_TRUE(d.timeline_yaml.empty());
  EXPECT_EQ(c.timeline_yaml.find("builtin: range_of_motion"), 0u) << c.timeline_yaml;
}

TEST(SynthConfigTest, ValuesOverrideDefaultsAndErrorsNameKeyAndLine) {
  testing::TempDir dir;
  auto write = [&](const std::string& text) {
    std::ofstream(dir.File("c.yaml")) << text;
    return dir.File("c.yaml");
  };
  const SynthOptions o = LoadSynthConfig(
      write("seed: 7\nrig:\n  cameras: 3\n  width: 320\n  height: 240\nvideo:\n  codec: mjpg\n"
            "performance:\n  frames: 20\n  builtin: speech\n"));
  EXPECT_EQ(o.seed, 7u);
  EXPECT_EQ(o.rig.camera_count, 3);
  EXPECT_EQ(o.rig.width, 320);
  EXPECT_EQ(o.codec, VideoCodec::kMjpg);
  EXPECT_EQ(o.frames, 20);
  EXPECT_NE(o.timeline_yaml.find("speech"), std::string::npos);
  EXPECT_EQ(LoadSynthConfig(write("video:\n  codec: h264\n")).codec, VideoCodec::kH264);

  auto error = [&](const std::string& text) -> std::string {
    try {
      LoadSynthConfig(write(text));
    } catch (const InvalidInput& e) {
      return e.what();
    }
    return "(accepted)";
  };
  const std::string unknown = error("seed: 1\nrig:\n  cameras: 4\n  camras: 3\n");
  EXPECT_NE(unknown.find("c.yaml:4:"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("rig.camras"), std::string::npos) << unknown;
  const std::string type = error("face:\n  vertices: many\n");
  EXPECT_NE(type.find("c.yaml:2:"), std::string::npos) << type;
  EXPECT_NE(type.find("face.vertices"), std::string::npos) << type;
  EXPECT_NE(error("rig:\n  cameras: 2.5\n").find("whole number"), std::string::npos);
  EXPECT_NE(error("rig:\n  cameras: 40\n").find("camera_count"), std::string::npos);
  EXPECT_NE(error("video:\n  codec: hevc\n").find("c.yaml:2:"), std::string::npos);
  EXPECT_NE(error("performance:\n  frames: 10\n").find("16 poses"), std::string::npos);
  EXPECT_NE(error("sync: [1, 2]\n").find("expected a map"), std::string::npos);
  EXPECT_NE(error("render:\n  lighting: candle\n").find("studio or key"), std::string::npos);
  EXPECT_NE(error("render:\n  shutter: 1.5\n").find("shutter"), std::string::npos);
  EXPECT_NE(error("appearance:\n  mottle: -1\n").find("mottle"), std::string::npos);
  EXPECT_NE(error("appearance:\n  pores: 3\n").find("appearance.pores"), std::string::npos);
  EXPECT_THROW(LoadSynthConfig(dir.File("missing.yaml")), IoError);
}

}  // namespace
}  // namespace facecap
