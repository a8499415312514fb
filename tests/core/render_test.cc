// The CPU renderer: projection and fit, coverage of a sphere's disc, Lambert shading, two-sided
// lighting, per-vertex colours, supersampling and marker visibility, on an icosphere whose image
// is known in closed form.
#include "core/render.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "core/synthetic_surfaces.h"

namespace facecap {
namespace {

constexpr double kRadius = 3.0;

class RenderTest : public ::testing::Test {
 protected:
  // The sphere is built once for the suite.
  static void SetUpTestSuite() {
    mesh_ = new Mesh(MakeIcosphere(kRadius, 5).mesh);  // 10242 vertices
  }
  static void TearDownTestSuite() {
    delete mesh_;
    mesh_ = nullptr;
  }
  void SetUp() override {
    positions_ = MeshPositions(*mesh_);
    triangles_ = MeshTriangles(*mesh_);
    options_.width = 256;
    options_.height = 200;
    options_.light_direction = Eigen::Vector3d(0, 0, 1);  // frontal
  }
  // Unshaded grey 200 on black: the coverage of a pixel is its value / 200.
  RenderOptions FlatOptions() const {
    RenderOptions options = options_;
    options.ambient = 1.0;
    options.background = {0, 0, 0};
    return options;
  }

  static Mesh* mesh_;
  PositionsD positions_;
  Triangles triangles_;
  RenderOptions options_;
};
Mesh* RenderTest::mesh_ = nullptr;

TEST_F(RenderTest, FitCentresTheMeshAndKeepsTheMargin) {
  const RenderView view = FitView(positions_, options_);
  // The smaller side (200) minus 5 % margins on each side holds the diameter.
  EXPECT_NEAR(view.pixels_per_unit * 2 * kRadius, 200 * 0.9, 0.5);
  const Eigen::Vector2d centre = ProjectToImage(view, Eigen::Vector3d::Zero());
  EXPECT_NEAR(centre.x(), 128, 1e-9);
  EXPECT_NEAR(centre.y(), 100, 1e-9);
  // +x is to the right and +y to the top for the default view from +z.
  EXPECT_GT(ProjectToImage(view, Eigen::Vector3d(1, 0, 0)).x(), 128);
  EXPECT_LT(ProjectToImage(view, Eigen::Vector3d(0, 1, 0)).y(), 100);
  EXPECT_NEAR(view.Depth(Eigen::Vector3d(0, 0, kRadius)), -kRadius, 1e-12);  // near = small

  // Looking along +x with +z up (a camera at -x): +z goes to the top, +y to the left.
  RenderOptions side = options_;
  side.view_direction = Eigen::Vector3d(1, 0, 0);
  side.up = Eigen::Vector3d(0, 0, 1);
  const RenderView side_view = FitView(positions_, side);
  EXPECT_LT(ProjectToImage(side_view, Eigen::Vector3d(0, 0, 1)).y(), 100);
  EXPECT_LT(ProjectToImage(side_view, Eigen::Vector3d(0, 1, 0)).x(), 128);
}

TEST_F(RenderTest, SphereCoversADiscOfTheExpectedRadius) {
  RenderView view;
  const Image image = RenderMesh(triangles_, positions_, {}, FlatOptions(), &view);
  double covered = 0;
  for (size_t i = 0; i < image.rgb.size(); i += 3) covered += image.rgb[i] / 200.0;
  const double r = view.pixels_per_unit * kRadius;
  EXPECT_NEAR(covered, M_PI * r * r, 0.01 * M_PI * r * r);
  // Inside and outside.
  EXPECT_EQ(image.At(128, 100), (Rgb{200, 200, 200}));
  EXPECT_EQ(image.At(128 + static_cast<int>(r) + 2, 100), (Rgb{0, 0, 0}));
  EXPECT_EQ(image.At(128, 100 - static_cast<int>(r) - 2), (Rgb{0, 0, 0}));
}

TEST_F(RenderTest, CentreIsBrighterThanTheLimbUnderAFrontalLight) {
  RenderView view;
  const Image image = RenderMesh(triangles_, positions_, {}, options_, &view);
  const double r = view.pixels_per_unit * kRadius;
  const int centre = image.At(128, 100)[0];
  const int limb = image.At(128 + static_cast<int>(0.95 * r), 100)[0];
  EXPECT_NEAR(centre, 200, 3);  // lit head-on: the full surface colour
  // Lambert: ambient + (1 - ambient) * cos(angle), cos = sqrt(1 - 0.95^2) = 0.31 at the limb.
  EXPECT_NEAR(limb, 200 * (0.25 + 0.75 * std::sqrt(1 - 0.95 * 0.95)), 12);
  EXPECT_GT(centre, limb + 60);
}

TEST_F(RenderTest, WronglyOrientedMeshLooksTheSame) {
  Triangles flipped = triangles_;
  flipped.col(1).swap(flipped.col(2));
  const Image image = RenderMesh(triangles_, positions_, {}, options_);
  const Image flipped_image = RenderMesh(flipped, positions_, {}, options_);
  ASSERT_EQ(image.rgb.size(), flipped_image.rgb.size());
  int max_difference = 0;
  for (size_t i = 0; i < image.rgb.size(); ++i) {
    max_difference = std::max(max_difference, std::abs(image.rgb[i] - flipped_image.rgb[i]));
  }
  EXPECT_LE(max_difference, 1);
}

TEST_F(RenderTest, VertexColoursShow) {
  std::vector<Rgb> colours(positions_.rows());
  for (Eigen::Index v = 0; v < positions_.rows(); ++v) {
    colours[v] = positions_(v, 0) > 0 ? Rgb{255, 0, 0} : Rgb{0, 0, 255};
  }
  RenderView view;
  const Image image = RenderMesh(triangles_, positions_, colours, options_, &view);
  const double r = view.pixels_per_unit * kRadius;
  int red_right = 0, blue_left = 0, covered_right = 0, covered_left = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const double dx = x + 0.5 - 128, dy = y + 0.5 - 100;
      if (dx * dx + dy * dy > 0.9 * r * r || std::abs(dx) < 6) continue;
      const Rgb p = image.At(x, y);
      if (dx > 0) {
        ++covered_right;
        red_right += p[0] > 40 && p[2] == 0 && p[1] == 0;
      } else {
        ++covered_left;
        blue_left += p[2] > 40 && p[0] == 0 && p[1] == 0;
      }
    }
  }
  EXPECT_EQ(red_right, covered_right);
  EXPECT_EQ(blue_left, covered_left);
  // Seen from behind, the red half is on the left.
  RenderOptions back = options_;
  back.view_direction = Eigen::Vector3d(0, 0, 1);
  const Image back_image = RenderMesh(triangles_, positions_, colours, back);
  EXPECT_GT(back_image.At(128 - static_cast<int>(r / 2), 100)[0], 100);
  EXPECT_GT(back_image.At(128 + static_cast<int>(r / 2), 100)[2], 100);
}

TEST_F(RenderTest, SupersamplingSmoothsTheSilhouette) {
  auto partial_pixels = [this](int supersample) {
    RenderOptions options = FlatOptions();
    options.supersample = supersample;
    const Image image = RenderMesh(triangles_, positions_, {}, options);
    int partial = 0;
    for (size_t i = 0; i < image.rgb.size(); i += 3) {
      partial += image.rgb[i] > 0 && image.rgb[i] < 200;
    }
    return partial;
  };
  EXPECT_EQ(partial_pixels(1), 0);
  // Roughly every pixel along the circumference (2 pi 90 = 565) is partly covered.
  EXPECT_GT(partial_pixels(4), 400);
}

TEST_F(RenderTest, MarkerIsDrawnOnTheNearSideAndHiddenOnTheFarSide) {
  const Image plain = RenderMesh(triangles_, positions_, {}, options_);
  RenderOptions options = options_;
  options.markers = {Marker{Eigen::Vector3d(0, 0, -kRadius), {0, 255, 0}, 6.0}};
  const Image far = RenderMesh(triangles_, positions_, {}, options);
  EXPECT_EQ(far.rgb, plain.rgb);

  options.markers = {Marker{Eigen::Vector3d(0, 0, kRadius), {0, 255, 0}, 6.0}};
  const Image near = RenderMesh(triangles_, positions_, {}, options);
  EXPECT_EQ(near.At(128, 100), (Rgb{0, 255, 0}));
  EXPECT_EQ(near.At(128 + 10, 100), plain.At(128 + 10, 100));  // outside the disc

  // A marker on a vertex at the side of the sphere is visible from the front too.
  Eigen::Index side = 0;
  for (Eigen::Index v = 0; v < positions_.rows(); ++v) {
    const double z = positions_(v, 2), x = positions_(v, 0);
    if (std::abs(z - 0.5 * kRadius) < std::abs(positions_(side, 2) - 0.5 * kRadius) && x > 0) {
      side = v;
    }
  }
  RenderView view;
  options.markers = {Marker{positions_.row(side).transpose(), {0, 255, 0}, 4.0}};
  const Image side_image = RenderMesh(triangles_, positions_, {}, options, &view);
  const Eigen::Vector2d p = ProjectToImage(view, positions_.row(side).transpose());
  EXPECT_EQ(side_image.At(static_cast<int>(p.x()), static_cast<int>(p.y())), (Rgb{0, 255, 0}));
}

TEST_F(RenderTest, RenderingIsDeterministicAndTheSameForAMesh) {
  std::vector<Rgb> colours(positions_.rows());
  for (Eigen::Index v = 0; v < positions_.rows(); ++v) colours[v] = CategoricalColour(v % 17);
  const Image a = RenderMesh(triangles_, positions_, colours, options_);
  const Image b = RenderMesh(triangles_, positions_, colours, options_);
  EXPECT_EQ(a.rgb, b.rgb);
  // The Mesh overload renders the same picture.
  EXPECT_EQ(RenderMesh(*mesh_, colours, options_).rgb, a.rgb);
}

TEST_F(RenderTest, InvalidInputsAreRejected) {
  EXPECT_THROW(RenderMesh(triangles_, positions_, std::vector<Rgb>(5), options_), InvalidInput);
  Triangles bad = triangles_;
  bad(3, 1) = static_cast<int>(positions_.rows());
  EXPECT_THROW(RenderMesh(bad, positions_, {}, options_), InvalidInput);
  EXPECT_THROW(RenderMesh(triangles_, PositionsD(0, 3), {}, options_), InvalidInput);
  PositionsD nan = positions_;
  nan(7, 2) = std::nan("");
  EXPECT_THROW(RenderMesh(triangles_, nan, {}, options_), InvalidInput);

  RenderOptions options = options_;
  options.supersample = 0;
  EXPECT_THROW(options.Check(), InvalidInput);
  options = options_;
  options.up = Eigen::Vector3d(0, 0, 2);  // parallel to the view direction
  EXPECT_THROW(options.Check(), InvalidInput);
  options = options_;
  options.margin = 0.5;
  EXPECT_THROW(options.Check(), InvalidInput);
  options = options_;
  options.markers = {Marker{Eigen::Vector3d::Zero(), {0, 0, 0}, 0.0}};
  EXPECT_THROW(options.Check(), InvalidInput);
  EXPECT_NO_THROW(options_.Check());
}

TEST(ColourMapTest, CategoricalColoursAreDeterministicAndWellSeparated) {
  EXPECT_EQ(CategoricalColour(5), CategoricalColour(5));
  EXPECT_EQ(CategoricalColour(-1), (Rgb{160, 160, 160}));
  // Consecutive indices differ clearly, and the first dozens are pairwise distinguishable.
  auto distance = [](const Rgb& a, const Rgb& b) {
    return std::sqrt(std::pow(a[0] - b[0], 2) + std::pow(a[1] - b[1], 2) +
                     std::pow(a[2] - b[2], 2));
  };
  for (int i = 0; i < 500; ++i) {
    EXPECT_GT(distance(CategoricalColour(i), CategoricalColour(i + 1)), 100) << i;
  }
  for (int i = 0; i < 30; ++i) {
    for (int j = i + 1; j < 30; ++j) {
      EXPECT_GT(distance(CategoricalColour(i), CategoricalColour(j)), i < 12 && j < 12 ? 60 : 35)
          << i << " " << j;
    }
  }
}

TEST(ColourMapTest, DivergingRunsBlueWhiteRed) {
  const Rgb blue = DivergingColour(-2.0, 1.0), white = DivergingColour(0.0, 1.0),
            red = DivergingColour(5.0, 1.0);
  EXPECT_GT(blue[2], blue[0] + 100);
  EXPECT_GT(red[0], red[2] + 100);
  EXPECT_GT(std::min({white[0], white[1], white[2]}), 240);
  EXPECT_EQ(DivergingColour(-1.0, 1.0), blue);  // saturates beyond the limit
  // Continuous: a small step in value is a small step in colour.
  for (double v = -1.2; v < 1.2; v += 0.01) {
    const Rgb a = DivergingColour(v, 1.0), b = DivergingColour(v + 0.01, 1.0);
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(a[k] - b[k]), 4) << v;
  }
  // Scale-free: the value is taken relative to the limit.
  EXPECT_EQ(DivergingColour(0.3, 1.0), DivergingColour(0.03, 0.1));
  EXPECT_THROW(DivergingColour(0.0, 0.0), InvalidInput);
  EXPECT_THROW(DivergingColour(0.0, std::nan("")), InvalidInput);
}

}  // namespace
}  // namespace facecap
