// Times `facecap reconstruct` and prints `facecap evaluate reconstruct`'s figures (against
// goals: geometry RMS <= 0.5 mm, drift <= 0.5 mm RMS after 60 frames, <= 1 s per frame after the
// reference on 2 cores).
//
//   benchmarks/reconstruct_benchmark [--session DIR] [--runs R] [--frames F] [--config PATH]
//   benchmarks/reconstruct_benchmark --session DIR --tracking [--runs R] [--frames F]
//                                    [--write-pc2 PATH]
//
// Without --session, the default synthetic session (or --config's) is synthesized and captured
// into a temporary folder first (not timed). Each of R runs (default 3) reconstructs F frames
// (default: the session's); prints the median wall seconds of every step, the median CPU
// seconds (this process and COLMAP's), peak memory, and the last run's evaluation.
//
// --tracking times the tracking alone: SESSION/reconstruct/reference.ply (from an earlier
// `facecap reconstruct`) through the first F frames of the session's range, decoded into memory
// first (not timed), R times with the default options; prints per tracked frame the median wall
// and CPU seconds (all threads), the median of every step's wall seconds, the sparse
// factorisations and conjugate-gradient iterations, the largest vertex difference between runs
// (tracking must be deterministic) and against SESSION/reconstruct/sequence.pc2 (the tracking that
// `facecap reconstruct` wrote, perhaps by another build); --write-pc2 writes the first run's
// sequence (to evaluate it in place of sequence.pc2).
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "benchmarks/measure.h"
#include "capture/camera_rig.h"
#include "capture/capture_stage.h"
#include "capture/session.h"
#include "capture/sync.h"
#include "capture/video.h"
#include "core/error.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/sequence.h"
#include "reconstruct/evaluate_reconstruct.h"
#include "reconstruct/reconstruct_stage.h"
#include "reconstruct/tracking.h"
#include "synth/synth_session.h"

namespace {

using namespace facecap;

// The largest distance (mm) between a vertex of `a` and the same vertex of `b` over their common
// frames.
double LargestDifference(const MeshSequence& a, const MeshSequence& b) {
  double largest = 0.0;
  for (int f = 0; f < std::min(a.num_frames(), b.num_frames()); ++f) {
    largest = std::max(largest,
                       double((a.Frame(f) - b.Frame(f)).rowwise().norm().maxCoeff()));
  }
  return largest;
}

int BenchmarkTracking(const std::string& session_folder, int runs, int frames,
                      const std::string& write_pc2) {
  const SessionConfig session = LoadSessionConfig(session_folder);
  const std::string capture = session.folder + "/capture", out = session.folder + "/reconstruct";
  const CameraRig rig = ReadRigYaml(capture + "/rig.yaml");
  const SyncResult sync = ReadSyncJson(capture + "/sync.json").face;
  const Mesh reference = ReadMesh(out + "/reference.ply");
  if (frames <= 0) frames = session.frame_count.value_or(sync.last - session.first_frame + 1);
  sync.CheckRange(session.first_frame, frames);
  // frames_in_memory[camera][frame]
  std::vector<std::vector<Image>> frames_in_memory(session.camera_count());
  for (int c = 0; c < session.camera_count(); ++c) {
    VideoReader reader(session.cameras[c].video);
    for (int f = 0; f < frames; ++f) {
      reader.SkipTo(sync.VideoFrame(c, session.first_frame + f));
      Image image;
      if (!reader.Read(&image)) throw IoError(session.cameras[c].video + " ends early");
      frames_in_memory[c].push_back(std::move(image));
    }
  }
  std::printf("tracking %d vertices through %d frames of %s, %d runs\n",
              static_cast<int>(reference.n_vertices()), frames, session.folder.c_str(), runs);
  std::vector<double> wall, cpu, flow, triangulation, smoothness, solve, views;
  MeshSequence first_run;
  double between_runs = 0.0;
  TrackingWork work;
  for (int run = 0; run < runs; ++run) {
    InMemoryFrameSource source(frames_in_memory);
    const double cpu_start = bench::CpuSeconds();
    const Stopwatch stopwatch;
    const TrackingResult result = TrackMesh(rig, source, reference);
    const double per_frame = stopwatch.Seconds() / (frames - 1);
    const double cpu_per_frame = (bench::CpuSeconds() - cpu_start) / (frames - 1);
    wall.push_back(per_frame);
    cpu.push_back(cpu_per_frame);
    std::vector<double> step[5];
    for (const TrackingFrameTiming& t : result.timing) {
      step[0].push_back(t.flow_seconds);
      step[1].push_back(t.triangulation_seconds);
      step[2].push_back(t.smoothness_seconds);
      step[3].push_back(t.solve_seconds);
      step[4].push_back(t.views_seconds);
    }
    using bench::Median;
    flow.push_back(Median(step[0]));
    triangulation.push_back(Median(step[1]));
    smoothness.push_back(Median(step[2]));
    solve.push_back(Median(step[3]));
    views.push_back(Median(step[4]));
    work = TrackingWork();
    for (const TrackingFrameTiming& t : result.timing) {
      work.factorisations += t.work.factorisations;
      work.iterative_solves += t.work.iterative_solves;
      work.iterations += t.work.iterations;
    }
    if (run == 0) {
      first_run = result.sequence;
    } else {
      between_runs = std::max(between_runs, LargestDifference(first_run, result.sequence));
    }
    std::printf("run %d: %.3f s/frame wall, %.3f CPU-s/frame\n", run + 1, per_frame,
                cpu_per_frame);
  }
  using bench::Median;
  std::printf("\nmedian of %d runs, per tracked frame: %.3f s wall, %.3f CPU-s; steps (median "
              "frame, wall s): flow %.3f, triangulation %.3f, smoothness %.3f, solve %.3f, views "
              "%.3f\n",
              runs, Median(wall), Median(cpu), Median(flow), Median(triangulation),
              Median(smoothness), Median(solve), Median(views));
  std::printf("per frame: %.2f factorisations, %.2f iterative solves, %.1f CG iterations\n",
              double(work.factorisations) / (frames - 1),
              double(work.iterative_solves) / (frames - 1), double(work.iterations) / (frames - 1));
  std::printf("largest vertex difference between runs: %.3g mm\n", between_runs);
  if (!write_pc2.empty()) {
    WriteSequencePc2(write_pc2, first_run, static_cast<float>(session.first_frame));
    std::printf("wrote %s\n", write_pc2.c_str());
  }
  const std::string written = out + "/sequence.pc2";
  try {
    MeshSequence before = LoadSequence(out + "/sequence.ply", written);
    std::printf("largest vertex difference against %s (frames 0-%d): %.3g mm\n",
                written.c_str(), std::min(frames, before.num_frames()) - 1,
                LargestDifference(first_run, before));
  } catch (const std::exception& e) {
    std::printf("no comparison with %s: %s\n", written.c_str(), e.what());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace facecap;
  int runs = 3, frames = -1;
  bool tracking_only = false;
  std::string write_pc2;
  std::string session, config = FACECAP_SOURCE_DIR "/configs/synth/default.yaml";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--session") && i + 1 < argc) session = argv[++i];
    else if (!std::strcmp(argv[i], "--config") && i + 1 < argc) config = argv[++i];
    else if (!std::strcmp(argv[i], "--tracking")) tracking_only = true;
    else if (!std::strcmp(argv[i], "--write-pc2") && i + 1 < argc) write_pc2 = argv[++i];
    else {
      std::fprintf(stderr,
                   "usage: %s [--session DIR] [--runs R] [--frames F] [--config PATH]\n"
                   "       %s --session DIR --tracking [--runs R] [--frames F] "
                   "[--write-pc2 PATH]\n",
                   argv[0], argv[0]);
      return 2;
    }
  }
  SetLogLevel(LogLevel::kQuiet);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  if (tracking_only) {
    if (session.empty()) {
      std::fprintf(stderr, "reconstruct_benchmark: --tracking needs --session\n");
      return 2;
    }
    try {
      return BenchmarkTracking(session, runs, frames, write_pc2);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "reconstruct_benchmark: %s\n", e.what());
      return 1;
    }
  }
  std::string temporary;
  try {
    if (session.empty()) {
      temporary = (std::filesystem::temp_directory_path() /
                   ("facecap-reconstruct-bench-" + std::to_string(getpid())))
                      .string();
      session = temporary + "/session";
      std::filesystem::create_directories(temporary);
      std::printf("synthesizing %s into %s, then capture\n", config.c_str(), session.c_str());
      RunSynthSession(LoadSynthConfig(config), session);
      RunCaptureStage(session);
    }
    ReconstructOptions options;
    options.frame_count = frames;
    std::vector<double> reference, stereo, fusion, poisson, check, per_frame, total, cpu;
    for (int run = 0; run < runs; ++run) {
      const ReconstructResult r = RunReconstructStage(session, options);
      reference.push_back(r.ReferenceSeconds());
      stereo.push_back(r.stereo_seconds);
      fusion.push_back(r.fusion_seconds);
      poisson.push_back(r.poisson_seconds);
      check.push_back(r.rig_check_seconds);
      per_frame.push_back(r.SecondsPerTrackedFrame());
      total.push_back(r.total_seconds);
      cpu.push_back(r.cpu_seconds);
      std::printf("run %d: %d frames, %d vertices; reference %.1f s, tracking %.2f s/frame, "
                  "total %.1f s wall, %.1f CPU-s\n",
                  run + 1, r.frame_count, r.vertices, r.ReferenceSeconds(),
                  r.SecondsPerTrackedFrame(), r.total_seconds, r.cpu_seconds);
    }
    using bench::Median;
    std::printf("\nmedian of %d runs (wall seconds): reference frame %.1f (rig check %.1f, stereo "
                "%.1f, fusion %.1f, Poisson %.1f), tracking %.2f per frame, total %.1f; "
                "%.1f CPU-s in all; peak memory %.0f MiB\n\n",
                runs, Median(reference), Median(check), Median(stereo), Median(fusion),
                Median(poisson), Median(per_frame), Median(total), Median(cpu),
                bench::PeakRssMb());
    std::printf("%s", EvaluateReconstruct(session).ToText().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reconstruct_benchmark: %s\n", e.what());
    if (!temporary.empty()) std::filesystem::remove_all(temporary);
    return 1;
  }
  if (!temporary.empty()) std::filesystem::remove_all(temporary);
  return 0;
}
