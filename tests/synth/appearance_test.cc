// The face texture (regions where the canonical landmarks put them, speckle of the requested
// size and coverage, determinism), Lambert lighting, exposure gains and sensor noise.
#include "synth/appearance.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "capture/shading.h"
#include "core/error.h"
#include "core/mesh.h"

namespace facecap {
namespace {

double Luminance(const Rgb& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

class FaceTextureTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    try {
      face_ = std::make_unique<CanonicalFace>(LoadCanonicalFace());
      texture_ = std::make_unique<Image>(MakeFaceTexture(*face_));
    } catch (const Error& e) {
      error_ = e.what();
    }
  }
  static void TearDownTestSuite() {
    face_.reset();
    texture_.reset();
  }
  void SetUp() override { ASSERT_TRUE(error_.empty()) << error_; }

  static Eigen::Vector2d Uv(int vertex) { return face_->uv.row(vertex).cast<double>(); }
  static std::array<int, 2> Texel(const Eigen::Vector2d& uv) {
    return {static_cast<int>(uv.x() * texture_->width),
            static_cast<int>(uv.y() * texture_->height)};
  }
  static Rgb At(const Eigen::Vector2d& uv) {
    const auto t = Texel(uv);
    return texture_->At(t[0], t[1]);
  }
  // Median luminance of the (2r+1)^2 texels around uv (robust to speckle).
  static double MedianLuminance(const Eigen::Vector2d& uv, int r) {
    const auto t = Texel(uv);
    std::vector<double> values;
    for (int y = t[1] - r; y <= t[1] + r; ++y) {
      for (int x = t[0] - r; x <= t[0] + r; ++x) values.push_back(Luminance(texture_->At(x, y)));
    }
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    return values[values.size() / 2];
  }
  // Texels per millimetre of surface around a canonical vertex (from its incident triangles).
  static double TexelsPerMm(int vertex) {
    const Mesh& mesh = face_->mesh;
    double uv_area = 0.0, area = 0.0;
    for (const auto fh : mesh.vf_range(Mesh::VertexHandle(vertex))) {
      std::vector<int> ids;
      for (const auto vh : mesh.fv_range(fh)) ids.push_back(vh.idx());
      const Eigen::Vector3d p0 = mesh.point(Mesh::VertexHandle(ids[0]));
      const Eigen::Vector3d p1 = mesh.point(Mesh::VertexHandle(ids[1]));
      const Eigen::Vector3d p2 = mesh.point(Mesh::VertexHandle(ids[2]));
      area += 0.5 * (p1 - p0).cross(p2 - p0).norm();
      const Eigen::Vector2d t0 = Uv(ids[0]), t1 = Uv(ids[1]), t2 = Uv(ids[2]);
      const Eigen::Vector2d a = t1 - t0, b = t2 - t0;
      uv_area += 0.5 * std::abs(a.x() * b.y() - a.y() * b.x());
    }
    return std::sqrt(uv_area / area) * texture_->width;
  }

  static std::unique_ptr<CanonicalFace> face_;
  static std::unique_ptr<Image> texture_;
  static std::string error_;
};

std::unique_ptr<CanonicalFace> FaceTextureTest::face_;
std::unique_ptr<Image> FaceTextureTest::texture_;
std::string FaceTextureTest::error_;

TEST_F(FaceTextureTest, HasTheRequestedSize) {
  EXPECT_EQ(texture_->width, 2048);
  EXPECT_EQ(texture_->height, 2048);
}

TEST_F(FaceTextureTest, PaintsPupilsScleraLipsAndBrowsWhereTheLandmarksAre) {
  const double skin = MedianLuminance(Uv(151), 20);  // forehead
  const Rgb skin_colour = At(Uv(151));
  EXPECT_GT(skin, 140.0);
  EXPECT_GT(skin_colour[0], skin_colour[2] + 40);  // a skin tone: red above blue
  for (const auto& [upper, lower, outer] : {std::array<int, 3>{159, 145, 33}, {386, 374, 263}}) {
    const Eigen::Vector2d centre = 0.5 * (Uv(upper) + Uv(lower));
    const Rgb pupil = At(centre);
    EXPECT_LT(std::max({pupil[0], pupil[1], pupil[2]}), 45) << "pupil of eye " << upper;
    const Eigen::Vector2d sclera = centre + 0.6 * (Uv(outer) - centre);
    EXPECT_GT(Luminance(At(sclera)), 150.0) << "sclera of eye " << upper;
  }
  const Rgb lip = At(0.5 * (Uv(0) + Uv(13)));  // upper lip, mid-line
  EXPECT_GT(lip[0] - lip[1], 50) << int(lip[0]) << " " << int(lip[1]);
  for (const auto& [top, bottom] : {std::array<int, 2>{105, 52}, {334, 282}}) {
    EXPECT_LT(MedianLuminance(0.5 * (Uv(top) + Uv(bottom)), 3), 0.7 * skin) << "brow " << top;
  }
}

TEST_F(FaceTextureTest, SpeckleHasTheRequestedSizeAndCoverage) {
  // A 15 x 15 mm patch of the cheek.
  const int vertex = 50;
  const double texels_per_mm = TexelsPerMm(vertex);
  ASSERT_GT(texels_per_mm, 5.0);
  const int half = static_cast<int>(7.5 * texels_per_mm);
  const auto c = Texel(Uv(vertex));
  const double median = MedianLuminance(Uv(vertex), half);
  const int n = 2 * half + 1;
  std::vector<char> dark(n * n);
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      dark[y * n + x] = Luminance(texture_->At(c[0] - half + x, c[1] - half + y)) < 0.8 * median;
    }
  }
  const double coverage = std::accumulate(dark.begin(), dark.end(), 0.0) / dark.size();
  EXPECT_GT(coverage, 0.12);
  EXPECT_LT(coverage, 0.45);
  // Connected dark blobs (4-neighbours): their equivalent diameters.
  std::vector<int> label(n * n, -1);
  std::vector<double> diameters_mm;
  for (int start = 0; start < n * n; ++start) {
    if (!dark[start] || label[start] >= 0) continue;
    std::vector<int> stack = {start};
    label[start] = start;
    int area = 0;
    bool touches_border = false;
    while (!stack.empty()) {
      const int p = stack.back();
      stack.pop_back();
      ++area;
      const int x = p % n, y = p / n;
      touches_border = touches_border || x == 0 || y == 0 || x == n - 1 || y == n - 1;
      for (const auto& [dx, dy] : {std::array<int, 2>{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int qx = x + dx, qy = y + dy;
        if (qx < 0 || qy < 0 || qx >= n || qy >= n) continue;
        const int q = qy * n + qx;
        if (dark[q] && label[q] < 0) {
          label[q] = start;
          stack.push_back(q);
        }
      }
    }
    if (!touches_border) diameters_mm.push_back(2.0 * std::sqrt(area / M_PI) / texels_per_mm);
  }
  ASSERT_GT(diameters_mm.size(), 40u);
  std::nth_element(diameters_mm.begin(), diameters_mm.begin() + diameters_mm.size() / 2,
                   diameters_mm.end());
  const double median_diameter = diameters_mm[diameters_mm.size() / 2];
  EXPECT_GT(median_diameter, 0.5);
  EXPECT_LT(median_diameter, 1.5);
}

// Standard deviation of luminance minus its 5 x 5 box mean (the fine detail) over the
// (2 half + 1)^2 texels around a texel of `image`.
double FineDetail(const Image& image, std::array<int, 2> c, int half) {
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (int y = c[1] - half; y <= c[1] + half; ++y) {
    for (int x = c[0] - half; x <= c[0] + half; ++x) {
      double mean = 0.0;
      for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) mean += Luminance(image.At(x + dx, y + dy));
      }
      const double d = Luminance(image.At(x, y)) - mean / 25.0;
      sum += d;
      sum2 += d * d;
      ++n;
    }
  }
  return std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
}

// Fraction of the (2 half + 1)^2 texels around c darker than `fraction` of their median.
double DarkFraction(const Image& image, std::array<int, 2> c, int half, double fraction) {
  std::vector<double> values;
  for (int y = c[1] - half; y <= c[1] + half; ++y) {
    for (int x = c[0] - half; x <= c[0] + half; ++x) values.push_back(Luminance(image.At(x, y)));
  }
  std::vector<double> sorted = values;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  return std::count_if(values.begin(), values.end(),
                       [&](double v) { return v < fraction * median; }) /
         static_cast<double>(values.size());
}

FaceTextureOptions NaturalSkin() {
  FaceTextureOptions o;
  o.speckle_coverage = 0.0;
  o.pore_diameter_mm = 0.12;
  o.pores_per_mm2 = 0.8;
  o.pore_darkness = 0.25;
  o.mottle = 0.06;
  return o;
}

TEST_F(FaceTextureTest, NaturalSkinHasPoresAndMottlingButFarLessContrastThanSpeckle) {
  const int vertex = 50;  // the cheek
  const auto c = Texel(Uv(vertex));
  const int half = static_cast<int>(5.0 * TexelsPerMm(vertex));
  const double speckled = FineDetail(*texture_, c, half);
  const Image natural = MakeFaceTexture(*face_, NaturalSkin());
  const double detail = FineDetail(natural, c, half);
  FaceTextureOptions plain = NaturalSkin();
  plain.pores_per_mm2 = 0.0;
  plain.mottle = 0.0;
  const double bare = FineDetail(MakeFaceTexture(*face_, plain), c, half);
  // Speckle is the strongest texture; natural skin has some (pores, mottling), plain skin hardly
  // any (only the smooth tone variation).
  EXPECT_GT(speckled, 3.0 * detail) << speckled << " vs " << detail;
  EXPECT_GT(detail, 2.0 * bare) << detail << " vs " << bare;
  EXPECT_GT(detail, 0.5);  // grey levels of fine detail
  // The subsurface softening removes fine detail.
  FaceTextureOptions soft = NaturalSkin();
  soft.subsurface_mm = 0.3;
  soft.subsurface_mix = 0.8;
  const double softened = FineDetail(MakeFaceTexture(*face_, soft), c, half);
  EXPECT_LT(softened, 0.8 * detail) << softened << " vs " << detail;
  EXPECT_GT(softened, bare);
}

TEST_F(FaceTextureTest, StubbleGrowsBelowTheNoseAndFrecklesAreBrown) {
  FaceTextureOptions base = NaturalSkin();
  base.pores_per_mm2 = 0.0;
  base.mottle = 0.0;
  FaceTextureOptions bearded = base;
  bearded.stubble_per_mm2 = 2.0;
  const Image shaven_texture = MakeFaceTexture(*face_, base);
  const Image beard_texture = MakeFaceTexture(*face_, bearded);
  // The chin (between the lower lip and the gnathion) and the forehead (vertex 151).
  const auto chin = Texel(0.5 * (Uv(17) + Uv(152)));
  const auto forehead = Texel(Uv(151));
  const int half = static_cast<int>(3.0 * TexelsPerMm(152));
  const double chin_dark = DarkFraction(beard_texture, chin, half, 0.75);
  EXPECT_GT(chin_dark, 0.006) << chin_dark;  // 1.2 % of the texels at 2048 texels
  EXPECT_LT(DarkFraction(shaven_texture, chin, half, 0.75), 0.2 * chin_dark);
  EXPECT_LT(DarkFraction(beard_texture, forehead, half, 0.75), 0.1 * chin_dark);

  FaceTextureOptions freckled = base;
  freckled.freckles_per_cm2 = 8.0;
  freckled.freckle_darkness = 0.4;
  const Image freckle_texture = MakeFaceTexture(*face_, freckled);
  // Over the cheek: blue darkens more than red.
  const auto cheek = Texel(Uv(50));
  const int r = static_cast<int>(10.0 * TexelsPerMm(50));
  double red_ratio = 0.0, blue_ratio = 0.0;
  int count = 0;
  for (int y = cheek[1] - r; y <= cheek[1] + r; ++y) {
    for (int x = cheek[0] - r; x <= cheek[0] + r; ++x) {
      const Rgb a = shaven_texture.At(x, y), b = freckle_texture.At(x, y);
      if (a == b) continue;
      red_ratio += static_cast<double>(b[0]) / std::max(1, int(a[0]));
      blue_ratio += static_cast<double>(b[2]) / std::max(1, int(a[2]));
      ++count;
    }
  }
  ASSERT_GT(count, 100);
  EXPECT_LT(blue_ratio / count, red_ratio / count - 0.05);
}

TEST_F(FaceTextureTest, IsDeterministicInTheSeed) {
  FaceTextureOptions options;
  options.size = 512;
  const Image a = MakeFaceTexture(*face_, options);
  const Image b = MakeFaceTexture(*face_, options);
  EXPECT_EQ(a.rgb, b.rgb);
  options.seed = 2;
  const Image c = MakeFaceTexture(*face_, options);
  EXPECT_NE(a.rgb, c.rgb);
}

TEST_F(FaceTextureTest, RejectsInvalidInput) {
  FaceTextureOptions options;
  options.size = 10;
  EXPECT_THROW(MakeFaceTexture(*face_, options), InvalidInput);
  options = FaceTextureOptions();
  options.speckle_diameter_max_mm = 0.1;  // below the minimum
  EXPECT_THROW(MakeFaceTexture(*face_, options), InvalidInput);
  CanonicalFace wrong;
  EXPECT_THROW(MakeFaceTexture(wrong, FaceTextureOptions()), InvalidInput);
}

TEST(LightingTest, IsLambertianWithAmbient) {
  const Lighting lighting;
  // Facing away from the cameras, and so from every default light (all shine from +z): ambient.
  EXPECT_EQ(lighting.Irradiance(-Eigen::Vector3d::UnitZ()), lighting.ambient);
  const Eigen::Vector3d front = lighting.Irradiance(Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(front.mean(), 0.95, 0.05);
  // Cosine law for a single light.
  Lighting one;
  one.lights = {{Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(1, 1, 1)}};
  one.ambient.setZero();
  const double angle = 0.7;
  EXPECT_NEAR(one.Irradiance(Eigen::Vector3d(std::sin(angle), 0, std::cos(angle)))[0],
              std::cos(angle), 1e-12);
  EXPECT_EQ(one.Irradiance(Eigen::Vector3d(0, 0, -1))[0], 0.0);
  one.lights[0].direction_to_light.setZero();
  EXPECT_THROW(one.Check(), InvalidInput);
}

TEST(SensorTest, NoiseHasTheRequestedSigmaAndIsDeterministic) {
  Image grey(200, 200, {128, 128, 128});
  Image a = grey, b = grey, c = grey;
  AddSensorNoise(a, 3.0, 11);
  AddSensorNoise(b, 3.0, 11);
  AddSensorNoise(c, 3.0, 12);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_NE(a.rgb, c.rgb);
  double sum = 0.0, sum2 = 0.0;
  for (uint8_t v : a.rgb) {
    sum += v - 128.0;
    sum2 += (v - 128.0) * (v - 128.0);
  }
  const double n = static_cast<double>(a.rgb.size());
  EXPECT_NEAR(sum / n, 0.0, 0.05);
  EXPECT_NEAR(std::sqrt(sum2 / n), std::sqrt(9.0 + 1.0 / 12.0), 0.05);  // plus rounding
  Image d = grey;
  AddSensorNoise(d, 0.0, 11);
  EXPECT_EQ(d.rgb, grey.rgb);
  EXPECT_THROW(AddSensorNoise(d, -1.0, 1), InvalidInput);
  EXPECT_NE(NoiseSeed(1, 0, 0), NoiseSeed(1, 1, 0));
  EXPECT_NE(NoiseSeed(1, 0, 0), NoiseSeed(1, 0, 1));
  EXPECT_NE(NoiseSeed(1, 0, 0), NoiseSeed(2, 0, 0));
}

TEST(SensorTest, WhiteBalanceGainsAreWithinTheirStopsAndGreenIsOne) {
  const std::vector<Eigen::Vector3d> gains = MakeWhiteBalanceGains(8, 0.2, 3);
  ASSERT_EQ(gains.size(), 8u);
  double spread = 0.0;
  for (const Eigen::Vector3d& g : gains) {
    EXPECT_EQ(g[1], 1.0);
    for (int c : {0, 2}) {
      EXPECT_LE(std::abs(std::log2(g[c])), 0.2 + 1e-12);
      spread = std::max(spread, std::abs(std::log2(g[c])));
    }
  }
  EXPECT_GT(spread, 0.05);
  EXPECT_EQ(MakeWhiteBalanceGains(8, 0.2, 3), gains);
  for (const Eigen::Vector3d& g : MakeWhiteBalanceGains(3, 0.0, 3)) {
    EXPECT_EQ(g, Eigen::Vector3d::Ones());
  }
  EXPECT_THROW(MakeWhiteBalanceGains(3, 1.5, 3), InvalidInput);
  SensorOptions sensor;
  sensor.white_balance = Eigen::Vector3d(1.0, 0.0, 1.0);
  EXPECT_THROW(sensor.Check(), InvalidInput);
}

TEST(SensorTest, ExposureGainsAreWithinTheirStops) {
  const std::vector<double> gains = MakeExposureGains(8, 0.25, 3);
  ASSERT_EQ(gains.size(), 8u);
  for (double g : gains) {
    EXPECT_GE(g, std::pow(2.0, -0.25));
    EXPECT_LE(g, std::pow(2.0, 0.25));
  }
  EXPECT_EQ(gains, MakeExposureGains(8, 0.25, 3));
  EXPECT_NE(gains, MakeExposureGains(8, 0.25, 4));
  EXPECT_EQ(MakeExposureGains(3, 0.0, 1), std::vector<double>(3, 1.0));
  EXPECT_THROW(MakeExposureGains(2, 4.0, 1), InvalidInput);
  SensorOptions sensor;
  sensor.exposure = 0.0;
  EXPECT_THROW(sensor.Check(), InvalidInput);
}

TEST(ColourTest, SrgbRoundTrips) {
  for (double v : {0.0, 0.002, 0.04, 0.2, 0.5, 1.0}) {
    EXPECT_NEAR(LinearToSrgb(SrgbToLinear(v)), v, 1e-12);
  }
  EXPECT_NEAR(SrgbToLinear(0.5), 0.214, 0.001);
}

}  // namespace
}  // namespace facecap
