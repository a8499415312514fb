// Times the whole selection (curvature on every frame, segmentation, range-of-motion refinement,
// selection) with N = 1000 on the paper's low end (43 k vertices, 85 k triangles) and high end
// (1.5 M vertices, 3 M triangles), 60 frames each, and prints wall time per phase and peak memory.
//
//   benchmarks/select_benchmark [--quick] [--runs R] [--frames F]
//
// --quick skips the 1.5 M mesh. The sequences are the animated face-like surface of
// core/synthetic_surfaces.h, written to a temporary folder as PLY + PC2 and read back, as a user's
// would be.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "benchmarks/measure.h"
#include "core/landmarks_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/synthetic_surfaces.h"
#include "select/select_stage.h"

int main(int argc, char** argv) {
  bool quick = false;
  int runs = 3, frames = 60;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) quick = true;
    else if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: %s [--quick] [--runs R] [--frames F]\n", argv[0]);
      return 2;
    }
  }
  facecap::SetLogLevel(facecap::LogLevel::kQuiet);
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("facecap-select-bench-" + std::to_string(getpid())))
          .string();
  std::filesystem::create_directories(dir);
  std::vector<int> sizes = {43000};
  if (!quick) sizes.push_back(1500000);
  std::printf("| vertices | frames | N | read s | curvature+segments s | refinement s | "
              "selection s | total s (median of %d) | CPU s | segments | peak RSS GB |\n",
              runs);
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const int size : sizes) {
    facecap::FaceLikeSequence face = facecap::MakeFaceLikeSequence(size, frames);
    const std::string mesh = dir + "/seq.ply", cache = dir + "/seq.pc2",
                      landmarks = dir + "/landmarks.json";
    facecap::WriteMesh(mesh, face.sequence.FrameMesh(0));
    facecap::WriteSequencePc2(cache, face.sequence);
    facecap::LandmarkSet set;
    for (const auto& [name, v] :
         {std::pair<std::string, int>("endocanthion_left", face.endocanthion_left),
          {"endocanthion_right", face.endocanthion_right},
          {"pronasale", face.pronasale},
          {"cheilion_left", face.cheilion_left},
          {"cheilion_right", face.cheilion_right}}) {
      facecap::Landmark l;
      l.name = name;
      l.vertex = v;
      set.landmarks.push_back(l);
    }
    facecap::WriteLandmarks(landmarks, set);
    const int vertices = face.sequence.num_vertices();
    face = facecap::FaceLikeSequence();  // free the generator's copy before timing
    std::vector<double> read, analysis, refine, select, total, cpu;
    int segments = 0;
    for (int run = 0; run < runs; ++run) {
      facecap::SelectInputs inputs;
      facecap::SelectOptions options;
      inputs.sequence = mesh;
      inputs.cache = cache;
      inputs.landmarks = landmarks;
      options.selection.num_points = 1000;
      inputs.out_dir = dir + "/out";
      facecap::Stopwatch watch;
      const double cpu_before = facecap::bench::CpuSeconds();
      const facecap::SelectResult r = facecap::ComputeSelection(inputs, options);
      total.push_back(watch.Seconds());
      cpu.push_back(facecap::bench::CpuSeconds() - cpu_before);
      read.push_back(r.seconds_read);
      analysis.push_back(r.seconds_analysis);
      refine.push_back(r.seconds_refine);
      select.push_back(r.seconds_select);
      segments = r.segments.num_segments();
    }
    std::printf("| %d | %d | 1000 | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %d | %.2f |\n",
                vertices, frames, facecap::bench::Median(read), facecap::bench::Median(analysis), facecap::bench::Median(refine), facecap::bench::Median(select),
                facecap::bench::Median(total), facecap::bench::Median(cpu), segments, (facecap::bench::PeakRssMb() / 1024.0));
    std::fflush(stdout);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
