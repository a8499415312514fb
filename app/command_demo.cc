// The built-in demo: a procedural face-like surface (mm) animated through a small range of
// motion; its curvature over the paper's 3 mm patches with the error against the exact
// curvature; then the paper's feature-point selection on the sequence.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/curvature_stage.h"
#include "core/error.h"
#include "core/landmarks_file.h"
#include "core/mesh_io.h"
#include "core/synthetic_surfaces.h"
#include "select/select_stage.h"

namespace facecap {

int RunDemoCommand(int argc, char** argv) {
  CLI::App app("The built-in demo: generate a face-like surface (mm) animated through a range of "
               "motion with its landmarks, estimate the curvature of the first frame with the "
               "scale taken from the inner eye corners and compare it with the exact curvature, "
               "then select feature points on the sequence.",
               "demo");
  std::string out_dir = "demo";
  int vertices = 50000, frames = 30, points = 500;
  double noise_mm = 0.02;
  bool quiet = false, verbose = false;
  app.add_option("--out", out_dir, "Output folder")->capture_default_str();
  app.add_option("--vertices", vertices, "Approximate vertex count")->capture_default_str();
  app.add_option("--frames", frames, "Frames of the range of motion")->capture_default_str();
  app.add_option("--points", points, "Feature points to select")->capture_default_str();
  app.add_option("--noise-mm", noise_mm, "Gaussian noise along the normal of frame 0, mm")
      ->capture_default_str();
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  if (vertices < 1000 || vertices > 5000000) {
    throw InvalidInput("--vertices must be between 1000 and 5000000, got " +
                       std::to_string(vertices));
  }
  if (frames < 1 || frames > 1000) {
    throw InvalidInput("--frames must be between 1 and 1000, got " + std::to_string(frames));
  }
  if (!(noise_mm >= 0 && noise_mm < 1)) {
    throw InvalidInput("--noise-mm must be in [0, 1), got " + std::to_string(noise_mm));
  }

  std::filesystem::create_directories(out_dir);
  FaceLikeSequence face = MakeFaceLikeSequence(vertices, frames);
  FaceLikeSurface still = MakeFaceLikeSurface(vertices);  // frame 0 and its exact curvature
  Mesh mesh = face.sequence.FrameMesh(0);
  if (noise_mm > 0) AddNormalNoise(mesh, noise_mm, 7);
  const std::string mesh_path = out_dir + "/face.ply";
  const std::string sequence_path = out_dir + "/sequence.ply";
  const std::string cache_path = out_dir + "/sequence.pc2";
  const std::string landmarks_path = out_dir + "/landmarks.json";
  WriteMesh(mesh_path, mesh);
  WriteMesh(sequence_path, face.sequence.FrameMesh(0));
  WriteSequencePc2(cache_path, face.sequence);
  LandmarkSet landmarks;
  for (const auto& [name, vertex] :
       {std::pair<std::string, int>("endocanthion_left", face.endocanthion_left),
        {"endocanthion_right", face.endocanthion_right},
        {"pronasale", face.pronasale},
        {"cheilion_left", face.cheilion_left},
        {"cheilion_right", face.cheilion_right}}) {
    Landmark l;
    l.name = name;
    l.vertex = vertex;
    l.position = mesh.point(Mesh::VertexHandle(vertex));
    landmarks.landmarks.push_back(l);
  }
  WriteLandmarks(landmarks_path, landmarks);

  CurvatureJob job;
  job.mesh_path = mesh_path;
  job.out_path = out_dir + "/curvature.ply";
  job.landmarks_path = landmarks_path;
  const CurvatureSummary summary = RunCurvatureJob(job);

  // Accuracy against the exact curvature of the surface (inverse mm, like the mesh).
  VertexProperties attributes;
  ReadMesh(job.out_path, {}, nullptr, &attributes);
  const std::vector<float>& H = *attributes.Float("H");
  const std::vector<float>& K = *attributes.Float("K");
  double err2 = 0, ref2 = 0;
  int sign_ok = 0, sign_n = 0;
  const auto& truth = still.surface.truth;
  for (size_t v = 0; v < H.size(); ++v) {
    err2 += (H[v] - truth.H[v]) * (H[v] - truth.H[v]);
    ref2 += truth.H[v] * truth.H[v];
    if (std::abs(truth.K[v]) > 1e-4) {
      ++sign_n;
      sign_ok += (K[v] > 0) == (truth.K[v] > 0);
    }
  }
  if (!quiet) {
    std::printf("face-like surface: %d vertices, inner eye corners %.1f mm apart, noise %.3f mm\n",
                summary.vertices,
                (*landmarks.landmarks[0].position - *landmarks.landmarks[1].position).norm(),
                noise_mm);
    std::printf("%s", summary.ToText().c_str());
    std::printf("accuracy        relative RMS error of H %.3f; sign of K right on %.1f%% of the "
                "%d vertices with |K| > 1e-4 / mm^2\n\n",
                std::sqrt(err2 / ref2), 100.0 * sign_ok / std::max(1, sign_n), sign_n);
  }

  SelectJob select;
  select.sequence = sequence_path;
  select.cache = cache_path;
  select.landmarks = landmarks_path;
  select.selection.num_points = points;
  select.out_dir = out_dir + "/select";
  const SelectResult result = RunSelectJob(select);
  if (!quiet) std::printf("selection on the %d-frame sequence:\n%s", frames, result.ToText().c_str());
  std::printf("wrote %s, %s, %s, %s, %s/ (feature_points.json, segments.ply, selection.png, ...)\n",
              mesh_path.c_str(), landmarks_path.c_str(), job.out_path.c_str(), cache_path.c_str(),
              select.out_dir.c_str());
  return 0;
}

}  // namespace facecap
