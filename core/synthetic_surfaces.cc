#include "core/synthetic_surfaces.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <functional>
#include <map>
#include <random>

#include "core/error.h"
#include "core/geometry.h"
#include "core/smooth.h"

namespace facecap {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Curvature of a height field z = f(x, y) with the upward (+z) normal taken as outward,
// in facecap's convention (k = -eig(I^-1 II)).
void GraphCurvature(double fx, double fy, double fxx, double fxy, double fyy, double* k1,
                    double* k2, double* H, double* K) {
  const double E = 1 + fx * fx, F = fx * fy, G = 1 + fy * fy;
  const double w = std::sqrt(1 + fx * fx + fy * fy);
  const double L = fxx / w, M = fxy / w, N = fyy / w;
  const double det = E * G - F * F;
  *K = (L * N - M * M) / det;
  *H = -(E * N - 2 * F * M + G * L) / (2 * det);
  const double disc = std::sqrt(std::max(0.0, (*H) * (*H) - *K));
  *k1 = *H + disc;
  *k2 = *H - disc;
}

void ResizeTruth(CurvatureTruth* truth, int n) {
  truth->k1.resize(n);
  truth->k2.resize(n);
  truth->H.resize(n);
  truth->K.resize(n);
}

void Finish(SyntheticSurface* s, const SurfaceOptions& options) {
  s->clean_positions = MeshPositions(s->mesh);
  if (options.normal_noise > 0) {
    const double mean_edge = MeanEdgeLength(s->mesh, s->clean_positions);
    AddNormalNoise(s->mesh, options.normal_noise * mean_edge, options.seed);
  }
}

// A grid surface: positions from (i, j) -> parameter (s, t) -> point, with optional jitter in
// the parameter domain. Periodic in s and/or t closes the surface.
struct GridSpec {
  int nu, nv;
  bool periodic_u, periodic_v;
  std::function<Eigen::Vector3d(double, double)> point;  // (s, t) in [0,1]
  std::function<void(double, double, double*, double*, double*, double*)> curvature;
};

SyntheticSurface MakeGrid(const std::string& name, const GridSpec& spec,
                          const SurfaceOptions& options, bool flip) {
  SyntheticSurface s;
  s.name = name;
  std::mt19937 rng(options.seed * 7919u + 17u);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const int cu = spec.periodic_u ? spec.nu : spec.nu - 1;  // cells along u
  const int cv = spec.periodic_v ? spec.nv : spec.nv - 1;
  const int n = spec.nu * spec.nv;
  PositionsD positions(n, 3);
  ResizeTruth(&s.truth, n);
  for (int j = 0; j < spec.nv; ++j) {
    for (int i = 0; i < spec.nu; ++i) {
      double su = static_cast<double>(i) / cu;
      double sv = static_cast<double>(j) / cv;
      const bool border_u = !spec.periodic_u && (i == 0 || i == spec.nu - 1);
      const bool border_v = !spec.periodic_v && (j == 0 || j == spec.nv - 1);
      if (options.jitter > 0) {
        // Jitter stays inside the cell and keeps the border straight.
        if (!border_u) su += options.jitter * 0.5 * uniform(rng) / cu;
        if (!border_v) sv += options.jitter * 0.5 * uniform(rng) / cv;
      }
      const int v = j * spec.nu + i;
      positions.row(v) = spec.point(su, sv).transpose();
      double k1, k2, H, K;
      spec.curvature(su, sv, &k1, &k2, &H, &K);
      s.truth.k1[v] = k1;
      s.truth.k2[v] = k2;
      s.truth.H[v] = H;
      s.truth.K[v] = K;
    }
  }
  std::vector<Eigen::Vector3i> tris;
  for (int j = 0; j < cv; ++j) {
    for (int i = 0; i < cu; ++i) {
      const int i1 = (i + 1) % spec.nu, j1 = (j + 1) % spec.nv;
      const int a = j * spec.nu + i, b = j * spec.nu + i1, c = j1 * spec.nu + i1,
                d = j1 * spec.nu + i;
      // Alternate the diagonal so the triangulation has no preferred direction.
      if ((i + j) % 2 == 0) {
        tris.emplace_back(a, b, c);
        tris.emplace_back(a, c, d);
      } else {
        tris.emplace_back(a, b, d);
        tris.emplace_back(b, c, d);
      }
    }
  }
  Triangles triangles(tris.size(), 3);
  for (size_t f = 0; f < tris.size(); ++f) {
    triangles.row(f) = flip ? Eigen::RowVector3i(tris[f][0], tris[f][2], tris[f][1])
                            : tris[f].transpose();
  }
  s.mesh = MakeMesh(positions, triangles);
  Finish(&s, options);
  return s;
}

}  // namespace

void AddNormalNoise(Mesh& mesh, double sigma, uint32_t seed) {
  const PositionsD positions = MeshPositions(mesh);
  const PositionsD normals = VertexNormals(MeshTriangles(mesh), positions);
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, sigma);
  PositionsD noisy = positions;
  for (Eigen::Index v = 0; v < positions.rows(); ++v) noisy.row(v) += gauss(rng) * normals.row(v);
  SetMeshPositions(mesh, noisy);
}

SyntheticSurface MakeIcosphere(double radius, int subdivisions, const SurfaceOptions& options) {
  if (subdivisions < 0 || subdivisions > 9) {
    throw InvalidInput("icosphere subdivisions must be in 0..9, got " +
                       std::to_string(subdivisions));
  }
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> points = {
      {-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
      {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : points) p.normalize();
  std::vector<Eigen::Vector3i> faces = {
      {0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      points.push_back((points[a] + points[b]).normalized());
      const int id = static_cast<int>(points.size()) - 1;
      midpoint.emplace(key, id);
      return id;
    };
    std::vector<Eigen::Vector3i> next;
    next.reserve(faces.size() * 4);
    for (const auto& f : faces) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      next.emplace_back(f[0], ab, ca);
      next.emplace_back(f[1], bc, ab);
      next.emplace_back(f[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    faces.swap(next);
  }
  const int n = static_cast<int>(points.size());
  if (options.jitter > 0) {
    // Tangential jitter, then back onto the sphere.
    const double edge = std::sqrt(8 * kPi / (std::sqrt(3.0) * n));  // unit sphere
    std::mt19937 rng(options.seed * 7919u + 17u);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    for (auto& p : points) {
      const Eigen::Vector3d offset(uniform(rng), uniform(rng), uniform(rng));
      const Eigen::Vector3d tangential = offset - offset.dot(p) * p;
      p = (p + 0.5 * options.jitter * edge * tangential).normalized();
    }
  }
  PositionsD positions(n, 3);
  for (int v = 0; v < n; ++v) positions.row(v) = radius * points[v].transpose();
  Triangles triangles(faces.size(), 3);
  for (size_t f = 0; f < faces.size(); ++f) triangles.row(f) = faces[f].transpose();
  SyntheticSurface s;
  s.name = "icosphere";
  s.mesh = MakeMesh(positions, triangles);
  ResizeTruth(&s.truth, n);
  s.truth.k1.setConstant(1.0 / radius);
  s.truth.k2.setConstant(1.0 / radius);
  s.truth.H.setConstant(1.0 / radius);
  s.truth.K.setConstant(1.0 / (radius * radius));
  Finish(&s, options);
  return s;
}

SyntheticSurface MakeTorus(double major_radius, double minor_radius, int nu, int nv,
                           const SurfaceOptions& options) {
  if (!(major_radius > minor_radius && minor_radius > 0) || nu < 3 || nv < 3) {
    throw InvalidInput("torus needs R > r > 0 and at least 3 x 3 vertices");
  }
  GridSpec spec;
  spec.nu = nu;  // around the tube
  spec.nv = nv;  // around the axis
  spec.periodic_u = spec.periodic_v = true;
  const double R = major_radius, r = minor_radius;
  spec.point = [=](double s, double t) {
    const double theta = 2 * kPi * s, phi = 2 * kPi * t;
    return Eigen::Vector3d((R + r * std::cos(theta)) * std::cos(phi),
                           (R + r * std::cos(theta)) * std::sin(phi), r * std::sin(theta));
  };
  spec.curvature = [=](double s, double, double* k1, double* k2, double* H, double* K) {
    const double c = std::cos(2 * kPi * s);
    const double a = 1.0 / r, b = c / (R + r * c);
    *k1 = std::max(a, b);
    *k2 = std::min(a, b);
    *H = 0.5 * (a + b);
    *K = a * b;
  };
  // (s, t) increasing gives normals d/ds x d/dt pointing inward for this parametrisation: flip.
  return MakeGrid("torus", spec, options, /*flip=*/true);
}

SyntheticSurface MakeCylinder(double radius, double height, int nu, int nv,
                              const SurfaceOptions& options) {
  if (!(radius > 0 && height > 0) || nu < 3 || nv < 2) {
    throw InvalidInput("cylinder needs r > 0, h > 0 and at least 3 x 2 vertices");
  }
  GridSpec spec;
  spec.nu = nu;
  spec.nv = nv;
  spec.periodic_u = true;
  spec.periodic_v = false;
  spec.point = [=](double s, double t) {
    const double phi = 2 * kPi * s;
    return Eigen::Vector3d(radius * std::cos(phi), radius * std::sin(phi), height * (t - 0.5));
  };
  spec.curvature = [=](double, double, double* k1, double* k2, double* H, double* K) {
    *k1 = 1.0 / radius;
    *k2 = 0.0;
    *H = 0.5 / radius;
    *K = 0.0;
  };
  return MakeGrid("cylinder", spec, options, /*flip=*/false);
}

namespace {
SyntheticSurface MakeHeightField(const std::string& name, double half, int n,
                                 std::function<double(double, double)> f,
                                 std::function<void(double, double, double*, double*, double*,
                                                    double*, double*)>
                                     derivatives,
                                 const SurfaceOptions& options) {
  GridSpec spec;
  spec.nu = spec.nv = n;
  spec.periodic_u = spec.periodic_v = false;
  spec.point = [=](double s, double t) {
    const double x = half * (2 * s - 1), y = half * (2 * t - 1);
    return Eigen::Vector3d(x, y, f(x, y));
  };
  spec.curvature = [=](double s, double t, double* k1, double* k2, double* H, double* K) {
    const double x = half * (2 * s - 1), y = half * (2 * t - 1);
    double fx, fy, fxx, fxy, fyy;
    derivatives(x, y, &fx, &fy, &fxx, &fxy, &fyy);
    GraphCurvature(fx, fy, fxx, fxy, fyy, k1, k2, H, K);
  };
  return MakeGrid(name, spec, options, /*flip=*/false);
}
}  // namespace

SyntheticSurface MakeSaddle(double a, double half_size, int n, const SurfaceOptions& options) {
  return MakeHeightField(
      "saddle", half_size, n, [=](double x, double y) { return (x * x - y * y) / (2 * a); },
      [=](double x, double y, double* fx, double* fy, double* fxx, double* fxy, double* fyy) {
        *fx = x / a;
        *fy = -y / a;
        *fxx = 1 / a;
        *fxy = 0;
        *fyy = -1 / a;
      },
      options);
}

SyntheticSurface MakeParaboloid(double a, double half_size, int n, const SurfaceOptions& options) {
  return MakeHeightField(
      "paraboloid", half_size, n, [=](double x, double y) { return -(x * x + y * y) / (2 * a); },
      [=](double x, double y, double* fx, double* fy, double* fxx, double* fxy, double* fyy) {
        *fx = -x / a;
        *fy = -y / a;
        *fxx = -1 / a;
        *fxy = 0;
        *fyy = -1 / a;
      },
      options);
}

namespace {

double Gauss2(double x, double y, double cx, double cy, double sx, double sy) {
  const double dx = (x - cx) / sx, dy = (y - cy) / sy;
  return std::exp(-0.5 * (dx * dx + dy * dy));
}

// Face-like height (mm, towards the viewer) at (x, y): x to the face's left, y up.
double FaceHeight(double x, double y) {
  // An ellipsoidal dome wider than the face outline, so the rim is not steep.
  const double ex = x / 100.0, ey = y / 125.0;
  const double dome = 55.0 * std::sqrt(std::max(1e-4, 1.0 - ex * ex - ey * ey));
  double z = dome;
  // Nose: tip (pronasale) at (0, -8), bridge along y up to the eyes.
  z += 20.0 * Gauss2(x, y, 0, -8, 8.5, 11);
  z += 9.0 * Gauss2(x, y, 0, 14, 5.5, 16);
  // Nostril wings.
  z += 4.0 * Gauss2(x, y, 11, -14, 5, 4) + 4.0 * Gauss2(x, y, -11, -14, 5, 4);
  // Eye sockets and the eyes' bulge; inner corners where socket meets the nasal bridge.
  for (const double side : {-1.0, 1.0}) {
    z -= 11.0 * Gauss2(x, y, side * 31, 30, 12, 8.5);
    z += 4.0 * Gauss2(x, y, side * 32, 30, 8, 4.5);      // eyeball / lids
    z += 4.5 * Gauss2(x, y, side * 31, 46, 15, 4.5);     // brow ridge
    z += 5.0 * Gauss2(x, y, side * 44, -8, 13, 12);      // cheekbone
  }
  // Lips and the mouth line.
  z += 5.0 * Gauss2(x, y, 0, -38, 17, 7);
  z -= 2.5 * Gauss2(x, y, 0, -38.5, 20, 2.5);
  // Chin.
  z += 6.0 * Gauss2(x, y, 0, -70, 16, 10);
  return z;
}

}  // namespace

FaceLikeSurface MakeFaceLikeSurface(int approx_vertices, const SurfaceOptions& options) {
  if (approx_vertices < 100) {
    throw InvalidInput("face-like surface needs at least 100 vertices, got " +
                       std::to_string(approx_vertices));
  }
  const double half_x = 75, half_y = 95;  // mm; the face is the ellipse inside this box
  // Grid points inside the ellipse are ~pi/4 of the box.
  const double spacing = std::sqrt(kPi * half_x * half_y / approx_vertices);
  const int n = static_cast<int>(std::ceil(2 * half_y / spacing)) + 1;
  const int m = static_cast<int>(std::ceil(2 * half_x / spacing)) + 1;
  std::mt19937 rng(options.seed * 7919u + 17u);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<int> index(n * m, -1);
  std::vector<Eigen::Vector3d> points;
  auto inside = [&](double x, double y) {
    return (x / half_x) * (x / half_x) + (y / half_y) * (y / half_y) <= 1.0;
  };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < m; ++i) {
      double x = -half_x + i * spacing, y = -half_y + j * spacing;
      if (!inside(x, y)) continue;
      if (options.jitter > 0) {
        x += 0.5 * options.jitter * spacing * uniform(rng);
        y += 0.5 * options.jitter * spacing * uniform(rng);
      }
      index[j * m + i] = static_cast<int>(points.size());
      points.emplace_back(x, y, FaceHeight(x, y));
    }
  }
  std::vector<Eigen::Vector3i> tris;
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < m; ++i) {
      const int a = index[j * m + i], b = index[j * m + i + 1], c = index[(j + 1) * m + i + 1],
                d = index[(j + 1) * m + i];
      if (a < 0 || b < 0 || c < 0 || d < 0) continue;  // keep whole cells only
      if ((i + j) % 2 == 0) {
        tris.emplace_back(a, b, c);
        tris.emplace_back(a, c, d);
      } else {
        tris.emplace_back(a, b, d);
        tris.emplace_back(b, c, d);
      }
    }
  }
  // Drop vertices that no whole cell uses (corners of the ellipse's staircase).
  std::vector<int> used(points.size(), -1);
  int kept = 0;
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) {
      if (used[t[k]] < 0) used[t[k]] = kept++;
    }
  }
  PositionsD positions(kept, 3);
  for (size_t v = 0; v < points.size(); ++v) {
    if (used[v] >= 0) positions.row(used[v]) = points[v].transpose();
  }
  Triangles triangles(tris.size(), 3);
  for (size_t f = 0; f < tris.size(); ++f) {
    for (int k = 0; k < 3; ++k) triangles(f, k) = used[tris[f][k]];
  }

  FaceLikeSurface face;
  face.surface.name = "face-like";
  face.surface.mesh = MakeMesh(positions, triangles);
  ResizeTruth(&face.surface.truth, kept);
  const double h = 1e-3;
  for (int v = 0; v < kept; ++v) {
    const double x = positions(v, 0), y = positions(v, 1);
    const double f0 = FaceHeight(x, y);
    const double fx = (FaceHeight(x + h, y) - FaceHeight(x - h, y)) / (2 * h);
    const double fy = (FaceHeight(x, y + h) - FaceHeight(x, y - h)) / (2 * h);
    const double fxx = (FaceHeight(x + h, y) - 2 * f0 + FaceHeight(x - h, y)) / (h * h);
    const double fyy = (FaceHeight(x, y + h) - 2 * f0 + FaceHeight(x, y - h)) / (h * h);
    const double fxy = (FaceHeight(x + h, y + h) - FaceHeight(x + h, y - h) -
                        FaceHeight(x - h, y + h) + FaceHeight(x - h, y - h)) /
                       (4 * h * h);
    double k1, k2, H, K;
    GraphCurvature(fx, fy, fxx, fxy, fyy, &k1, &k2, &H, &K);
    face.surface.truth.k1[v] = k1;
    face.surface.truth.k2[v] = k2;
    face.surface.truth.H[v] = H;
    face.surface.truth.K[v] = K;
  }
  auto nearest = [&](double x, double y) {
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (int v = 0; v < kept; ++v) {
      const double d = std::hypot(positions(v, 0) - x, positions(v, 1) - y);
      if (d < best_d) {
        best_d = d;
        best = v;
      }
    }
    return best;
  };
  // Viewer's x: the face's left eye is at positive x when the face looks at +z.
  face.endocanthion_left = nearest(16.0, 29.0);
  face.endocanthion_right = nearest(-16.0, 29.0);
  face.pronasale = nearest(0.0, -8.0);
  Finish(&face.surface, options);
  return face;
}

namespace {

// Activation of expression `k` of `count` at time t in [0, 1): each in turn over the first
// half, then all together in the second half.
double Activation(int k, int count, double t) {
  if (t < 0.5) {
    const double start = 0.5 * k / count, end = 0.5 * (k + 1) / count;
    if (t < start || t >= end) return 0.0;
    const double s = std::sin(kPi * (t - start) / (end - start));
    return s * s;
  }
  const double s = std::sin(kPi * (t - 0.5) / 0.5 * (1.0 + 0.25 * k));
  return s * s;
}

}  // namespace

FaceLikeSequence MakeFaceLikeSequence(int approx_vertices, int frames,
                                      const SurfaceOptions& options) {
  if (frames < 1) throw InvalidInput("a sequence needs at least one frame");
  FaceLikeSurface face = MakeFaceLikeSurface(approx_vertices, options);
  FaceLikeSequence out;
  out.endocanthion_left = face.endocanthion_left;
  out.endocanthion_right = face.endocanthion_right;
  out.pronasale = face.pronasale;
  const PositionsD rest = MeshPositions(face.surface.mesh);
  auto nearest = [&](double x, double y) {
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (Eigen::Index v = 0; v < rest.rows(); ++v) {
      const double d = std::hypot(rest(v, 0) - x, rest(v, 1) - y);
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(v);
      }
    }
    return best;
  };
  out.cheilion_left = nearest(20.0, -38.5);
  out.cheilion_right = nearest(-20.0, -38.5);
  out.sequence = MeshSequence(face.surface.mesh);
  out.sequence.Clear();
  PositionsF frame(rest.rows(), 3);
  for (int f = 0; f < frames; ++f) {
    const double t = frames > 1 ? static_cast<double>(f) / frames : 0.0;
    const double jaw = Activation(0, 4, t), smile = Activation(1, 4, t),
                 brows = Activation(2, 4, t), fold = Activation(3, 4, t);
    for (Eigen::Index v = 0; v < rest.rows(); ++v) {
      const double x = rest(v, 0), y = rest(v, 1);
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      // Jaw drop: the chin and lower lip move down and back, fading above the mouth line.
      const double lower = Smoothstep(-36.0, -50.0, y) * std::exp(-std::pow(x / 45.0, 2));
      d += jaw * lower * Eigen::Vector3d(0.0, -12.0, -4.0);
      // Smile: mouth corners move out and up.
      for (const double side : {-1.0, 1.0}) {
        const double w = Gauss2(x, y, side * 20, -38.5, 11, 9);
        d += smile * w * Eigen::Vector3d(side * 4.0, 3.0, -1.0);
        // Brow raise.
        d += brows * Gauss2(x, y, side * 31, 46, 14, 9) * Eigen::Vector3d(0.0, 5.0, 0.5);
        // Nasolabial fold: a crease from the nose wing to the mouth corner that deepens and
        // moves outward with the smile.
        const Eigen::Vector2d a(side * 13.0, -16.0), b(side * 24.0, -40.0);
        const Eigen::Vector2d p(x, y);
        const double s = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
        const double across = (p - (a + s * (b - a))).norm();
        const double shift = 2.0 * (smile + fold);  // the crease line moves outward
        const double centre = across - shift;
        d.z() -= (1.0 * fold + 0.5 * smile) * std::exp(-0.5 * std::pow(centre / 2.5, 2)) *
                 std::sin(kPi * s);
      }
      frame.row(v) = (rest.row(v).transpose() + d).cast<float>().transpose();
    }
    out.sequence.AddFrame(frame);
  }
  return out;
}

}  // namespace facecap
