// C3D writer and reader: a round trip of labels, rate, units, frames and values, and the byte
// layout the C3D user guide prescribes (checked on the raw bytes, not through our reader).
#include "animate/c3d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

using testing::TempDir;

MarkerTrajectories Sample(int points, int frames) {
  MarkerTrajectories t;
  for (int i = 0; i < points; ++i) {
    char label[16];
    std::snprintf(label, sizeof(label), "FP%04d", i + 1);
    t.labels.push_back(i == 0 ? "endocanthion_left" : label);
    t.descriptions.push_back("vertex " + std::to_string(100 + i));
  }
  t.frame_rate = 59.94f;
  t.first_frame = 5;
  t.num_frames = frames;
  for (int f = 0; f < frames; ++f) {
    for (int i = 0; i < points; ++i) {
      t.xyz.push_back(float(i) * 1.25f - 30.0f + 0.1f * float(f));
      t.xyz.push_back(-float(i) * 0.5f + 0.01f * float(f));
      t.xyz.push_back(600.0f + float(f) * 0.333f);
    }
  }
  return t;
}

std::vector<uint8_t> Bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int Word(const std::vector<uint8_t>& b, int word) {  // 1-based 16-bit word of the header
  return b[size_t(2 * (word - 1))] | (b[size_t(2 * (word - 1) + 1)] << 8);
}

float FloatAt(const std::vector<uint8_t>& b, size_t at) {
  float f;
  std::memcpy(&f, &b[at], 4);
  return f;
}

TEST(C3d, RoundTripKeepsLabelsRateUnitsAndValues) {
  TempDir dir;
  const MarkerTrajectories t = Sample(7, 12);
  WriteC3d(dir.File("m.c3d"), t);
  const C3dFile c = ReadC3d(dir.File("m.c3d"));
  EXPECT_EQ(c.num_points, 7);
  EXPECT_EQ(c.first_frame, 5);
  EXPECT_EQ(c.last_frame, 16);
  EXPECT_FLOAT_EQ(c.frame_rate, 59.94f);
  EXPECT_LT(c.scale, 0.0f);
  EXPECT_EQ(c.points.labels, t.labels);
  EXPECT_EQ(c.points.descriptions, t.descriptions);
  EXPECT_EQ(c.points.units, "mm");
  EXPECT_FLOAT_EQ(c.points.frame_rate, 59.94f);
  EXPECT_EQ(c.points.num_frames, 12);
  ASSERT_EQ(c.points.xyz.size(), t.xyz.size());
  for (size_t i = 0; i < t.xyz.size(); ++i) EXPECT_EQ(c.points.xyz[i], t.xyz[i]) << i;
  for (float r : c.residual_words) EXPECT_EQ(r, 0.0f);
  EXPECT_EQ(c.Parameter("POINT:FRAMES").Ints(), std::vector<int>{12});
  EXPECT_EQ(c.Parameter("ANALOG:USED").Ints(), std::vector<int>{0});
  EXPECT_EQ(c.Parameter("TRIAL:ACTUAL_START_FIELD").Ints(), (std::vector<int>{5, 0}));
  EXPECT_EQ(c.Parameter("TRIAL:ACTUAL_END_FIELD").Ints(), (std::vector<int>{16, 0}));
}

TEST(C3d, LayoutFollowsTheUserGuide) {
  TempDir dir;
  WriteC3d(dir.File("m.c3d"), Sample(3, 4));
  const std::vector<uint8_t> b = Bytes(dir.File("m.c3d"));
  ASSERT_GE(b.size(), 3u * 512);
  EXPECT_EQ(b.size() % 512, 0u);
  // Header word 1: the parameter section's block (2) and the key 0x50.
  EXPECT_EQ(b[0], 2);
  EXPECT_EQ(b[1], 0x50);
  EXPECT_EQ(Word(b, 2), 3);          // points
  EXPECT_EQ(Word(b, 3), 0);          // analog measurements per frame
  EXPECT_EQ(Word(b, 4), 5);          // first frame
  EXPECT_EQ(Word(b, 5), 8);          // last frame
  EXPECT_EQ(FloatAt(b, 12), -1.0f);  // words 7-8: scale, negative = float data
  const int data_start = Word(b, 9);
  EXPECT_EQ(Word(b, 10), 0);                // analog samples per frame
  EXPECT_FLOAT_EQ(FloatAt(b, 20), 59.94f);  // words 11-12
  EXPECT_EQ(Word(b, 150), 0x3039);
  // Parameter section at block 2 (byte 512): reserved 0x01, key 0x50, block count, Intel = 84.
  EXPECT_EQ(b[512], 0x01);
  EXPECT_EQ(b[513], 0x50);
  const int blocks = b[514];
  EXPECT_EQ(b[515], 84);
  EXPECT_EQ(data_start, 2 + blocks);
  // The first record is the POINT group: name length 5, a negative group id, "POINT".
  EXPECT_EQ(b[516], 5);
  EXPECT_LT(int8_t(b[517]), 0);
  EXPECT_EQ(std::string(b.begin() + 518, b.begin() + 523), "POINT");
  // 3D data: frame 0, point 0 at DATA_START: x, y, z, then the residual/camera word 0.
  const size_t at = size_t(data_start - 1) * 512;
  EXPECT_EQ(FloatAt(b, at), -30.0f);
  EXPECT_EQ(FloatAt(b, at + 8), 600.0f);
  EXPECT_EQ(FloatAt(b, at + 12), 0.0f);
  // 4 frames * 3 points * 16 bytes, padded to a block.
  EXPECT_EQ(b.size(), at + 512);
}

TEST(C3d, InvalidPointsGetResidualMinusOne) {
  TempDir dir;
  MarkerTrajectories t = Sample(2, 3);
  t.xyz[3] = std::nanf("");  // frame 0, point 1
  WriteC3d(dir.File("m.c3d"), t);
  const C3dFile c = ReadC3d(dir.File("m.c3d"));
  EXPECT_EQ(c.residual_words[1], -1.0f);
  EXPECT_TRUE(std::isnan(c.points.xyz[3]));
  EXPECT_EQ(c.residual_words[0], 0.0f);
}

TEST(C3d, MoreThan255PointsSpillIntoLabels2) {
  TempDir dir;
  const MarkerTrajectories t = Sample(300, 2);
  WriteC3d(dir.File("m.c3d"), t);
  const C3dFile c = ReadC3d(dir.File("m.c3d"));
  EXPECT_EQ(c.Parameter("POINT:LABELS").dimensions, (std::vector<int>{17, 255}));
  EXPECT_EQ(c.Parameter("POINT:LABELS2").Strings().size(), 45u);
  EXPECT_EQ(c.points.labels, t.labels);
  EXPECT_EQ(c.points.xyz, t.xyz);
}

TEST(C3d, RefusesBadInput) {
  TempDir dir;
  MarkerTrajectories t = Sample(2, 2);
  t.labels[1] = t.labels[0];
  EXPECT_THROW(WriteC3d(dir.File("a.c3d"), t), InvalidInput);
  t = Sample(2, 2);
  t.labels[0] = std::string(33, 'x');
  EXPECT_THROW(WriteC3d(dir.File("a.c3d"), t), InvalidInput);
  t = Sample(2, 2);
  t.xyz.pop_back();
  EXPECT_THROW(WriteC3d(dir.File("a.c3d"), t), InvalidInput);
  t = Sample(2, 2);
  t.frame_rate = 0;
  EXPECT_THROW(WriteC3d(dir.File("a.c3d"), t), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(dir.File("a.c3d")));

  std::ofstream(dir.File("not.c3d")) << std::string(600, 'x');
  EXPECT_THROW(ReadC3d(dir.File("not.c3d")), InvalidInput);
  EXPECT_THROW(ReadC3d(dir.File("missing.c3d")), IoError);
  // Truncated data.
  WriteC3d(dir.File("t.c3d"), Sample(2, 40));
  std::filesystem::resize_file(dir.File("t.c3d"), 3 * 512);
  EXPECT_THROW(ReadC3d(dir.File("t.c3d")), IoError);
}

}  // namespace
}  // namespace facecap
