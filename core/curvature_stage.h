// The `facecap curvature` stage: read a mesh, find its scale, estimate curvature, write a PLY
// with float vertex properties H, K, k1, k2 (inverse mesh units) and uchar `rings`.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/curvature.h"

namespace facecap {

struct CurvatureJob {
  std::string mesh_path;   // PLY or OBJ
  std::string out_path;    // PLY
  // Scale: an explicit mm per mesh unit wins; otherwise a landmarks file (its mm_per_unit, else
  // the inner eye corners with the intercanthal width below).
  std::optional<double> mm_per_unit;
  std::string landmarks_path;
  // Intercanthal width in mm for the scale from the inner eye corners; unset = the mean of
  // `population` in configs/anthropometry.yaml (its default population when empty).
  std::optional<double> intercanthal_mm;
  std::string population;
  CurvatureOptions options;
  bool ascii = false;  // write an ASCII PLY instead of binary

  void Check() const;  // throws InvalidInput
};

struct CurvatureSummary {
  int vertices = 0;
  int faces = 0;
  int boundary_vertices = 0;
  double mm_per_unit = 0;
  std::string scale_source;       // how the scale was found
  std::string repairs;            // what reading repaired (empty: nothing)
  std::vector<int64_t> ring_histogram;
  int64_t forced_rings = 0;       // patches grown past the distance rule to be determined
  int undetermined = 0;
  double seconds_read = 0, seconds_neighbourhoods = 0, seconds_fit = 0, seconds_write = 0;
  // Median |H| and |K| in inverse mm, and the share of vertices of each K sign.
  double median_abs_H_per_mm = 0, median_abs_K_per_mm2 = 0;
  double share_K_positive = 0, share_K_negative = 0;

  std::string ToText() const;
};

// Resolves the scale of a mesh as CurvatureJob describes. Throws InvalidInput (no scale, a bad
// landmark) and IoError.
double ResolveMmPerUnit(const Mesh& mesh, const std::optional<double>& mm_per_unit,
                        const std::string& landmarks_path,
                        const std::optional<double>& intercanthal_mm,
                        const std::string& population, std::string* source);

// Runs the stage; writes nothing unless everything succeeded.
CurvatureSummary RunCurvatureJob(const CurvatureJob& job);

}  // namespace facecap
