#include "core/image.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/error.h"
#include "core/files.h"

namespace facecap {
namespace {

using GlyphRows = std::array<const char*, kGlyphHeight>;

struct GlyphEntry {
  char c;
  GlyphRows rows;
};

// The font, drawn by hand on a 5x7 grid in the manner of the classic character-LCD fonts.
// Lowercase descenders stay inside the cell (g, j, p, q, y sit a row higher).
constexpr GlyphEntry kFont[] = {
    {' ', {".....", ".....", ".....", ".....", ".....", ".....", "....."}},
    {'!', {"..#..", "..#..", "..#..", "..#..", "..#..", ".....", "..#.."}},
    {'"', {".#.#.", ".#.#.", ".#.#.", ".....", ".....", ".....", "....."}},
    {'#', {".#.#.", ".#.#.", "#####", ".#.#.", "#####", ".#.#.", ".#.#."}},
    {'$', {"..#..", ".####", "#.#..", ".###.", "..#.#", "####.", "..#.."}},
    {'%', {"##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"}},
    {'&', {".##..", "#..#.", "#.#..", ".#...", "#.#.#", "#..#.", ".##.#"}},
    {'\'', {"..#..", "..#..", ".#...", ".....", ".....", ".....", "....."}},
    {'(', {"...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."}},
    {')', {".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."}},
    {'*', {".....", "..#..", "#.#.#", ".###.", "#.#.#", "..#..", "....."}},
    {'+', {".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."}},
    {',', {".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."}},
    {'-', {".....", ".....", ".....", "#####", ".....", ".....", "....."}},
    {'.', {".....", ".....", ".....", ".....", ".....", ".##..", ".##.."}},
    {'/', {".....", "....#", "...#.", "..#..", ".#...", "#....", "....."}},
    {'0', {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."}},
    {'1', {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'2', {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"}},
    {'3', {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."}},
    {'4', {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."}},
    {'5', {"#####", "#....", "####.", "....#", "....#", "#...#", ".###."}},
    {'6', {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."}},
    {'7', {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."}},
    {'8', {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."}},
    {'9', {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."}},
    {':', {".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."}},
    {';', {".....", ".##..", ".##..", ".....", ".##..", "..#..", ".#..."}},
    {'<', {"...#.", "..#..", ".#...", "#....", ".#...", "..#..", "...#."}},
    {'=', {".....", ".....", "#####", ".....", "#####", ".....", "....."}},
    {'>', {".#...", "..#..", "...#.", "....#", "...#.", "..#..", ".#..."}},
    {'?', {".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."}},
    {'@', {".###.", "#...#", "....#", ".##.#", "#.#.#", "#.#.#", ".###."}},
    {'A', {".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
    {'B', {"####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."}},
    {'C', {".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."}},
    {'D', {"###..", "#..#.", "#...#", "#...#", "#...#", "#..#.", "###.."}},
    {'E', {"#####", "#....", "#....", "####.", "#....", "#....", "#####"}},
    {'F', {"#####", "#....", "#....", "####.", "#....", "#....", "#...."}},
    {'G', {".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"}},
    {'H', {"#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
    {'I', {".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'J', {"..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."}},
    {'K', {"#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"}},
    {'L', {"#....", "#....", "#....", "#....", "#....", "#....", "#####"}},
    {'M', {"#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"}},
    {'N', {"#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"}},
    {'O', {".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
    {'P', {"####.", "#...#", "#...#", "####.", "#....", "#....", "#...."}},
    {'Q', {".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"}},
    {'R', {"####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"}},
    {'S', {".####", "#....", "#....", ".###.", "....#", "....#", "####."}},
    {'T', {"#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."}},
    {'U', {"#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
    {'V', {"#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
    {'W', {"#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."}},
    {'X', {"#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"}},
    {'Y', {"#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."}},
    {'Z', {"#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"}},
    {'[', {".###.", ".#...", ".#...", ".#...", ".#...", ".#...", ".###."}},
    {'\\', {".....", "#....", ".#...", "..#..", "...#.", "....#", "....."}},
    {']', {".###.", "...#.", "...#.", "...#.", "...#.", "...#.", ".###."}},
    {'^', {"..#..", ".#.#.", "#...#", ".....", ".....", ".....", "....."}},
    {'_', {".....", ".....", ".....", ".....", ".....", ".....", "#####"}},
    {'`', {".#...", "..#..", ".....", ".....", ".....", ".....", "....."}},
    {'a', {".....", ".....", ".###.", "....#", ".####", "#...#", ".####"}},
    {'b', {"#....", "#....", "#.##.", "##..#", "#...#", "#...#", "####."}},
    {'c', {".....", ".....", ".###.", "#....", "#....", "#...#", ".###."}},
    {'d', {"....#", "....#", ".##.#", "#..##", "#...#", "#...#", ".####"}},
    {'e', {".....", ".....", ".###.", "#...#", "#####", "#....", ".###."}},
    {'f', {"..##.", ".#..#", ".#...", "###..", ".#...", ".#...", ".#..."}},
    {'g', {".....", ".####", "#...#", "#...#", ".####", "....#", ".###."}},
    {'h', {"#....", "#....", "#.##.", "##..#", "#...#", "#...#", "#...#"}},
    {'i', {"..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###."}},
    {'j', {"...#.", ".....", "..##.", "...#.", "...#.", "#..#.", ".##.."}},
    {'k', {"#....", "#....", "#..#.", "#.#..", "##...", "#.#..", "#..#."}},
    {'l', {".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'m', {".....", ".....", "##.#.", "#.#.#", "#.#.#", "#...#", "#...#"}},
    {'n', {".....", ".....", "#.##.", "##..#", "#...#", "#...#", "#...#"}},
    {'o', {".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###."}},
    {'p', {".....", ".....", "####.", "#...#", "####.", "#....", "#...."}},
    {'q', {".....", ".....", ".##.#", "#..##", ".####", "....#", "....#"}},
    {'r', {".....", ".....", "#.##.", "##..#", "#....", "#....", "#...."}},
    {'s', {".....", ".....", ".###.", "#....", ".###.", "....#", "####."}},
    {'t', {".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##."}},
    {'u', {".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#"}},
    {'v', {".....", ".....", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
    {'w', {".....", ".....", "#...#", "#...#", "#.#.#", "#.#.#", ".#.#."}},
    {'x', {".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#"}},
    {'y', {".....", ".....", "#...#", "#...#", ".####", "....#", ".###."}},
    {'z', {".....", ".....", "#####", "...#.", "..#..", ".#...", "#####"}},
    {'{', {"...#.", "..#..", "..#..", ".#...", "..#..", "..#..", "...#."}},
    {'|', {"..#..", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."}},
    {'}', {".#...", "..#..", "..#..", "...#.", "..#..", "..#..", ".#..."}},
    {'~', {".....", ".....", ".#...", "#.#.#", "...#.", ".....", "....."}},
};

// What an unknown byte draws.
constexpr GlyphRows kBox = {"#####", "#...#", "#...#", "#...#", "#...#", "#...#", "#####"};

double Clamp01(double v) { return std::min(1.0, std::max(0.0, v)); }

Rgb Mix(const Rgb& a, const Rgb& b, double t) {
  Rgb out;
  for (int k = 0; k < 3; ++k) {
    out[k] = static_cast<uint8_t>(std::lround(a[k] + (b[k] - a[k]) * t));
  }
  return out;
}

// Pixel range [lo, hi) of the pixel centres within [from, to], clipped to [0, size).
void PixelRange(double from, double to, int size, int* lo, int* hi) {
  *lo = std::max(0, static_cast<int>(std::floor(from - 0.5)));
  *hi = std::min(size, static_cast<int>(std::ceil(to + 0.5)));
}

}  // namespace

Image::Image(int width_in, int height_in, const Rgb& fill) : width(width_in), height(height_in) {
  if (width < 0 || height < 0) {
    throw InvalidInput("image size " + std::to_string(width) + " x " + std::to_string(height) +
                       " is negative");
  }
  rgb.resize(static_cast<size_t>(width) * height * 3);
  for (size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = fill[0];
    rgb[i + 1] = fill[1];
    rgb[i + 2] = fill[2];
  }
}

void Image::Blend(int x, int y, const Rgb& colour, double alpha) {
  if (!Contains(x, y) || alpha <= 0) return;
  if (alpha >= 1) {
    Set(x, y, colour);
    return;
  }
  Set(x, y, Mix(At(x, y), colour, alpha));
}

void WritePng(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0) {
    throw InvalidInput("cannot write " + path + ": the image is empty (" +
                       std::to_string(image.width) + " x " + std::to_string(image.height) + ")");
  }
  if (image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3) {
    throw InvalidInput("cannot write " + path + ": the image has " +
                       std::to_string(image.rgb.size()) + " bytes, " + std::to_string(image.width) +
                       " x " + std::to_string(image.height) + " RGB needs " +
                       std::to_string(static_cast<size_t>(image.width) * image.height * 3));
  }
  // Encoded in memory, then written through a checked atomic file (libpng's own file writer
  // does not report a full disk reliably).
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGB;
  png_alloc_size_t bytes = 0;
  int ok = png_image_write_to_memory(&png, nullptr, &bytes, 0, image.rgb.data(), 0, nullptr);
  std::vector<uint8_t> encoded(ok ? bytes : 0);
  if (ok)
    ok = png_image_write_to_memory(&png, encoded.data(), &bytes, 0, image.rgb.data(), 0, nullptr);
  const std::string message = png.message;
  png_image_free(&png);
  if (!ok) throw IoError("cannot write " + path + ": " + message);
  AtomicFile file(path);
  file.Write(encoded.data(), bytes);
  file.Commit();
}

Image ReadPng(const std::string& path) {
  png_image png;
  std::memset(&png, 0, sizeof(png));
  png.version = PNG_IMAGE_VERSION;
  if (!FileExists(path)) throw IoError("cannot read " + path + ": no such file");
  if (!png_image_begin_read_from_file(&png, path.c_str())) {
    const std::string message = png.message;
    png_image_free(&png);
    throw IoError("cannot read " + path + " as PNG: " + message);
  }
  png.format = PNG_FORMAT_RGB;
  Image image;
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  image.rgb.resize(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, image.rgb.data(), 0, nullptr)) {
    const std::string message = png.message;
    png_image_free(&png);
    throw IoError("cannot read " + path + " as PNG: " + message);
  }
  png_image_free(&png);
  return image;
}

void FillDisc(Image& image, double x, double y, double radius, const Rgb& fill, const Rgb& outline,
              double outline_width) {
  if (!(radius > 0)) return;
  int x_lo, x_hi, y_lo, y_hi;
  PixelRange(x - radius, x + radius, image.width, &x_lo, &x_hi);
  PixelRange(y - radius, y + radius, image.height, &y_lo, &y_hi);
  const double inner = radius - std::max(0.0, outline_width);
  for (int j = y_lo; j < y_hi; ++j) {
    for (int i = x_lo; i < x_hi; ++i) {
      const double d = std::hypot(i + 0.5 - x, j + 0.5 - y);
      const double coverage = Clamp01(radius + 0.5 - d);
      if (coverage <= 0) continue;
      const Rgb colour = outline_width > 0 ? Mix(fill, outline, Clamp01(d - inner + 0.5)) : fill;
      image.Blend(i, j, colour, coverage);
    }
  }
}

void DrawLine(Image& image, double x0, double y0, double x1, double y1, const Rgb& colour,
              double width) {
  if (!(width > 0)) return;
  const double half = width / 2;
  int x_lo, x_hi, y_lo, y_hi;
  PixelRange(std::min(x0, x1) - half, std::max(x0, x1) + half, image.width, &x_lo, &x_hi);
  PixelRange(std::min(y0, y1) - half, std::max(y0, y1) + half, image.height, &y_lo, &y_hi);
  const double dx = x1 - x0, dy = y1 - y0;
  const double length2 = dx * dx + dy * dy;
  for (int j = y_lo; j < y_hi; ++j) {
    for (int i = x_lo; i < x_hi; ++i) {
      const double px = i + 0.5 - x0, py = j + 0.5 - y0;
      const double t = length2 > 0 ? Clamp01((px * dx + py * dy) / length2) : 0.0;
      const double d = std::hypot(px - t * dx, py - t * dy);
      image.Blend(i, j, colour, Clamp01(half + 0.5 - d));
    }
  }
}

void FillRect(Image& image, int x, int y, int w, int h, const Rgb& colour) {
  const int x_lo = std::max(0, x), x_hi = std::min(image.width, x + w);
  const int y_lo = std::max(0, y), y_hi = std::min(image.height, y + h);
  for (int j = y_lo; j < y_hi; ++j) {
    for (int i = x_lo; i < x_hi; ++i) image.Set(i, j, colour);
  }
}

const std::array<const char*, kGlyphHeight>* Glyph(char c) {
  const unsigned char u = static_cast<unsigned char>(c);
  if (u < 32 || u > 126) return nullptr;
  return &kFont[u - 32].rows;
}

void DrawText(Image& image, int x, int y, const std::string& text, const Rgb& colour, int scale) {
  if (scale < 1) throw InvalidInput("text scale must be at least 1, got " + std::to_string(scale));
  int pen_x = x, pen_y = y;
  for (const char c : text) {
    if (c == '\n') {
      pen_x = x;
      pen_y += kLineAdvance * scale;
      continue;
    }
    const GlyphRows* glyph = Glyph(c);
    const GlyphRows& rows = glyph != nullptr ? *glyph : kBox;
    for (int r = 0; r < kGlyphHeight; ++r) {
      for (int k = 0; k < kGlyphWidth; ++k) {
        if (rows[r][k] != '#') continue;
        FillRect(image, pen_x + k * scale, pen_y + r * scale, scale, scale, colour);
      }
    }
    pen_x += kGlyphAdvance * scale;
  }
}

std::array<int, 2> TextSize(const std::string& text, int scale) {
  if (scale < 1) throw InvalidInput("text scale must be at least 1, got " + std::to_string(scale));
  if (text.empty()) return {0, 0};
  int lines = 1, columns = 0, widest = 0;
  for (const char c : text) {
    if (c == '\n') {
      ++lines;
      columns = 0;
    } else {
      widest = std::max(widest, ++columns);
    }
  }
  // The last column and line carry no trailing gap.
  const int width = widest > 0 ? (widest - 1) * kGlyphAdvance + kGlyphWidth : 0;
  const int height = (lines - 1) * kLineAdvance + kGlyphHeight;
  return {width * scale, height * scale};
}

}  // namespace facecap
