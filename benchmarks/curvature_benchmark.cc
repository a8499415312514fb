// Curvature benchmark: facecap's N-ring polynomial fits (core/curvature.h, the paper's section
// "Curvature-based segmentation") against CGAL's Monge_via_jet_fitting on the SAME
// neighbourhoods, in the same run, on meshes whose curvature is known exactly
// (core/synthetic_surfaces.h). The reference figures (one core, sigma = 0.1 mean edge, 6 rings):
// CGAL's degree-2 jet gave 0.049 / 0.118 relative RMS error of H on the noisy icosphere / torus,
// the sign of K right on 99.8 % of the torus, 16-24 K vertices/s; they depend on how many edges
// the patch spans, so compare only with CGAL in the same run.
//
//   curvature_benchmark [--quick] [--cgal-sample N]
//
//   --quick          skip the ~1.5 M vertex face-like mesh
//   --cgal-sample N  on the ~1.5 M vertex mesh, run CGAL on every N-th vertex only (its rows
//                    say so, and facecap's accuracy on the same vertices is printed beside it)
//
// Prints markdown tables: the neighbourhoods (rings, build time, memory), then per mesh and
// method the throughput with TBB's default thread count and with one thread (a task_arena of
// one), the relative RMS error of H, the share of vertices whose sign of K is right, and
// facecap's throughput over CGAL's at one thread; finally the peak RSS. Progress goes to stderr.
//
// Timing: facecap's figures are the median of 3 runs of EstimateCurvature (which includes its
// vertex normals); CGAL's the median of 3 runs (1 run on the large mesh) of gathering each patch
// into CGAL points and fitting it. The vertex normals that orient CGAL's Monge normal are
// computed once, outside CGAL's timing: CGAL does not need them, only our sign convention does.
// The two cores are shared with other work, so every row also gives CPU time / wall time (the
// cores the process really had) and the throughput per CPU second, which load disturbs less.
//
// Accuracy: relative RMS error of H, sqrt(mean((H - Ht)^2)) / sqrt(mean(Ht^2)), and the share
// of vertices where sign(K) is right, leaving out vertices whose |K_true| is below 1e-9 of the
// largest. Truths are the analytic curvatures at the noise-free points (SyntheticSurface).

#include <CGAL/Monge_via_jet_fitting.h>
#include <CGAL/Simple_cartesian.h>
#include <sys/resource.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include "benchmarks/measure.h"
#include "core/curvature.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/synthetic_surfaces.h"

namespace facecap {
namespace {

using Clock = std::chrono::steady_clock;

// A patch limit that never binds: max_rings alone decides the neighbourhood.
constexpr double kUnboundedPatch = 1e9;
// Relative threshold under which the true K counts as zero (left out of the K-sign share).
constexpr double kZeroCurvatureShare = 1e-9;
constexpr int kRuns = 3;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string Format(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

std::string FormatRate(double vertices_per_second) {
  if (vertices_per_second >= 1e6) return Format("%.2f M", vertices_per_second / 1e6);
  return Format("%.1f K", vertices_per_second / 1e3);
}

struct Arguments {
  bool quick = false;
  int cgal_sample = 1;
};

// One benchmark mesh: the noisy mesh, the truth at its noise-free points, and how to build
// its neighbourhoods.
struct BenchmarkCase {
  std::string name;
  Mesh mesh;
  CurvatureTruth truth;
  double mm_per_unit = 1.0;
  CurvatureOptions options;  // patch_mm and max_rings of this mesh
  std::string patch_label;
  bool run_intrinsic = true;
  bool large = false;   // one CGAL run instead of kRuns
  int cgal_stride = 1;  // CGAL on every cgal_stride-th vertex
};

struct Accuracy {
  double rel_rms_h = 0.0;
  double k_sign_percent = 0.0;
};

// Relative RMS error of H (sqrt(mean((H - Ht)^2)) / sqrt(mean(Ht^2))) and the share of vertices
// where sign(K) is right, over `subset` (every vertex when null). Vertices whose true |K| is
// below kZeroCurvatureShare x max |K_true| have no sign and are left out of the K share.
Accuracy Measure(const Eigen::VectorXf& h, const Eigen::VectorXf& k, const CurvatureTruth& truth,
                 const std::vector<int>* subset) {
  const int n = static_cast<int>(truth.H.size());
  const double zero_k = kZeroCurvatureShare * truth.K.cwiseAbs().maxCoeff();
  double error2 = 0.0, truth2 = 0.0;
  int64_t signed_count = 0, right = 0;
  const int count = subset != nullptr ? static_cast<int>(subset->size()) : n;
  for (int i = 0; i < count; ++i) {
    const int v = subset != nullptr ? (*subset)[i] : i;
    error2 += std::pow(h[v] - truth.H[v], 2);
    truth2 += truth.H[v] * truth.H[v];
    if (std::abs(truth.K[v]) < zero_k) continue;
    ++signed_count;
    right += ((k[v] > 0) == (truth.K[v] > 0)) && k[v] != 0;  // an estimate of 0 has no sign
  }
  Accuracy accuracy;
  accuracy.rel_rms_h = std::sqrt(error2 / truth2);
  accuracy.k_sign_percent = signed_count > 0 ? 100.0 * right / signed_count : 0.0;
  return accuracy;
}

struct TimedNeighbourhoods {
  CurvatureNeighbourhoods neighbourhoods;
  double seconds = 0.0;
};

TimedNeighbourhoods BuildTimed(const Mesh& mesh, const VertexAdjacency& adjacency,
                               const PositionsD& positions, double mm_per_unit,
                               const CurvatureOptions& options) {
  TimedNeighbourhoods timed;
  const Clock::time_point start = Clock::now();
  timed.neighbourhoods =
      BuildCurvatureNeighbourhoods(mesh, adjacency, positions, mm_per_unit, options);
  timed.seconds = SecondsSince(start);
  return timed;
}

int64_t SmallestPatch(const CurvatureNeighbourhoods& neighbourhoods) {
  int64_t smallest = INT64_MAX;
  for (int v = 0; v < neighbourhoods.num_vertices(); ++v) {
    smallest = std::min(smallest, neighbourhoods.offsets[v + 1] - neighbourhoods.offsets[v]);
  }
  return smallest;
}

// Runs `body` with TBB's default thread count (threads == 0) or inside an arena of `threads`.
void WithThreads(int threads, const std::function<void()>& body) {
  if (threads == 0) {
    body();
    return;
  }
  tbb::task_arena arena(threads);
  arena.execute(body);
}

struct FacecapRun {
  double seconds = 0.0;      // median wall time of one run
  double cpu_seconds = 0.0;  // mean CPU time of one run
  double cores_used = 0.0;   // CPU time / wall time over all runs
  VertexCurvatures curvatures;
};

FacecapRun TimeFacecap(const Triangles& triangles, const CurvatureNeighbourhoods& neighbourhoods,
                       const PositionsD& positions, const CurvatureOptions& options, int threads) {
  FacecapRun run;
  std::vector<double> times;
  const double cpu_start = facecap::bench::CpuSeconds();
  WithThreads(threads, [&] {
    for (int r = 0; r < kRuns; ++r) {
      const Clock::time_point start = Clock::now();
      VertexCurvatures curvatures =
          EstimateCurvature(triangles, neighbourhoods, positions, options);
      times.push_back(SecondsSince(start));
      run.curvatures = std::move(curvatures);
    }
  });
  run.seconds = facecap::bench::Median(times);
  double wall = 0.0;
  for (const double t : times) wall += t;
  const double cpu = facecap::bench::CpuSeconds() - cpu_start;
  run.cpu_seconds = cpu / kRuns;
  run.cores_used = cpu / wall;
  return run;
}

struct CgalRun {
  double seconds = 0.0;      // median wall time of one run
  double cpu_seconds = 0.0;  // mean CPU time of one run
  double cores_used = 0.0;   // CPU time / wall time over all runs
  Eigen::VectorXf h, k;      // #V; only `vertices` are filled
  std::vector<int> vertices;
  int too_small = 0;  // patches with fewer points than the jet has coefficients
};

// CGAL's degree-2 jet and degree-2 Monge form on the patches of `neighbourhoods`, on every
// stride-th vertex, single-threaded.
CgalRun TimeCgal(const CurvatureNeighbourhoods& neighbourhoods, const PositionsD& positions,
                 const PositionsD& outward_normals, int stride, int runs) {
  using Kernel = CGAL::Simple_cartesian<double>;
  using JetFitting = CGAL::Monge_via_jet_fitting<Kernel>;
  constexpr size_t kJetDegree = 2;
  constexpr size_t kMongeDegree = 2;
  constexpr size_t kJetCoefficients = (kJetDegree + 1) * (kJetDegree + 2) / 2;
  const int n = neighbourhoods.num_vertices();
  CgalRun run;
  run.h = Eigen::VectorXf::Zero(n);
  run.k = Eigen::VectorXf::Zero(n);
  for (int v = 0; v < n; v += stride) run.vertices.push_back(v);
  std::vector<double> times;
  std::vector<Kernel::Point_3> points;
  const double cpu_start = facecap::bench::CpuSeconds();
  for (int r = 0; r < runs; ++r) {
    run.too_small = 0;
    const Clock::time_point start = Clock::now();
    JetFitting fitting;
    for (const int v : run.vertices) {
      points.clear();
      for (int64_t i = neighbourhoods.offsets[v]; i < neighbourhoods.offsets[v + 1]; ++i) {
        const int p = neighbourhoods.patch_vertices[i];
        points.emplace_back(positions(p, 0), positions(p, 1), positions(p, 2));
      }
      if (points.size() < kJetCoefficients) {
        ++run.too_small;
        continue;
      }
      JetFitting::Monge_form form = fitting(points.begin(), points.end(), kJetDegree, kMongeDegree);
      // CGAL's principal curvatures are the eigenvalues of I^-1 II with respect to its Monge
      // normal, whose orientation follows its PCA frame. With respect to the INWARD normal
      // they are facecap's (convex positive), so orient CGAL's normal against the outward
      // area-weighted vertex normal: comply_wrt_given_normal flips the normal and swaps and
      // negates the curvatures when they disagree.
      form.comply_wrt_given_normal(
          Kernel::Vector_3(-outward_normals(v, 0), -outward_normals(v, 1), -outward_normals(v, 2)));
      const double k1 = form.principal_curvatures(0);
      const double k2 = form.principal_curvatures(1);
      run.h[v] = static_cast<float>(0.5 * (k1 + k2));
      run.k[v] = static_cast<float>(k1 * k2);
    }
    times.push_back(SecondsSince(start));
  }
  run.seconds = facecap::bench::Median(times);
  double wall = 0.0;
  for (const double t : times) wall += t;
  const double cpu = facecap::bench::CpuSeconds() - cpu_start;
  run.cpu_seconds = cpu / runs;
  run.cores_used = cpu / wall;
  return run;
}

struct NeighbourhoodRow {
  std::string mesh, patch;
  int vertices = 0;
  double mean_edge = 0.0;
  double mean_rings = 0.0;
  int min_rings = 0, max_rings = 0;
  double forced_percent = 0.0;
  double mean_patch = 0.0;
  double adjacency_seconds = 0.0;
  double build_seconds = 0.0;
  double memory_mb = 0.0;
  double rss_rise_mb = 0.0;  // rise of the peak RSS while the neighbourhoods were built
  double peak_rss_mb = 0.0;
};

struct CurvatureRow {
  std::string mesh;
  int vertices = 0;
  double mean_rings = 0.0;
  std::string method;
  std::string threads;
  std::string rate;
  std::string cores_used = "—";
  std::string cpu_rate = "—";  // vertices per CPU second: less sensitive to shared cores
  Accuracy accuracy;
  std::string ratio = "—";
};

struct Report {
  std::vector<NeighbourhoodRow> neighbourhoods;
  std::vector<CurvatureRow> curvature;
  std::vector<std::string> notes;
};

void PrintRowProgress(const CurvatureRow& row) {
  std::fprintf(stderr,
               "  %-44s threads %-2s %12s/s  cpu/wall %s  relH %.4f  Ksign %6.2f %%  ratio %s\n",
               row.method.c_str(), row.threads.c_str(), row.rate.c_str(), row.cores_used.c_str(),
               row.accuracy.rel_rms_h, row.accuracy.k_sign_percent, row.ratio.c_str());
}

std::string MethodName(const CurvatureOptions& options) {
  return "facecap " + ToString(options.fit) + "/" + ToString(options.param);
}

void RunCase(const BenchmarkCase& c, Report* report) {
  const int n = static_cast<int>(c.mesh.n_vertices());
  std::fprintf(stderr, "%s: %d vertices, patch %s\n", c.name.c_str(), n, c.patch_label.c_str());
  const PositionsD positions = MeshPositions(c.mesh);
  const Triangles triangles = MeshTriangles(c.mesh);

  Clock::time_point start = Clock::now();
  const VertexAdjacency adjacency = BuildAdjacency(c.mesh);
  const double adjacency_seconds = SecondsSince(start);
  const double rss_before_build = facecap::bench::PeakRssMb();
  const TimedNeighbourhoods built =
      BuildTimed(c.mesh, adjacency, positions, c.mm_per_unit, c.options);
  const CurvatureNeighbourhoods& neighbourhoods = built.neighbourhoods;

  NeighbourhoodRow nrow;
  nrow.mesh = c.name;
  nrow.patch = c.patch_label;
  nrow.vertices = n;
  nrow.mean_edge = MeanEdgeLength(c.mesh, positions);
  const std::vector<int64_t> histogram = neighbourhoods.RingHistogram();
  int64_t ring_sum = 0;
  nrow.min_rings = static_cast<int>(histogram.size());
  for (size_t r = 0; r < histogram.size(); ++r) {
    if (histogram[r] == 0) continue;
    ring_sum += static_cast<int64_t>(r) * histogram[r];
    nrow.min_rings = std::min(nrow.min_rings, static_cast<int>(r));
    nrow.max_rings = static_cast<int>(r);
  }
  nrow.mean_rings = static_cast<double>(ring_sum) / n;
  int64_t forced = 0;
  for (const uint8_t f : neighbourhoods.forced) forced += f;
  nrow.forced_percent = 100.0 * forced / n;
  nrow.mean_patch = static_cast<double>(neighbourhoods.patch_vertices.size()) / n;
  nrow.adjacency_seconds = adjacency_seconds;
  nrow.build_seconds = built.seconds;
  nrow.memory_mb = neighbourhoods.MemoryBytes() / 1e6;
  nrow.rss_rise_mb = facecap::bench::PeakRssMb() - rss_before_build;
  std::fprintf(stderr, "  neighbourhoods: %.3f s, %.1f MB, mean rings %.2f, mean patch %.1f\n",
               built.seconds, nrow.memory_mb, nrow.mean_rings, nrow.mean_patch);

  // The cubic fit needs more vertices per patch than the quadric: if some patch of the quadric
  // build is too small for it, the cubic gets neighbourhoods built for it.
  TimedNeighbourhoods cubic_built;
  const CurvatureNeighbourhoods* cubic_neighbourhoods = &neighbourhoods;
  if (SmallestPatch(neighbourhoods) < 11) {
    CurvatureOptions cubic = c.options;
    cubic.fit = CurvatureFit::kCubic;
    cubic_built = BuildTimed(c.mesh, adjacency, positions, c.mm_per_unit, cubic);
    cubic_neighbourhoods = &cubic_built.neighbourhoods;
    report->notes.push_back(c.name + ": the cubic fit uses its own neighbourhoods (a patch of " +
                            std::to_string(SmallestPatch(neighbourhoods)) +
                            " vertices is too small for it), built in " +
                            Format("%.3f s", cubic_built.seconds));
  }

  std::vector<CurvatureOptions> methods;
  CurvatureOptions method = c.options;
  methods.push_back(method);  // quadric / projection, the default
  method.fit = CurvatureFit::kCubic;
  methods.push_back(method);
  if (c.run_intrinsic) {
    method.fit = CurvatureFit::kQuadric;
    method.param = Parameterization::kIntrinsic;
    methods.push_back(method);
  }

  const PositionsD normals = VertexNormals(triangles, positions);
  const int cgal_runs = c.large ? 1 : kRuns;
  const CgalRun cgal = TimeCgal(neighbourhoods, positions, normals, c.cgal_stride, cgal_runs);
  const double cgal_rate = cgal.vertices.size() / cgal.seconds;
  const double cgal_cpu_rate = cgal.vertices.size() / cgal.cpu_seconds;
  const bool sampled = c.cgal_stride > 1;
  const std::vector<int>* cgal_subset = sampled ? &cgal.vertices : nullptr;

  auto base_row = [&] {
    CurvatureRow row;
    row.mesh = c.name;
    row.vertices = n;
    row.mean_rings = nrow.mean_rings;
    return row;
  };

  const VertexCurvatures* default_curvatures = nullptr;
  FacecapRun default_run;
  for (const CurvatureOptions& options : methods) {
    const CurvatureNeighbourhoods& used =
        options.fit == CurvatureFit::kCubic ? *cubic_neighbourhoods : neighbourhoods;
    for (const int threads : {0, 1}) {
      FacecapRun run = TimeFacecap(triangles, used, positions, options, threads);
      CurvatureRow row = base_row();
      row.method = MethodName(options);
      row.threads = threads == 0 ? std::to_string(tbb::info::default_concurrency()) : "1";
      const double rate = n / run.seconds;
      row.rate = FormatRate(rate);
      row.cores_used = Format("%.2f", run.cores_used);
      const double cpu_rate = n / run.cpu_seconds;
      row.cpu_rate = FormatRate(cpu_rate);
      row.accuracy = Measure(run.curvatures.H, run.curvatures.K, c.truth, nullptr);
      if (threads == 1) {
        row.ratio =
            Format("%.1fx", rate / cgal_rate) + Format(" (%.1fx)", cpu_rate / cgal_cpu_rate);
      }
      if (run.curvatures.num_undetermined > 0) {
        report->notes.push_back(c.name + ", " + row.method + ": " +
                                std::to_string(run.curvatures.num_undetermined) +
                                " undetermined vertices");
      }
      PrintRowProgress(row);
      report->curvature.push_back(row);
      if (threads == 0 && options.fit == CurvatureFit::kQuadric &&
          options.param == Parameterization::kProjection) {
        default_run = std::move(run);
        default_curvatures = &default_run.curvatures;
      }
    }
  }
  if (!c.run_intrinsic) {
    report->notes.push_back(c.name + ": quadric/intrinsic skipped (too slow at this size: " +
                            "extrapolate from the 100k face rows)");
  }

  CurvatureRow row = base_row();
  row.method = sampled ? "CGAL jet 2 / Monge 2, 1 in " + std::to_string(c.cgal_stride) +
                             " vertices (" + std::to_string(cgal.vertices.size()) + ")"
                       : "CGAL jet 2 / Monge 2";
  row.threads = "1";
  row.rate = FormatRate(cgal_rate);
  row.cores_used = Format("%.2f", cgal.cores_used);
  row.cpu_rate = FormatRate(cgal_cpu_rate);
  row.accuracy = Measure(cgal.h, cgal.k, c.truth, cgal_subset);
  PrintRowProgress(row);
  report->curvature.push_back(row);
  if (cgal.too_small > 0) {
    report->notes.push_back(c.name + ": CGAL skipped " + std::to_string(cgal.too_small) +
                            " patches with fewer than 6 points (counted as 0 curvature)");
  }
  if (sampled && default_curvatures != nullptr) {
    CurvatureRow same = base_row();
    same.method = "facecap quadric/projection on CGAL's sample";
    same.threads = "—";
    same.rate = "—";
    same.accuracy = Measure(default_curvatures->H, default_curvatures->K, c.truth, cgal_subset);
    PrintRowProgress(same);
    report->curvature.push_back(same);
  }
  nrow.peak_rss_mb = facecap::bench::PeakRssMb();
  report->neighbourhoods.push_back(nrow);
}

void PrintReport(const Report& report) {
  std::printf("\n### Neighbourhoods (built once per mesh, TBB default threads)\n\n");
  std::printf(
      "| mesh | vertices | mean edge | patch | mean rings | rings min-max | forced | "
      "mean patch size | adjacency s | build s | memory MB | peak RSS rise in build MB | "
      "peak RSS MB so far |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const NeighbourhoodRow& r : report.neighbourhoods) {
    std::printf(
        "| %s | %d | %.4g | %s | %.2f | %d-%d | %.2f %% | %.1f | %.3f | %.3f | %.1f | %.0f | "
        "%.0f |\n",
        r.mesh.c_str(), r.vertices, r.mean_edge, r.patch.c_str(), r.mean_rings, r.min_rings,
        r.max_rings, r.forced_percent, r.mean_patch, r.adjacency_seconds, r.build_seconds,
        r.memory_mb, r.rss_rise_mb, r.peak_rss_mb);
  }
  std::printf(
      "\n### Curvature\n\n"
      "vertices/s: wall clock, median of 3 runs (CGAL on the large mesh: 1 run); CPU/wall: cores "
      "the process really had; vertices/CPU-s: per second of CPU time. facecap/CGAL: throughput "
      "ratio at one thread each, wall clock (CPU time in brackets).\n\n");
  std::printf(
      "| mesh | vertices | mean rings | method | threads | vertices/s | CPU/wall | "
      "vertices/CPU-s | rel RMS H | K-sign %% | facecap/CGAL |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const CurvatureRow& r : report.curvature) {
    std::printf("| %s | %d | %.2f | %s | %s | %s | %s | %s | %.4f | %.2f | %s |\n", r.mesh.c_str(),
                r.vertices, r.mean_rings, r.method.c_str(), r.threads.c_str(), r.rate.c_str(),
                r.cores_used.c_str(), r.cpu_rate.c_str(), r.accuracy.rel_rms_h,
                r.accuracy.k_sign_percent, r.ratio.c_str());
  }
  if (!report.notes.empty()) {
    std::printf("\nNotes:\n");
    for (const std::string& note : report.notes) std::printf("- %s\n", note.c_str());
  }
  std::printf("\nPeak RSS: %.0f MB\n", facecap::bench::PeakRssMb());
}

// Sets a patch that never binds and max_rings, for the analytic meshes in mesh units.
void UseRings(int rings, BenchmarkCase* c) {
  c->options.patch_mm = kUnboundedPatch;
  c->options.max_rings = rings;
  c->patch_label = "unbounded, max " + std::to_string(rings) + " rings";
}

BenchmarkCase FromSurface(const std::string& name, SyntheticSurface surface) {
  BenchmarkCase c;
  c.name = name;
  c.mesh = std::move(surface.mesh);
  c.truth = std::move(surface.truth);
  return c;
}

// The face-like surface in mm with `sigma_mm` of Gaussian noise along the normal, the paper's
// 3 mm patch (max 5 rings) at 1 mm per unit.
BenchmarkCase FaceCase(int approx_vertices, double sigma_mm, const std::string& name) {
  FaceLikeSurface face = MakeFaceLikeSurface(approx_vertices);
  AddNormalNoise(face.surface.mesh, sigma_mm, /*seed=*/7);
  BenchmarkCase c = FromSurface(name, std::move(face.surface));
  c.mm_per_unit = 1.0;
  c.options.patch_mm = 3.0;
  c.options.max_rings = 5;
  c.patch_label = "3 mm, max 5 rings";
  return c;
}

// The 1-minute load average: the cores are shared, so throughput depends on what else runs.
std::string LoadAverage() {
  double load = -1.0;
  if (std::FILE* file = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(file, "%lf", &load) != 1) load = -1.0;
    std::fclose(file);
  }
  return load >= 0 ? Format("%.2f", load) : "unknown";
}

int Run(const Arguments& arguments) {
  SetLogLevel(LogLevel::kQuiet);  // facecap's progress lines would interleave with ours
  const std::string load_at_start = LoadAverage();
  std::fprintf(stderr, "TBB default concurrency: %d, load average %s\n",
               tbb::info::default_concurrency(), load_at_start.c_str());
  SurfaceOptions noisy;
  noisy.normal_noise = 0.1;  // sigma = 0.1 x mean edge, along the normal (as the tests' anchors)
  constexpr double kFaceNoiseMm = 0.02;

  std::vector<std::function<BenchmarkCase()>> cases;
  // The anchors' figures depend on how many edges the patch spans: 5 rings (the tests) and
  // 6 rings (the reference figures in the header).
  for (const int rings : {5, 6}) {
    cases.push_back([&, rings] {
      BenchmarkCase c = FromSurface("icosphere s4, sigma 0.1 edge", MakeIcosphere(1.0, 4, noisy));
      UseRings(rings, &c);
      return c;
    });
    cases.push_back([&, rings] {
      BenchmarkCase c =
          FromSurface("torus 50x100, sigma 0.1 edge", MakeTorus(2.0, 1.0, 50, 100, noisy));
      UseRings(rings, &c);
      return c;
    });
  }
  cases.push_back([&] {
    BenchmarkCase c = FromSurface("icosphere s7, sigma 0.1 edge", MakeIcosphere(1.0, 7, noisy));
    UseRings(5, &c);
    return c;
  });
  cases.push_back([&] { return FaceCase(100000, kFaceNoiseMm, "face 100k, sigma 0.02 mm"); });
  if (!arguments.quick) {
    cases.push_back([&] {
      BenchmarkCase c = FaceCase(1500000, kFaceNoiseMm, "face 1.5M, sigma 0.02 mm");
      c.large = true;
      c.run_intrinsic = false;
      c.cgal_stride = arguments.cgal_sample;
      return c;
    });
  }

  Report report;
  for (const auto& make : cases) {
    const Clock::time_point start = Clock::now();
    const BenchmarkCase c = make();
    std::fprintf(stderr, "built %s in %.1f s\n", c.name.c_str(), SecondsSince(start));
    RunCase(c, &report);
  }
  report.notes.push_back("TBB default concurrency " +
                         std::to_string(tbb::info::default_concurrency()) +
                         "; 1-minute load average " + load_at_start + " at the start, " +
                         LoadAverage() + " at the end (the cores are shared)");
  PrintReport(report);
  return 0;
}

void PrintUsage() {
  std::fprintf(stderr,
               "usage: curvature_benchmark [--quick] [--cgal-sample N]\n"
               "  --quick          skip the ~1.5 M vertex face-like mesh\n"
               "  --cgal-sample N  run CGAL on every N-th vertex of the ~1.5 M vertex mesh\n");
}

}  // namespace
}  // namespace facecap

int main(int argc, char** argv) {
  facecap::Arguments arguments;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--quick") {
      arguments.quick = true;
    } else if (arg == "--cgal-sample" && i + 1 < argc) {
      char* end = nullptr;
      const long value = std::strtol(argv[++i], &end, 10);
      if (*end != '\0' || value < 1) {
        std::fprintf(stderr, "--cgal-sample needs a positive integer, got '%s'\n", argv[i]);
        return 2;
      }
      arguments.cgal_sample = static_cast<int>(value);
    } else if (arg == "--help" || arg == "-h") {
      facecap::PrintUsage();
      return 0;
    } else {
      std::fprintf(stderr, "unknown argument '%s'\n", arg.c_str());
      facecap::PrintUsage();
      return 2;
    }
  }
  try {
    return facecap::Run(arguments);
  } catch (const facecap::Error& error) {
    std::fprintf(stderr, "curvature_benchmark: %s\n", error.what());
    return 1;
  }
}
