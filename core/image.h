// 8-bit RGB images for pictures people look at (selection.png, report figures): PNG reading and
// writing, and a few antialiased drawing helpers with a built-in 5x7 bitmap font so that a
// picture can carry a title and a legend without a font library.
//
// Pixel coordinates: x to the right, y downwards, (0, 0) is the top-left corner of the top-left
// pixel, so the centre of pixel (i, j) is (i + 0.5, j + 0.5).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace facecap {

using Rgb = std::array<uint8_t, 3>;

struct Image {
  int width = 0;
  int height = 0;
  // width * height * 3 bytes, row-major from the top row, R G B per pixel.
  std::vector<uint8_t> rgb;

  Image() = default;
  // A width x height image filled with `fill`; throws InvalidInput for a negative size.
  Image(int width, int height, const Rgb& fill = {0, 0, 0});

  bool Contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  // The pixel at column x, row y (unchecked).
  Rgb At(int x, int y) const {
    const uint8_t* p = &rgb[(static_cast<size_t>(y) * width + x) * 3];
    return {p[0], p[1], p[2]};
  }
  void Set(int x, int y, const Rgb& colour) {
    uint8_t* p = &rgb[(static_cast<size_t>(y) * width + x) * 3];
    p[0] = colour[0];
    p[1] = colour[1];
    p[2] = colour[2];
  }
  // Mixes `colour` into pixel (x, y) with weight alpha in [0, 1]; ignores pixels outside.
  void Blend(int x, int y, const Rgb& colour, double alpha);
};

// Writes an 8-bit RGB PNG atomically (temporary name, then rename: a failure leaves nothing).
// Throws InvalidInput when rgb.size() != width * height * 3 or the image is empty, IoError when
// the folder does not exist or the file cannot be written.
void WritePng(const std::string& path, const Image& image);
// Reads any PNG, converted to 8-bit RGB (alpha is composited onto black). Throws IoError when the
// file is missing or is not a readable PNG.
Image ReadPng(const std::string& path);

// A filled disc centred at (x, y) in pixel coordinates, antialiased, with an outline ring of
// `outline_width` pixels inside the radius (0 = no outline). Clipped at the image border.
void FillDisc(Image& image, double x, double y, double radius, const Rgb& fill,
              const Rgb& outline = {0, 0, 0}, double outline_width = 1.0);
// An antialiased line segment of `width` pixels from (x0, y0) to (x1, y1), with round caps.
void DrawLine(Image& image, double x0, double y0, double x1, double y1, const Rgb& colour,
              double width = 1.0);
// The axis-aligned rectangle of pixels [x, x + w) x [y, y + h), clipped.
void FillRect(Image& image, int x, int y, int w, int h, const Rgb& colour);

// The built-in font: printable ASCII (32..126) in 5x7 cells, advancing 6 pixels per character and
// 9 pixels per line ('\n'), times `scale`. Other bytes draw as a hollow box.
constexpr int kGlyphWidth = 5;
constexpr int kGlyphHeight = 7;
constexpr int kGlyphAdvance = 6;
constexpr int kLineAdvance = 9;
// Draws `text` with its top-left corner at pixel (x, y); `scale` (>= 1) magnifies each font
// pixel to scale x scale pixels. Throws InvalidInput for scale < 1.
void DrawText(Image& image, int x, int y, const std::string& text, const Rgb& colour,
              int scale = 1);
// Width and height in pixels that DrawText covers for `text` (for centring and legends).
std::array<int, 2> TextSize(const std::string& text, int scale = 1);
// The 7 rows of a character's glyph, 5 characters each ('#' = ink, '.' = empty); nullptr for a
// byte outside printable ASCII.
const std::array<const char*, kGlyphHeight>* Glyph(char c);

}  // namespace facecap
