// The expression fields of the synthetic rig (synth/expressions.h): the catalogue, exactness at
// rest, locality, mirror symmetry, the magnitudes of real faces, the stable inner eye corners,
// wrinkles that curvature sees, plausible (unfolded) deformations, the composition order, and the
// two built-in performances, keyframes and YAML timelines.
#include "synth/expressions.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "core/curvature.h"
#include "core/error.h"
#include "core/geometry.h"

namespace facecap {
namespace {

// The canonical face and its ~50 k refinement, loaded once per process.
const CanonicalFace& Canonical() {
  static const CanonicalFace face = LoadCanonicalFace();
  return face;
}
const RefinedFace& Refined50k() {
  static const RefinedFace face = RefineFace(Canonical(), 50000);
  return face;
}
const ExpressionModel& Model50k() {
  static const ExpressionModel model(Refined50k());
  return model;
}

std::vector<double> Weights(const std::map<std::string, double>& named) {
  std::vector<double> weights(ExpressionNames().size(), 0.0);
  for (const auto& [name, w] : named) weights[ExpressionIndex(name)] = w;
  return weights;
}

Eigen::Vector3d Row(const PositionsF& p, int v) { return p.row(v).cast<double>().transpose(); }
Eigen::Vector3d Row(const PositionsD& p, int v) { return p.row(v).transpose(); }

// How far a canonical landmark moves with one field at weight 1.
double LandmarkMotion(const ExpressionModel& model, const std::string& field, int canonical_id) {
  const int v = model.CanonicalVertex(canonical_id);
  return (Row(model.PoseField(field), v) - Row(model.rest_positions_mm(), v)).norm();
}

// Share of triangles whose normal keeps a positive dot product with its rest normal.
double ShareOfUnflippedTriangles(const Triangles& triangles, const PositionsD& rest,
                                 const PositionsF& posed) {
  int kept = 0;
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d a = Row(rest, triangles(f, 0)), b = Row(rest, triangles(f, 1)),
                          c = Row(rest, triangles(f, 2));
    const Eigen::Vector3d a2 = Row(posed, triangles(f, 0)), b2 = Row(posed, triangles(f, 1)),
                          c2 = Row(posed, triangles(f, 2));
    kept += (b - a).cross(c - a).dot((b2 - a2).cross(c2 - a2)) > 0;
  }
  return double(kept) / triangles.rows();
}

double Variance(const std::vector<double>& values) {
  double mean = 0.0;
  for (double v : values) mean += v;
  mean /= values.size();
  double sum = 0.0;
  for (double v : values) sum += (v - mean) * (v - mean);
  return sum / values.size();
}

TEST(ExpressionCatalogueTest, HasMoreThanThirtyUniquelyNamedFieldsWithLeftRightPairs) {
  const auto& names = ExpressionNames();
  EXPECT_GE(names.size(), 30u);
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  int pairs = 0;
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(ExpressionIndex(names[i]), static_cast<int>(i));
    const auto left = names[i].rfind("_left");
    if (left != std::string::npos && left + 5 == names[i].size()) {
      ASSERT_LT(i + 1, names.size());
      EXPECT_EQ(names[i + 1], names[i].substr(0, left) + "_right");
      ++pairs;
    }
  }
  EXPECT_GE(pairs, 15);
  for (const char* unit : {"inner_brow_raiser_left",
                           "outer_brow_raiser_right",
                           "brow_lowerer_left",
                           "upper_lid_raiser_left",
                           "lid_tightener_left",
                           "eye_closure_right",
                           "cheek_raiser_left",
                           "nose_wrinkler_left",
                           "upper_lip_raiser_left",
                           "nasolabial_deepener_left",
                           "lip_corner_puller_left",
                           "dimpler_left",
                           "lip_corner_depressor_left",
                           "lower_lip_depressor_left",
                           "chin_raiser",
                           "lip_pucker",
                           "lip_stretcher_left",
                           "lip_funneler",
                           "lip_tightener",
                           "lip_pressor",
                           "lips_part",
                           "jaw_drop",
                           "mouth_stretch",
                           "cheek_puff_left",
                           "jaw_sideways_left",
                           "jaw_sideways_right"}) {
    EXPECT_NO_THROW(ExpressionIndex(unit)) << unit;
  }
  try {
    ExpressionIndex("smirk_left");
    ADD_FAILURE() << "an unknown field was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("smirk_left"), std::string::npos) << e.what();
  }
}

TEST(ExpressionCatalogueTest, CanonicalMirrorMatchesTheCanonicalMesh) {
  const Mesh& mesh = Canonical().mesh;
  for (int i = 0; i < kCanonicalVertexCount; ++i) {
    const int j = CanonicalMirror(i);
    EXPECT_EQ(CanonicalMirror(j), i);
    const Eigen::Vector3d p = mesh.point(Mesh::VertexHandle(i));
    const Eigen::Vector3d q = mesh.point(Mesh::VertexHandle(j));
    EXPECT_LT((Eigen::Vector3d(-p.x(), p.y(), p.z()) - q).norm(), 0.02) << i << " -> " << j;
  }
  EXPECT_EQ(CanonicalMirror(133), 362);
  EXPECT_EQ(CanonicalMirror(61), 291);
  EXPECT_THROW(CanonicalMirror(468), InvalidInput);
  EXPECT_THROW(CanonicalMirror(-1), InvalidInput);
}

TEST(ExpressionModelTest, ZeroWeightsGiveTheRestFaceExactlyAndFieldsLeaveOthersExactly) {
  const ExpressionModel& model = Model50k();
  ASSERT_EQ(model.num_fields(), static_cast<int>(ExpressionNames().size()));
  const PositionsF rest = model.rest_positions_mm().cast<float>();
  EXPECT_TRUE(model.Pose(std::vector<double>(model.num_fields(), 0.0)) == rest);
  for (const ExpressionField& field : model.fields()) {
    EXPECT_TRUE(model.PoseField(field.name, 0.0) == rest) << field.name;
  }
  // A field moves nothing outside its own support (and the jaw's, for jaw fields).
  std::vector<char> supported(model.num_vertices(), 0);
  const ExpressionField& corner = model.field("lip_corner_puller_left");
  for (int v : corner.vertices) supported[v] = 1;
  const PositionsF posed = model.PoseField(corner.name);
  int moved_outside = 0;
  for (int v = 0; v < model.num_vertices(); ++v) {
    if (!supported[v]) moved_outside += posed.row(v) != rest.row(v);
  }
  EXPECT_EQ(moved_outside, 0);
}

TEST(ExpressionModelTest, FieldsAreLocalized) {
  const ExpressionModel& model = Model50k();
  const PositionsD& rest = model.rest_positions_mm();
  const Eigen::VectorXd areas = VertexAreas(MeshTriangles(model.rest_mesh()), rest);
  const double total_area = areas.sum();
  for (const ExpressionField& field : model.fields()) {
    const PositionsF posed = model.PoseField(field.name);
    double moved_area = 0.0, farthest_from_anchor = 0.0, farthest_across = -1e9, highest = -1e9;
    const double side = field.side == FaceSide::kLeft    ? 1.0
                        : field.side == FaceSide::kRight ? -1.0
                                                         : 0.0;
    for (int v = 0; v < model.num_vertices(); ++v) {
      const Eigen::Vector3d p = Row(rest, v);
      const double moved = (Row(posed, v) - p).norm();
      if (field.region == "jaw" && moved > 0.5) highest = std::max(highest, p.y());
      if (moved <= 0.01) continue;
      moved_area += areas[v];
      double nearest = 1e9;
      for (int id : field.anchors) {
        nearest = std::min(nearest, (p - Row(rest, model.CanonicalVertex(id))).norm());
      }
      farthest_from_anchor = std::max(farthest_from_anchor, nearest);
      if (side != 0.0) farthest_across = std::max(farthest_across, -side * p.x());
    }
    EXPECT_GT(moved_area, 0.0) << field.name;
    if (field.region == "jaw") {
      // The jaw moves the lower face; the upper face (above eye level) by less than 0.5 mm.
      EXPECT_LT(moved_area / total_area, 0.65) << field.name;
      EXPECT_LT(highest, 5.0) << field.name;
      continue;
    }
    EXPECT_LT(moved_area / total_area, 0.15) << field.name;
    EXPECT_LT(farthest_from_anchor, 60.0) << field.name;
    // A one-sided field reaches at most 15 mm across the mid-line.
    if (side != 0.0) {
      EXPECT_LT(farthest_across, 15.0) << field.name;
    }
  }
}

// On the canonical mesh (exactly symmetric, mirror map known) and on a relief-free refinement
// (symmetric up to rounding; mirror vertices found by position), left and right fields are
// mirror images and centre fields are symmetric.
void ExpectMirrorImages(const ExpressionModel& model, const std::vector<int>& mirror,
                        double tolerance_mm) {
  const PositionsD& rest = model.rest_positions_mm();
  const auto& names = ExpressionNames();
  for (size_t f = 0; f < names.size(); ++f) {
    const ExpressionField& field = model.fields()[f];
    if (field.side == FaceSide::kRight) continue;
    const std::string twin = field.side == FaceSide::kLeft
                                 ? field.name.substr(0, field.name.size() - 5) + "_right"
                                 : field.name;
    const PositionsF a = model.PoseField(field.name), b = model.PoseField(twin);
    double worst = 0.0;
    for (int v = 0; v < model.num_vertices(); ++v) {
      const int w = mirror[v];
      if (w < 0) continue;
      Eigen::Vector3d da = Row(a, v) - Row(rest, v);
      da.x() = -da.x();
      worst = std::max(worst, (da - (Row(b, w) - Row(rest, w))).norm());
    }
    EXPECT_LT(worst, tolerance_mm) << field.name << " vs " << twin;
  }
}

TEST(ExpressionModelTest, LeftAndRightFieldsAreMirrorImagesOnTheCanonicalMesh) {
  std::vector<int> identity(kCanonicalVertexCount), mirror(kCanonicalVertexCount);
  for (int i = 0; i < kCanonicalVertexCount; ++i) {
    identity[i] = i;
    mirror[i] = CanonicalMirror(i);
  }
  const ExpressionModel model(Canonical().mesh, identity);
  ExpectMirrorImages(model, mirror, 2e-3);
}

TEST(ExpressionModelTest, LeftAndRightFieldsAreMirrorImagesOnARefinedMesh) {
  const RefinedFace smooth = RefineFace(Canonical(), 12000, 1, 0.0, 0.0);
  const ExpressionModel model(smooth);
  const PositionsD& p = model.rest_positions_mm();
  // Mirror vertices by position: sort by (y, z, |x|) and pair equal positions.
  std::map<std::tuple<long, long, long>, std::vector<int>> buckets;
  auto key = [](double x, double y, double z) {
    return std::make_tuple(std::lround(x * 1e3), std::lround(y * 1e3), std::lround(z * 1e3));
  };
  for (int v = 0; v < model.num_vertices(); ++v)
    buckets[key(p(v, 0), p(v, 1), p(v, 2))].push_back(v);
  std::vector<int> mirror(model.num_vertices(), -1);
  int found = 0;
  for (int v = 0; v < model.num_vertices(); ++v) {
    for (int dx = -1; dx <= 1 && mirror[v] < 0; ++dx) {
      for (int dy = -1; dy <= 1 && mirror[v] < 0; ++dy) {
        for (int dz = -1; dz <= 1 && mirror[v] < 0; ++dz) {
          auto k = key(-p(v, 0), p(v, 1), p(v, 2));
          std::get<0>(k) += dx;
          std::get<1>(k) += dy;
          std::get<2>(k) += dz;
          const auto it = buckets.find(k);
          if (it != buckets.end()) mirror[v] = it->second.front();
        }
      }
    }
    found += mirror[v] >= 0;
  }
  ASSERT_GT(found, 0.999 * model.num_vertices()) << "the refinement is not mirror symmetric";
  ExpectMirrorImages(model, mirror, 5e-3);
}

TEST(ExpressionModelTest, MagnitudesAreThoseOfRealFaces) {
  const ExpressionModel& model = Model50k();
  const double chin = LandmarkMotion(model, "jaw_drop", 152);
  EXPECT_GT(chin, 20.0);
  EXPECT_LT(chin, 30.0);
  for (const auto& [field, id] : std::vector<std::pair<std::string, int>>{
           {"lip_corner_puller_left", 291}, {"lip_corner_puller_right", 61}}) {
    const double corner = LandmarkMotion(model, field, id);
    EXPECT_GT(corner, 6.0) << field;
    EXPECT_LT(corner, 12.0) << field;
  }
  for (const auto& [field, id] :
       std::vector<std::pair<std::string, int>>{{"inner_brow_raiser_left", 336},
                                                {"inner_brow_raiser_right", 107},
                                                {"outer_brow_raiser_left", 334},
                                                {"outer_brow_raiser_right", 105}}) {
    const double brow = LandmarkMotion(model, field, id);
    EXPECT_GT(brow, 5.0) << field;
    EXPECT_LT(brow, 10.0) << field;
  }
  // The brow lowerer moves the inner brow down, the lip corner depressor the corner down.
  const int inner_brow = model.CanonicalVertex(336), corner = model.CanonicalVertex(291);
  EXPECT_LT(Row(model.PoseField("brow_lowerer_left"), inner_brow).y() -
                model.rest_positions_mm()(inner_brow, 1),
            -3.0);
  EXPECT_LT(Row(model.PoseField("lip_corner_depressor_left"), corner).y() -
                model.rest_positions_mm()(corner, 1),
            -3.0);
  // Lips part: the inner contours move apart by 4-7 mm; the jaw opens them by ~20 mm.
  auto lip_gap = [&](const PositionsF& p) {
    return (Row(p, model.CanonicalVertex(13)) - Row(p, model.CanonicalVertex(14))).norm();
  };
  const double rest_gap = lip_gap(model.rest_positions_mm().cast<float>());
  EXPECT_GT(lip_gap(model.PoseField("lips_part")) - rest_gap, 4.0);
  EXPECT_LT(lip_gap(model.PoseField("lips_part")) - rest_gap, 7.0);
  EXPECT_GT(lip_gap(model.PoseField("jaw_drop")) - rest_gap, 15.0);
  // The eye closes to under a fifth of its opening; the cheek puffs out by ~5 mm.
  auto eye_gap = [&](const PositionsF& p) {
    return p(model.CanonicalVertex(386), 1) - p(model.CanonicalVertex(374), 1);
  };
  EXPECT_LT(eye_gap(model.PoseField("eye_closure_left")),
            0.2 * eye_gap(model.rest_positions_mm().cast<float>()));
  EXPECT_GT(model.field("cheek_puff_left").max_displacement_mm, 4.0);
  // Every field moves something by a visible amount.
  for (const ExpressionField& field : model.fields()) {
    EXPECT_GT(field.max_displacement_mm, 0.9) << field.name;
  }
}

TEST(ExpressionModelTest, InnerEyeCornersAreStable) {
  const ExpressionModel& model = Model50k();
  for (const ExpressionField& field : model.fields()) {
    const double limit = field.region == "eye" ? 2.0 : 1.0;
    for (int id : {133, 362}) {
      EXPECT_LT(LandmarkMotion(model, field.name, id), limit) << field.name << " moves " << id;
    }
  }
}

TEST(ExpressionModelTest, WrinklesRaiseCurvatureVarianceWhereTheyForm) {
  const RefinedFace& face = Refined50k();
  ExpressionOptions no_wrinkles;
  no_wrinkles.wrinkle_scale = 0.0;
  const ExpressionModel& model = Model50k();
  const ExpressionModel smooth_model(face, no_wrinkles);
  const PositionsD& rest = model.rest_positions_mm();
  CurvatureNeighbourhoods neighbourhoods;
  const VertexCurvatures at_rest =
      EstimateCurvature(model.rest_mesh(), 1.0, CurvatureOptions(), &neighbourhoods);
  const Triangles triangles = MeshTriangles(model.rest_mesh());
  auto curvature = [&](const PositionsF& posed) {
    return EstimateCurvature(triangles, neighbourhoods, posed.cast<double>(), CurvatureOptions());
  };
  auto variance_where = [&](const VertexCurvatures& k, auto inside) {
    std::vector<double> values;
    for (int v = 0; v < model.num_vertices(); ++v) {
      if (inside(Row(rest, v))) values.push_back(k.H[v]);
    }
    return Variance(values);
  };

  // Forehead lines with the brow raisers.
  const auto brows = Weights({{"inner_brow_raiser_left", 1},
                              {"inner_brow_raiser_right", 1},
                              {"outer_brow_raiser_left", 1},
                              {"outer_brow_raiser_right", 1}});
  auto forehead = [](const Eigen::Vector3d& p) {
    return p.y() > 30 && p.y() < 50 && std::abs(p.x()) < 35;
  };
  const double forehead_rest = variance_where(at_rest, forehead);
  const double forehead_lines = variance_where(curvature(model.Pose(brows)), forehead);
  const double forehead_smooth = variance_where(curvature(smooth_model.Pose(brows)), forehead);
  EXPECT_GT(forehead_lines, 5.0 * forehead_rest);
  EXPECT_GT(forehead_lines, 5.0 * forehead_smooth);

  // Crow's feet with the cheek raiser, beside the outer eye corner.
  const Eigen::Vector3d corner = Row(rest, model.CanonicalVertex(263));
  auto beside_eye = [&](const Eigen::Vector3d& p) {
    return p.x() > corner.x() + 3 && (p - corner).norm() < 15;
  };
  const auto cheek = Weights({{"cheek_raiser_left", 1}});
  EXPECT_GT(variance_where(curvature(model.Pose(cheek)), beside_eye),
            3.0 * variance_where(curvature(smooth_model.Pose(cheek)), beside_eye));

  // The nasolabial fold deepens with the smile: the most concave mean curvature there drops.
  auto fold_min = [&](const VertexCurvatures& k) {
    float lowest = 0.0f;
    for (int v = 0; v < model.num_vertices(); ++v) {
      const Eigen::Vector3d p = Row(rest, v);
      if (p.x() > 20 && p.x() < 40 && p.y() > -65 && p.y() < -42) lowest = std::min(lowest, k.H[v]);
    }
    return lowest;
  };
  const auto smile = Weights({{"lip_corner_puller_left", 1}});
  EXPECT_LT(fold_min(curvature(model.Pose(smile))),
            1.5 * fold_min(curvature(smooth_model.Pose(smile))));
}

TEST(ExpressionModelTest, DeformationsKeepTrianglesOriented) {
  const ExpressionModel& model = Model50k();
  const Triangles triangles = MeshTriangles(model.rest_mesh());
  const PositionsD& rest = model.rest_positions_mm();
  EXPECT_GT(ShareOfUnflippedTriangles(triangles, rest, model.PoseField("jaw_drop")), 0.99);
  EXPECT_GT(ShareOfUnflippedTriangles(triangles, rest,
                                      model.Pose(Weights({{"jaw_drop", 1}, {"mouth_stretch", 1}}))),
            0.99);
  for (const ExpressionField& field : model.fields()) {
    EXPECT_GT(ShareOfUnflippedTriangles(triangles, rest, model.PoseField(field.name)), 0.999)
        << field.name;
  }
  // Lids that close and squeeze at once, lips pressed and sucked in: the saturations hold.
  EXPECT_GT(ShareOfUnflippedTriangles(triangles, rest,
                                      model.Pose(Weights({{"eye_closure_left", 1},
                                                          {"lid_tightener_left", 1},
                                                          {"cheek_raiser_left", 1},
                                                          {"lip_pressor", 1},
                                                          {"lip_suck", 1},
                                                          {"lip_tightener", 1}}))),
            0.999);
  const Timeline rom = RangeOfMotionTimeline(RangeOfMotionPoses().size());
  for (int f = 0; f < rom.num_frames(); ++f) {
    EXPECT_GT(ShareOfUnflippedTriangles(triangles, rest, model.Pose(rom.weights[f])), 0.999)
        << RangeOfMotionPoses()[f].name;
  }
}

TEST(ExpressionModelTest, EyelidsNeverCross) {
  const ExpressionModel& model = Model50k();
  const int upper = model.CanonicalVertex(386), lower = model.CanonicalVertex(374);
  const PositionsF squeeze = model.Pose(
      Weights({{"eye_closure_left", 1}, {"lid_tightener_left", 1}, {"cheek_raiser_left", 1}}));
  const double rest_gap = model.rest_positions_mm()(upper, 1) - model.rest_positions_mm()(lower, 1);
  const double gap = squeeze(upper, 1) - squeeze(lower, 1);
  EXPECT_GT(gap, 0.05 * rest_gap);
  EXPECT_LT(gap, 0.25 * rest_gap);
}

TEST(ExpressionModelTest, CompositionFollowsTheDocumentedOrder) {
  const ExpressionModel& model = Model50k();
  const PositionsD& rest = model.rest_positions_mm();
  // Linear fields add: their displacements sum (up to float rounding).
  const auto both = Weights({{"dimpler_left", 0.7}, {"nose_wrinkler_right", 0.4}});
  const PositionsF a = model.Pose(Weights({{"dimpler_left", 0.7}}));
  const PositionsF b = model.Pose(Weights({{"nose_wrinkler_right", 0.4}}));
  const PositionsF ab = model.Pose(both);
  double worst = 0.0;
  for (int v = 0; v < model.num_vertices(); ++v) {
    const Eigen::Vector3d expected = Row(a, v) + Row(b, v) - Row(rest, v);
    worst = std::max(worst, (Row(ab, v) - expected).norm());
  }
  EXPECT_LT(worst, 1e-4);

  // Displacement scales with w, wrinkles with w^2.
  const ExpressionField& fold = model.field("nasolabial_deepener_left");
  const PositionsF half = model.PoseField(fold.name, 0.5);
  worst = 0.0;
  for (size_t i = 0; i < fold.vertices.size(); ++i) {
    const int v = fold.vertices[i];
    const Eigen::Vector3d expected = 0.5 * fold.displacement_mm.row(i).cast<double>().transpose() +
                                     0.25 * fold.wrinkle_mm[i] * Row(model.rest_normals(), v);
    worst = std::max(worst, (Row(half, v) - Row(rest, v) - expected).norm());
  }
  EXPECT_LT(worst, 1e-4);

  // The jaw carries what the other fields did to the chin: rotate (rest + chin raiser) about the
  // hinge, then add the condyles' glide.
  const int chin = model.CanonicalVertex(200);
  const auto it = std::lower_bound(model.jaw_vertices().begin(), model.jaw_vertices().end(), chin);
  ASSERT_TRUE(it != model.jaw_vertices().end() && *it == chin);
  const double s = model.jaw_weight()[it - model.jaw_vertices().begin()];
  EXPECT_FLOAT_EQ(s, 1.0f);
  const auto weights = Weights({{"jaw_drop", 0.8}, {"chin_raiser", 1.0}});
  const JawPose jaw = model.JawPoseOf(weights);
  EXPECT_NEAR(jaw.pitch_deg, 0.8 * model.field("jaw_drop").jaw_pitch_deg, 1e-12);
  const Eigen::Vector3d raised = Row(model.PoseField("chin_raiser"), chin);
  const Eigen::Vector3d hinge(0.0, model.options().hinge_y_mm, model.options().hinge_z_mm);
  const double angle = jaw.pitch_deg * M_PI / 180.0;
  const Eigen::Vector3d q = raised - hinge;
  const Eigen::Vector3d rotated(q.x(), q.y() * std::cos(angle) - q.z() * std::sin(angle),
                                q.y() * std::sin(angle) + q.z() * std::cos(angle));
  const double glide = jaw.pitch_deg / 20.0;
  const Eigen::Vector3d expected = hinge + rotated + glide * glide * Eigen::Vector3d(0, -1, 2.5);
  EXPECT_LT((Row(model.Pose(weights), chin) - expected).norm(), 1e-3);
}

TEST(ExpressionModelTest, WorksOnTheCanonicalMeshAndChecksItsInput) {
  std::vector<int> identity(kCanonicalVertexCount);
  for (int i = 0; i < kCanonicalVertexCount; ++i) identity[i] = i;
  const ExpressionModel model(Canonical().mesh, identity);
  EXPECT_EQ(model.num_vertices(), kCanonicalVertexCount);
  EXPECT_GT(LandmarkMotion(model, "jaw_drop", 152), 20.0);
  EXPECT_GT(LandmarkMotion(model, "lip_corner_puller_left", 291), 6.0);

  EXPECT_THROW(ExpressionModel(Canonical().mesh, std::vector<int>(10, 0)), InvalidInput);
  std::vector<int> outside = identity;
  outside[5] = 1000;
  EXPECT_THROW(ExpressionModel(Canonical().mesh, outside), InvalidInput);
  EXPECT_THROW(ExpressionModel(Canonical().mesh, identity, Eigen::VectorXd::Zero(3)), InvalidInput);
  ExpressionOptions options;
  options.motion_scale = -1.0;
  try {
    options.Check();
    ADD_FAILURE() << "a negative motion scale was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("motion_scale"), std::string::npos) << e.what();
  }
  options = ExpressionOptions();
  options.hinge_z_mm = 10.0;
  EXPECT_THROW(options.Check(), InvalidInput);

  std::vector<double> weights(model.num_fields(), 0.0);
  weights[ExpressionIndex("lips_part")] = 1.5;
  try {
    model.Pose(weights);
    ADD_FAILURE() << "a weight of 1.5 was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("lips_part"), std::string::npos) << e.what();
  }
  EXPECT_THROW(model.Pose(std::vector<double>(3, 0.0)), InvalidInput);
  EXPECT_THROW(model.field("no_such_field"), InvalidInput);
  EXPECT_THROW(model.CanonicalVertex(468), InvalidInput);
}

TEST(ExpressionModelTest, ScalesMotionAndWrinkles) {
  const RefinedFace face = RefineFace(Canonical(), 3000, 1, 0.0, 0.0);
  ExpressionOptions half;
  half.motion_scale = 0.5;
  const ExpressionModel full_model(face), half_model(face, half);
  EXPECT_NEAR(LandmarkMotion(half_model, "lip_corner_puller_left", 291),
              0.5 * LandmarkMotion(full_model, "lip_corner_puller_left", 291), 1e-3);
  EXPECT_NEAR(half_model.field("jaw_drop").jaw_pitch_deg,
              0.5 * full_model.field("jaw_drop").jaw_pitch_deg, 1e-12);
  ExpressionOptions flat;
  flat.wrinkle_scale = 0.0;
  const ExpressionModel flat_model(face, flat);
  for (const ExpressionField& field : flat_model.fields()) {
    EXPECT_EQ(field.wrinkle_mm.size(), 0) << field.name;
  }
}

// Active fields (weight > 0.1) of each frame.
std::vector<std::set<int>> ActiveSets(const Timeline& timeline) {
  std::vector<std::set<int>> sets;
  for (const auto& row : timeline.weights) {
    std::set<int> active;
    for (size_t i = 0; i < row.size(); ++i) {
      if (row[i] > 0.1) active.insert(static_cast<int>(i));
    }
    sets.push_back(active);
  }
  return sets;
}

TEST(TimelineTest, RangeOfMotionShowsEveryFieldAloneThenCombinations) {
  const int frames = 3 * static_cast<int>(RangeOfMotionPoses().size());
  const Timeline rom = RangeOfMotionTimeline(frames);
  EXPECT_NO_THROW(CheckTimeline(rom));
  EXPECT_EQ(rom.performance, "range_of_motion");
  ASSERT_EQ(rom.num_frames(), frames);
  const auto active = ActiveSets(rom);
  for (size_t f = 0; f < ExpressionNames().size(); ++f) {
    bool alone_at_peak = false;
    for (int i = 0; i < frames; ++i) {
      alone_at_peak = alone_at_peak || (rom.weights[i][f] > 0.99 && active[i].size() == 1);
    }
    EXPECT_TRUE(alone_at_peak) << ExpressionNames()[f];
  }
  // Combinations: frames with several fields, among them smile + jaw.
  int combined = 0;
  bool smile_and_jaw = false;
  for (int i = 0; i < frames; ++i) {
    combined += active[i].size() >= 2;
    smile_and_jaw = smile_and_jaw || (active[i].count(ExpressionIndex("lip_corner_puller_left")) &&
                                      active[i].count(ExpressionIndex("jaw_drop")));
  }
  EXPECT_GE(combined, 12);
  EXPECT_TRUE(smile_and_jaw);
  // It starts from and returns to neutral between poses.
  EXPECT_LT(*std::max_element(rom.weights.front().begin(), rom.weights.front().end()), 0.9);
  EXPECT_THROW(RangeOfMotionTimeline(10), InvalidInput);
}

TEST(TimelineTest, TheCompactRangeOfMotionMovesNearlyEveryFieldAtAFacesPace) {
  const std::vector<std::string>& compact = CompactRangeOfMotionPoses();
  ASSERT_EQ(compact.size(), 16u);
  const Timeline rom = RangeOfMotionTimeline(10 * static_cast<int>(compact.size()), compact);
  EXPECT_NO_THROW(CheckTimeline(rom));
  // Every two-sided field moves (the one-sided ones: the smirk, the wink and jaw_sideways have
  // one side each), and the mouth and jaw motions no combination holds are there alone.
  std::vector<double> peak(ExpressionNames().size(), 0.0);
  for (const auto& row : rom.weights) {
    for (size_t f = 0; f < row.size(); ++f) peak[f] = std::max(peak[f], row[f]);
  }
  int moving = 0;
  for (double p : peak) moving += p > 0.3;
  EXPECT_GE(moving, static_cast<int>(ExpressionNames().size()) - 8);
  for (const char* field : {"lip_funneler", "lip_suck", "jaw_thrust", "jaw_sideways_right",
                            "jaw_drop", "mouth_stretch", "eye_closure_left", "cheek_puff_left"}) {
    EXPECT_GT(peak[ExpressionIndex(field)], 0.7) << field;
  }
  // At 10 frames a pose no weight changes by more than sin(pi / 11) ~ 0.28 from frame to frame
  // (a full jaw drop then moves the chin by about 7 mm a frame, 210 mm/s at 30 fps).
  double step = 0.0;
  for (int i = 1; i < rom.num_frames(); ++i) {
    for (size_t f = 0; f < peak.size(); ++f) {
      step = std::max(step, std::abs(rom.weights[i][f] - rom.weights[i - 1][f]));
    }
  }
  EXPECT_LE(step, std::sin(M_PI / 11) + 1e-9);
  // Poses by name, in the order given; an unknown name is refused naming it.
  const Timeline two = RangeOfMotionTimeline(20, {"shout", "lip_suck"});
  EXPECT_GT(two.weights[4][ExpressionIndex("mouth_stretch")], 0.5);
  EXPECT_GT(two.weights[14][ExpressionIndex("lip_suck")], 0.9);
  try {
    RangeOfMotionTimeline(20, {"shout", "yawn"});
    ADD_FAILURE() << "an unknown pose was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("'yawn'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ParseTimeline("frames: 160\nbuiltin: range_of_motion\nposes: compact\n").weights,
            rom.weights);
  EXPECT_THROW(ParseTimeline("frames: 20\nbuiltin: speech\nposes: compact\n"), InvalidInput);
}

TEST(TimelineTest, SpeechIsDeterministicSyllableRateAndUnlikeTheRangeOfMotion) {
  const int frames = 900;  // 30 s
  const Timeline speech = SpeechLikeTimeline(frames, 7);
  EXPECT_NO_THROW(CheckTimeline(speech));
  EXPECT_EQ(speech.performance, "speech");
  ASSERT_EQ(speech.num_frames(), frames);
  EXPECT_EQ(SpeechLikeTimeline(frames, 7).weights, speech.weights);
  EXPECT_NE(SpeechLikeTimeline(frames, 8).weights, speech.weights);

  // The jaw opens once per syllable: 2.5-6 openings per second, pauses included.
  const int jaw = ExpressionIndex("jaw_drop");
  int openings = 0;
  for (int f = 1; f + 1 < frames; ++f) {
    const double w = speech.weights[f][jaw];
    openings += w > 0.1 && w > speech.weights[f - 1][jaw] && w >= speech.weights[f + 1][jaw];
  }
  const double per_second = openings / (frames / speech.frames_per_second);
  EXPECT_GT(per_second, 2.5);
  EXPECT_LT(per_second, 6.0);
  // Blinks (both lids closed) every 2-5 s, and brow raises.
  const int blink = ExpressionIndex("eye_closure_left");
  int blinks = 0;
  for (int f = 1; f < frames; ++f) {
    blinks += speech.weights[f][blink] >= 0.9 && speech.weights[f - 1][blink] < 0.9;
  }
  EXPECT_GE(blinks, 5);
  EXPECT_LE(blinks, 20);
  double brows = 0.0;
  for (const auto& row : speech.weights) {
    brows = std::max(brows, row[ExpressionIndex("inner_brow_raiser_left")]);
  }
  EXPECT_GT(brows, 0.3);

  // Unlike the range of motion: most speech frames combine fields in ways the range of motion
  // never shows (and the range of motion shows fields speech never uses, like the cheek puff),
  // and the mouth is far busier.
  const Timeline rom = RangeOfMotionTimeline(frames);
  const auto rom_sets = ActiveSets(rom), speech_sets = ActiveSets(speech);
  const std::set<std::set<int>> rom_unique(rom_sets.begin(), rom_sets.end());
  int novel = 0;
  for (const auto& active : speech_sets) novel += !rom_unique.count(active);
  EXPECT_GT(novel, frames / 2);
  double puff = 0.0, rom_lips = 0.0, speech_lips = 0.0;
  for (int f = 0; f < frames; ++f) {
    puff = std::max(puff, speech.weights[f][ExpressionIndex("cheek_puff_left")]);
    rom_lips += rom.weights[f][ExpressionIndex("lips_part")];
    speech_lips += speech.weights[f][ExpressionIndex("lips_part")];
  }
  EXPECT_EQ(puff, 0.0);
  EXPECT_GT(speech_lips, 3.0 * rom_lips);
  EXPECT_THROW(SpeechLikeTimeline(0, 1), InvalidInput);
}

TEST(TimelineTest, KeyframesInterpolateLinearlyAndRefuseUnknownFields) {
  const Timeline t = KeyframeTimeline(
      {{10, "jaw_drop", 0.0}, {20, "jaw_drop", 1.0}, {5, "lips_part", 0.4}}, 30, "take");
  ASSERT_EQ(t.num_frames(), 30);
  EXPECT_EQ(t.performance, "take");
  const int jaw = ExpressionIndex("jaw_drop"), lips = ExpressionIndex("lips_part");
  EXPECT_DOUBLE_EQ(t.weights[0][jaw], 0.0);
  EXPECT_DOUBLE_EQ(t.weights[15][jaw], 0.5);
  EXPECT_DOUBLE_EQ(t.weights[17][jaw], 0.7);
  EXPECT_DOUBLE_EQ(t.weights[29][jaw], 1.0);
  EXPECT_DOUBLE_EQ(t.weights[0][lips], 0.4);
  EXPECT_DOUBLE_EQ(t.weights[29][lips], 0.4);
  EXPECT_DOUBLE_EQ(t.weights[12][ExpressionIndex("lip_pucker")], 0.0);
  try {
    KeyframeTimeline({{0, "jaw_dorp", 1.0}}, 10);
    ADD_FAILURE() << "an unknown field was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("jaw_dorp"), std::string::npos) << e.what();
  }
  EXPECT_THROW(KeyframeTimeline({{10, "jaw_drop", 1.0}}, 10), InvalidInput);
  EXPECT_THROW(KeyframeTimeline({{1, "jaw_drop", 1.2}}, 10), InvalidInput);
  EXPECT_THROW(KeyframeTimeline({{1, "jaw_drop", 1.0}, {1, "jaw_drop", 0.5}}, 10), InvalidInput);
  EXPECT_THROW(KeyframeTimeline({}, 0), InvalidInput);
}

TEST(TimelineTest, ParsesYamlAndRefusesWhatItDoesNotKnow) {
  const Timeline keyed = ParseTimeline(R"(
performance: take_3
frames: 40
frames_per_second: 60
keyframes:
  - {frame: 0, field: lip_corner_puller_left, weight: 0}
  - {frame: 39, field: lip_corner_puller_left, weight: 1}
)");
  EXPECT_EQ(keyed.performance, "take_3");
  EXPECT_EQ(keyed.num_frames(), 40);
  EXPECT_DOUBLE_EQ(keyed.frames_per_second, 60.0);
  EXPECT_NEAR(keyed.weights[13][ExpressionIndex("lip_corner_puller_left")], 1.0 / 3.0, 1e-12);

  // A builtin with keyframes replacing one of its columns.
  const Timeline speech = ParseTimeline(R"(
frames: 90
builtin: speech
seed: 4
keyframes:
  - {frame: 0, field: cheek_puff_right, weight: 0.5}
)");
  const Timeline reference = SpeechLikeTimeline(90, 4);
  EXPECT_EQ(speech.performance, "speech");
  const int puff = ExpressionIndex("cheek_puff_right"), jaw = ExpressionIndex("jaw_drop");
  for (int f = 0; f < 90; ++f) {
    EXPECT_DOUBLE_EQ(speech.weights[f][puff], 0.5);
    EXPECT_DOUBLE_EQ(speech.weights[f][jaw], reference.weights[f][jaw]);
  }
  EXPECT_EQ(ParseTimeline("frames: 60\nbuiltin: range_of_motion\n").weights,
            RangeOfMotionTimeline(60).weights);

  auto message = [](const std::string& yaml) {
    try {
      ParseTimeline(yaml);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message("frames: 10\nspeed: 2\n").find("speed"), std::string::npos);
  EXPECT_NE(
      message("frames: 10\nkeyframes:\n  - {frame: 1, field: frown, weight: 1}\n").find("frown"),
      std::string::npos);
  EXPECT_NE(
      message("frames: 10\nkeyframes:\n  - {frame: 1, field: jaw_drop, value: 1}\n").find("value"),
      std::string::npos);
  EXPECT_NE(message("frames: 10\nbuiltin: dance\n").find("dance"), std::string::npos);
  EXPECT_NE(message("builtin: speech\n").find("frames"), std::string::npos);
  EXPECT_NE(message("frames: ten\n").find("frames"), std::string::npos);
  EXPECT_NE(message("frames: 10\nseed: 3\n").find("seed"), std::string::npos);
  EXPECT_THROW(LoadTimeline("/nonexistent/timeline.yaml"), IoError);
}

TEST(PerformTest, PosesEveryFrameOfTheTimeline) {
  const ExpressionModel& model = Model50k();
  Timeline timeline = SpeechLikeTimeline(60, 3);
  const auto start = std::chrono::steady_clock::now();
  const MeshSequence sequence = Perform(model, timeline);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // Reported, not asserted (tests never assert wall-clock times).
  RecordProperty("perform_60_frames_seconds", std::to_string(seconds));
  std::cout << "Perform: " << model.num_vertices() << " vertices, 60 frames in " << seconds
            << " s\n";
  ASSERT_EQ(sequence.num_frames(), 60);
  EXPECT_EQ(sequence.num_vertices(), model.num_vertices());
  EXPECT_FLOAT_EQ(sequence.sample_rate(), 30.0f);
  for (int f : {0, 17, 59}) {
    EXPECT_TRUE(PositionsF(sequence.Frame(f)) == model.Pose(timeline.weights[f])) << f;
  }
  EXPECT_TRUE(MeshPositions(sequence.topology()).cast<float>() == PositionsF(sequence.Frame(0)));
  timeline.weights[5].pop_back();
  EXPECT_THROW(Perform(model, timeline), InvalidInput);
  EXPECT_THROW(Perform(model, Timeline()), InvalidInput);
}

}  // namespace
}  // namespace facecap
