// Times `facecap synth` on the default session (configs/synth/default.yaml: 4 cameras, 640x480,
// 60 performance frames + 8 lead-in, 50 + 8 calibration frames, a 48 601-vertex face) and,
// separately, the two costs per image that make it up: rendering and FFV1 encoding.
// The goal: the default session in <= 60 s on 2 cores.
//
//   benchmarks/synth_benchmark [--runs R] [--config PATH] [--hd]
//
// Prints the median of R runs (default 3) of wall and CPU seconds per part; --hd uses
// configs/synth/hd.yaml (8 cameras at 1280x1024). Sessions go to a temporary folder, removed.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "benchmarks/measure.h"
#include "capture/charuco_board.h"
#include "capture/rig_renderer.h"
#include "capture/video.h"
#include "core/geometry.h"
#include "core/log.h"
#include "synth/appearance.h"
#include "synth/calibration_trajectory.h"
#include "synth/canonical_face.h"
#include "synth/synth_session.h"

int main(int argc, char** argv) {
  using namespace facecap;
  int runs = 3;
  std::string config = FACECAP_SOURCE_DIR "/configs/synth/default.yaml";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--config") && i + 1 < argc) config = argv[++i];
    else if (!std::strcmp(argv[i], "--hd")) config = FACECAP_SOURCE_DIR "/configs/synth/hd.yaml";
    else {
      std::fprintf(stderr, "usage: %s [--runs R] [--config PATH] [--hd]\n", argv[0]);
      return 2;
    }
  }
  SetLogLevel(LogLevel::kQuiet);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // lines appear as runs finish
  const SynthOptions options = LoadSynthConfig(config);
  const std::string root =
      (std::filesystem::temp_directory_path() / ("facecap-synth-bench-" + std::to_string(getpid())))
          .string();
  std::filesystem::create_directories(root);

  // The parts, per image: one render of the posed face, one FFV1 frame.
  {
    const CanonicalFace canonical = LoadCanonicalFace();
    const RefinedFace face = RefineFace(canonical, options.vertices, options.seed);
    FaceTextureOptions texture_options;
    texture_options.size = options.texture_size;
    const Texture texture(MakeFaceTexture(canonical, texture_options));
    ArcRigOptions rig_options = options.rig;
    RigRenderOptions render_options;
    render_options.supersample = options.supersample;
    const RigRenderer renderer(MakeArcRig(rig_options), render_options);
    TexturedMesh mesh;
    mesh.positions_mm = MeshPositions(face.mesh);
    mesh.triangles = MeshTriangles(face.mesh);
    mesh.uv = face.uv;
    mesh.normals = VertexNormals(mesh.triangles, mesh.positions_mm);
    std::vector<double> render_wall, render_cpu, encode_wall;
    Image image;
    for (int i = 0; i < 12; ++i) {
      const Stopwatch watch;
      const double cpu = facecap::bench::CpuSeconds();
      image = renderer.Render(i % rig_options.camera_count, mesh, texture, {1.0, 1.0, 7}).image;
      render_wall.push_back(watch.Seconds());
      render_cpu.push_back(facecap::bench::CpuSeconds() - cpu);
    }
    // The calibration board, posed as in the middle of its trajectory.
    const CharucoBoard board(options.board);
    CalibrationTrajectoryOptions trajectory_options;
    trajectory_options.pose_count = options.calibration_frames;
    const auto trajectory = MakeCalibrationTrajectory(board, trajectory_options);
    std::vector<double> board_wall, board_cpu;
    for (int i = 0; i < 12; ++i) {
      const TexturedMesh sheet = board.Mesh(trajectory[(i * 7) % trajectory.size()]);
      const Stopwatch watch;
      const double cpu = facecap::bench::CpuSeconds();
      renderer.Render(i % rig_options.camera_count, sheet, board.texture(), {1.0, 1.0, 7});
      board_wall.push_back(watch.Seconds());
      board_cpu.push_back(facecap::bench::CpuSeconds() - cpu);
    }
    std::printf("per board image: render %.3f s wall / %.3f CPU-s (medians of 12)\n",
                facecap::bench::Median(board_wall), facecap::bench::Median(board_cpu));
    VideoWriter writer(root + "/encode.avi", image.width, image.height, 30.0);
    for (int i = 0; i < 12; ++i) {
      const Stopwatch watch;
      writer.Write(image);
      encode_wall.push_back(watch.Seconds());
    }
    writer.Close();
    std::printf("per image (%dx%d, %d vertices, supersample %d): render %.3f s wall / %.3f CPU-s, "
                "FFV1 encode %.4f s (medians of 12)\n",
                image.width, image.height, static_cast<int>(face.mesh.n_vertices()),
                options.supersample, facecap::bench::Median(render_wall), facecap::bench::Median(render_cpu), facecap::bench::Median(encode_wall));
  }

  std::vector<double> total, cpu, face, texture, perform, videos, calibration, truth;
  SynthSummary s;
  for (int r = 0; r < runs; ++r) {
    const std::string out = root + "/session" + std::to_string(r);
    s = RunSynthSession(options, out);
    total.push_back(s.seconds_total);
    cpu.push_back(s.cpu_seconds);
    face.push_back(s.seconds_face);
    texture.push_back(s.seconds_texture);
    perform.push_back(s.seconds_perform);
    videos.push_back(s.seconds_face_video);
    calibration.push_back(s.seconds_calibration_video);
    truth.push_back(s.seconds_ground_truth);
    std::filesystem::remove_all(out);
    std::printf("run %d: %.1f s wall, %.1f CPU-s\n", r + 1, s.seconds_total, s.cpu_seconds);
  }
  std::filesystem::remove_all(root);
  std::printf("session: %d cameras x %dx%d, %d vertices, %d + %d face frames, %d calibration "
              "frames per camera\n",
              s.cameras, s.width, s.height, s.vertices, options.lead_in_frames, s.frames,
              s.calibration_frames);
  std::printf("median of %d runs: total %.1f s wall (%.1f CPU-s; goal <= 60 s): face %.1f s, "
              "texture %.1f s, performance %.1f s, face videos %.1f s, calibration videos %.1f s, "
              "ground truth %.1f s\n",
              runs, facecap::bench::Median(total), facecap::bench::Median(cpu), facecap::bench::Median(face), facecap::bench::Median(texture), facecap::bench::Median(perform),
              facecap::bench::Median(videos), facecap::bench::Median(calibration), facecap::bench::Median(truth));
  return 0;
}
