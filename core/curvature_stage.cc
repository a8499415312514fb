#include "core/curvature_stage.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/stats.h"
#include "core/files.h"
#include "core/landmarks_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"

namespace facecap {

void CurvatureJob::Check() const {
  options.Check();
  if (mesh_path.empty()) throw InvalidInput("curvature: no input mesh given");
  if (out_path.empty()) throw InvalidInput("curvature: no output path given (--out OUT.ply)");
  if (FileExtension(out_path) != "ply") {
    throw InvalidInput("curvature: the output must be a .ply file (got " + out_path + ")");
  }
  if (mm_per_unit && (!(*mm_per_unit > 0) || !std::isfinite(*mm_per_unit))) {
    throw InvalidInput("--mm-per-unit must be positive, got " + std::to_string(*mm_per_unit));
  }
  if (intercanthal_mm && !(*intercanthal_mm > 10 && *intercanthal_mm < 60)) {
    throw InvalidInput("--intercanthal-mm must be a plausible width (10-60 mm), got " +
                       std::to_string(*intercanthal_mm));
  }
  if (!mm_per_unit && landmarks_path.empty()) {
    throw InvalidInput("no scale: give --mm-per-unit S or --landmarks L.json");
  }
}

double ResolveMmPerUnit(const Mesh& mesh, const std::optional<double>& mm_per_unit,
                        const std::string& landmarks_path,
                        const std::optional<double>& intercanthal_mm,
                        const std::string& population, std::string* source) {
  if (mm_per_unit) {
    *source = "--mm-per-unit";
    return *mm_per_unit;
  }
  LandmarkSet landmarks = ReadLandmarks(landmarks_path);
  ResolveLandmarks(&landmarks, mesh, landmarks_path);
  if (landmarks.mm_per_unit) {
    *source = "mm_per_unit of " + landmarks_path;
    return *landmarks.mm_per_unit;
  }
  double width_mm = 0;
  if (intercanthal_mm) {
    width_mm = *intercanthal_mm;
    *source = "inner eye corners of " + landmarks_path + " and --intercanthal-mm";
  } else {
    const Anthropometry table = ReadAnthropometry(FindConfigFile("anthropometry.yaml"));
    const auto& p = table.Get(population);
    width_mm = p.intercanthal_mean_mm;
    *source = "inner eye corners of " + landmarks_path + " and the " + p.name +
              " mean intercanthal width";
  }
  std::ostringstream s;
  s << " (" << width_mm << " mm)";
  *source += s.str();
  return MmPerUnitFromEndocanthions(landmarks, width_mm);
}

CurvatureSummary RunCurvatureJob(const CurvatureJob& job) {
  job.Check();
  CheckOutputFile(job.out_path, "curvature", {job.mesh_path, job.landmarks_path});
  CurvatureSummary summary;
  Stopwatch watch;
  MeshReadReport report;
  const Mesh mesh = ReadMesh(job.mesh_path, {}, &report);
  summary.repairs = report.RepairSummary();
  summary.mm_per_unit = ResolveMmPerUnit(mesh, job.mm_per_unit, job.landmarks_path,
                                         job.intercanthal_mm, job.population,
                                         &summary.scale_source);
  summary.seconds_read = watch.Seconds();

  watch = Stopwatch();
  const VertexAdjacency adjacency = BuildAdjacency(mesh);
  const PositionsD positions = MeshPositions(mesh);
  const CurvatureNeighbourhoods neighbourhoods = BuildCurvatureNeighbourhoods(
      mesh, adjacency, positions, summary.mm_per_unit, job.options);
  summary.seconds_neighbourhoods = watch.Seconds();

  watch = Stopwatch();
  const VertexCurvatures c =
      EstimateCurvature(MeshTriangles(mesh), neighbourhoods, positions, job.options);
  summary.seconds_fit = watch.Seconds();

  summary.vertices = static_cast<int>(mesh.n_vertices());
  summary.faces = static_cast<int>(mesh.n_faces());
  for (const uint8_t b : adjacency.is_boundary) summary.boundary_vertices += b;
  summary.ring_histogram = neighbourhoods.RingHistogram();
  for (const uint8_t f : neighbourhoods.forced) summary.forced_rings += f;
  summary.undetermined = c.num_undetermined;
  std::vector<double> abs_h(c.H.size()), abs_k(c.K.size());
  int positive = 0, negative = 0;
  const double s = summary.mm_per_unit;
  for (Eigen::Index v = 0; v < c.H.size(); ++v) {
    abs_h[v] = std::abs(c.H[v]) / s;
    abs_k[v] = std::abs(c.K[v]) / (s * s);
    positive += c.K[v] > 0;
    negative += c.K[v] < 0;
  }
  summary.median_abs_H_per_mm = Median(abs_h);
  summary.median_abs_K_per_mm2 = Median(abs_k);
  summary.share_K_positive = double(positive) / summary.vertices;
  summary.share_K_negative = double(negative) / summary.vertices;

  watch = Stopwatch();
  VertexProperties attributes;
  auto to_vector = [](const Eigen::VectorXf& x) { return std::vector<float>(x.data(), x.data() + x.size()); };
  attributes.AddFloat("H", to_vector(c.H));
  attributes.AddFloat("K", to_vector(c.K));
  attributes.AddFloat("k1", to_vector(c.k1));
  attributes.AddFloat("k2", to_vector(c.k2));
  attributes.AddUchar("rings", neighbourhoods.rings);
  WriteMesh(job.out_path, mesh, attributes, job.ascii ? PlyEncoding::kAscii : PlyEncoding::kBinary);
  summary.seconds_write = watch.Seconds();
  return summary;
}

std::string CurvatureSummary::ToText() const {
  std::ostringstream out;
  out << "vertices        " << vertices << " (" << boundary_vertices << " on a boundary), faces "
      << faces << "\n";
  if (!repairs.empty()) out << "repaired        " << repairs << "\n";
  out << "scale           " << mm_per_unit << " mm per unit, from " << scale_source << "\n";
  out << "rings used     ";
  for (size_t r = 1; r < ring_histogram.size(); ++r) {
    if (ring_histogram[r] > 0) {
      out << " " << r << ":" << ring_histogram[r] << " ("
          << std::round(1000.0 * ring_histogram[r] / std::max(1, vertices)) / 10.0 << "%)";
    }
  }
  out << "\n";
  if (forced_rings > 0) {
    out << "grown           " << forced_rings
        << " patches past the distance rule to have enough points for the fit\n";
  }
  if (undetermined > 0) out << "undetermined    " << undetermined << " vertices (curvature 0)\n";
  out << "median |H|      " << median_abs_H_per_mm << " 1/mm, median |K| " << median_abs_K_per_mm2
      << " 1/mm^2, K>0 on " << std::round(1000 * share_K_positive) / 10 << "%, K<0 on "
      << std::round(1000 * share_K_negative) / 10 << "%\n";
  out << "time            read " << seconds_read << " s, neighbourhoods " << seconds_neighbourhoods
      << " s, fit " << seconds_fit << " s ("
      << (seconds_fit > 0 ? vertices / seconds_fit / 1e6 : 0) << " M vertices/s), write "
      << seconds_write << " s\n";
  return out.str();
}

}  // namespace facecap
