// Times `facecap reconstruct` and prints `facecap evaluate reconstruct`'s figures (issue 5's
// goals: geometry RMS <= 0.5 mm, drift <= 0.5 mm RMS after 60 frames, <= 1 s per frame after the
// reference on 2 cores).
//
//   benchmarks/reconstruct_benchmark [--session DIR] [--runs R] [--frames F] [--config PATH]
//
// Without --session, the default synthetic session (or --config's) is synthesized and captured
// into a temporary folder first (not timed). Each of R runs (default 3) reconstructs F frames
// (default: the session's); prints the median wall seconds of every step, the median CPU
// seconds (this process and COLMAP's), peak memory, and the last run's evaluation.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "benchmarks/measure.h"
#include "capture/capture_stage.h"
#include "capture/synth_session.h"
#include "core/log.h"
#include "reconstruct/evaluate_reconstruct.h"
#include "reconstruct/reconstruct_stage.h"

int main(int argc, char** argv) {
  using namespace facecap;
  int runs = 3, frames = -1;
  std::string session, config = FACECAP_SOURCE_DIR "/configs/synth/default.yaml";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--session") && i + 1 < argc) session = argv[++i];
    else if (!std::strcmp(argv[i], "--config") && i + 1 < argc) config = argv[++i];
    else {
      std::fprintf(stderr, "usage: %s [--session DIR] [--runs R] [--frames F] [--config PATH]\n",
                   argv[0]);
      return 2;
    }
  }
  SetLogLevel(LogLevel::kQuiet);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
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
