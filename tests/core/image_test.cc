// Images: exact PNG round trips, failures that are typed errors and leave no file behind, and the
// drawing helpers (coverage of discs and lines, the built-in font).
#include "core/image.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>

#include "core/error.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

std::set<std::string> FolderEntries(const std::string& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) {
    names.insert(entry.path().filename().string());
  }
  return names;
}

// Sum of the red channel over the image / 255: the area drawn in white on black.
double InkArea(const Image& image) {
  double sum = 0;
  for (size_t i = 0; i < image.rgb.size(); i += 3) sum += image.rgb[i];
  return sum / 255;
}

TEST(ImageTest, ConstructorFillsAndRejectsNegativeSizes) {
  const Image image(4, 3, {1, 2, 3});
  ASSERT_EQ(image.rgb.size(), 4u * 3u * 3u);
  EXPECT_EQ(image.At(3, 2), (Rgb{1, 2, 3}));
  EXPECT_THROW(Image(-1, 3), InvalidInput);
}

TEST(ImageTest, PngRoundTripIsExact) {
  TempDir dir;
  // Odd sizes (no row padding assumptions) and random bytes (any lossy step shows).
  Image image(37, 23);
  std::mt19937 rng(7);
  for (uint8_t& byte : image.rgb) byte = static_cast<uint8_t>(rng() & 0xff);
  const std::string path = dir.File("random.png");
  WritePng(path, image);
  const Image read = ReadPng(path);
  EXPECT_EQ(read.width, 37);
  EXPECT_EQ(read.height, 23);
  EXPECT_EQ(read.rgb, image.rgb);
  // Only the file itself: the temporary name was renamed.
  EXPECT_EQ(FolderEntries(dir.path()), (std::set<std::string>{"random.png"}));
}

TEST(ImageTest, WritingIntoAMissingFolderThrowsAndLeavesNothing) {
  TempDir dir;
  const Image image(8, 8, {255, 0, 0});
  EXPECT_THROW(WritePng(dir.File("missing/out.png"), image), IoError);
  EXPECT_TRUE(FolderEntries(dir.path()).empty());
}

TEST(ImageTest, InconsistentImageIsRejectedAndExistingFileKept) {
  TempDir dir;
  const std::string path = dir.File("keep.png");
  const Image good(5, 5, {10, 20, 30});
  WritePng(path, good);
  Image bad(5, 5);
  bad.rgb.pop_back();
  EXPECT_THROW(WritePng(path, bad), InvalidInput);
  EXPECT_THROW(WritePng(path, Image()), InvalidInput);
  EXPECT_EQ(ReadPng(path).rgb, good.rgb);
  EXPECT_EQ(FolderEntries(dir.path()), (std::set<std::string>{"keep.png"}));
}

TEST(ImageTest, ReadingAMissingOrBrokenFileThrowsIoError) {
  TempDir dir;
  EXPECT_THROW(ReadPng(dir.File("none.png")), IoError);
  const std::string text = dir.File("text.png");
  std::ofstream(text) << "not a png";
  EXPECT_THROW(ReadPng(text), IoError);
}

TEST(ImageTest, DiscCoversItsAreaWithOutlineOnTheRim) {
  Image image(100, 100);
  FillDisc(image, 50.3, 49.6, 20.0, {255, 255, 255}, {255, 255, 255}, 0.0);
  EXPECT_NEAR(InkArea(image), M_PI * 20 * 20, 0.005 * M_PI * 20 * 20);

  Image outlined(100, 100);
  FillDisc(outlined, 50, 50, 10, {0, 255, 0}, {0, 0, 255}, 2.0);
  EXPECT_EQ(outlined.At(50, 50), (Rgb{0, 255, 0}));
  EXPECT_EQ(outlined.At(58, 50), (Rgb{0, 0, 255}));  // centre 8.5 from the disc centre
  EXPECT_EQ(outlined.At(50, 61), (Rgb{0, 0, 0}));    // outside
}

TEST(ImageTest, DiscIsClippedAtTheBorder) {
  Image image(20, 20);
  FillDisc(image, 0, 0, 10, {255, 255, 255}, {255, 255, 255}, 0);
  EXPECT_NEAR(InkArea(image), M_PI * 100 / 4, 0.02 * M_PI * 100 / 4);
  FillDisc(image, -100, -100, 5, {255, 0, 0});  // entirely outside: nothing, no crash
}

TEST(ImageTest, LineCoversLengthTimesWidthPlusRoundCaps) {
  Image image(100, 60);
  DrawLine(image, 20, 30, 70, 30, {255, 255, 255}, 3.0);
  const double expected = 50 * 3 + M_PI * 1.5 * 1.5;
  EXPECT_NEAR(InkArea(image), expected, 0.03 * expected);
  // A diagonal line has the same coverage.
  Image diagonal(100, 100);
  DrawLine(diagonal, 20, 20, 20 + 50 / std::sqrt(2.0), 20 + 50 / std::sqrt(2.0), {255, 255, 255},
           3.0);
  EXPECT_NEAR(InkArea(diagonal), expected, 0.03 * expected);
}

TEST(ImageTest, FontCoversPrintableAsciiWithDistinctGlyphs) {
  std::set<std::string> seen;
  for (int c = 32; c <= 126; ++c) {
    const auto* glyph = Glyph(static_cast<char>(c));
    ASSERT_NE(glyph, nullptr) << "character " << c;
    std::string bits;
    for (const char* row : *glyph) {
      ASSERT_EQ(std::string(row).size(), static_cast<size_t>(kGlyphWidth)) << "character " << c;
      bits += row;
    }
    EXPECT_EQ(bits.find_first_not_of(".#"), std::string::npos) << "character " << c;
    EXPECT_EQ(bits.find('#') == std::string::npos, c == ' ') << "character " << c;
    EXPECT_TRUE(seen.insert(bits).second)
        << "character '" << static_cast<char>(c) << "' looks like another one";
  }
  EXPECT_EQ(Glyph('\n'), nullptr);
  EXPECT_EQ(Glyph(static_cast<char>(200)), nullptr);
}

TEST(ImageTest, TextIsDrawnPixelExactAtScale) {
  Image image(40, 30);
  DrawText(image, 3, 2, "L", {255, 255, 255}, 2);
  // 'L': a vertical bar in column 0 and a bottom row of 5, each font pixel 2 x 2.
  EXPECT_NEAR(InkArea(image), (7 + 4) * 4, 1e-9);
  EXPECT_EQ(image.At(3, 2), (Rgb{255, 255, 255}));
  EXPECT_EQ(image.At(4, 15), (Rgb{255, 255, 255}));
  EXPECT_EQ(image.At(12, 15), (Rgb{255, 255, 255}));  // end of the bottom row
  EXPECT_EQ(image.At(5, 2), (Rgb{0, 0, 0}));
  EXPECT_EQ(image.At(3, 16), (Rgb{0, 0, 0}));  // below the glyph

  // An unknown byte draws a hollow box rather than nothing.
  Image unknown(10, 10);
  DrawText(unknown, 0, 0, std::string(1, static_cast<char>(1)), {255, 255, 255});
  EXPECT_NEAR(InkArea(unknown), 5 + 5 + 5 + 5, 1e-9);
  EXPECT_THROW(DrawText(unknown, 0, 0, "x", {0, 0, 0}, 0), InvalidInput);
}

TEST(ImageTest, TextSizeMatchesWhatIsDrawn) {
  EXPECT_EQ(TextSize("", 1), (std::array<int, 2>{0, 0}));
  EXPECT_EQ(TextSize("A", 1), (std::array<int, 2>{5, 7}));
  EXPECT_EQ(TextSize("AB\nC", 2), (std::array<int, 2>{22, 32}));
  // Drawn ink stays inside the reported size.
  Image image(100, 60);
  DrawText(image, 0, 0, "Wg|\n_#@", {255, 255, 255}, 3);
  const auto size = TextSize("Wg|\n_#@", 3);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      if (image.At(x, y)[0] != 0) {
        EXPECT_LT(x, size[0]);
        EXPECT_LT(y, size[1]);
      }
    }
  }
}

}  // namespace
}  // namespace facecap
