// C3D writer and reader: a round trip of labels, rate, units, frames and values, and the byte
// layout the C3D user guide prescribes (checked on the raw bytes, not through our reader).
#include "export/c3d.h"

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

// ---------------------------------------------------------------------------------------------
// POINT:USED or POINT:DATA_START without data crashed (exit 139), a
// parameter offset pointing at itself looped at 3 GB, a 1-byte POINT:USED was read as 2 bytes,
// and frame rates 0, NaN and -30 were accepted. Files built byte by byte from the C3D user
// guide's layout, so that each fault is exactly the one named.

struct RawParameter {
  std::string name;
  int8_t type = 2;            // -1 char, 1 byte, 2 int16, 4 float
  std::vector<uint8_t> dims;  // empty: a scalar
  std::vector<uint8_t> data;
};

std::vector<uint8_t> Int16(int v) { return {uint8_t(v & 0xff), uint8_t((v >> 8) & 0xff)}; }
std::vector<uint8_t> Float32(float f) {
  std::vector<uint8_t> b(4);
  std::memcpy(b.data(), &f, 4);
  return b;
}

// A C3D file with the POINT group holding `parameters`, `points` points of float data over
// `frames` frames at 30 fps; `self_loop` makes the first parameter's offset point at itself.
std::vector<uint8_t> BuildC3d(const std::vector<RawParameter>& parameters, int points, int frames,
                              bool self_loop = false) {
  std::vector<uint8_t> file(512, 0);
  file[0] = 2;     // parameter section in block 2
  file[1] = 0x50;  // the C3D key
  auto put16 = [&](size_t at, int v) {
    file[at] = uint8_t(v & 0xff);
    file[at + 1] = uint8_t((v >> 8) & 0xff);
  };
  auto putf = [&](size_t at, float f) { std::memcpy(&file[at], &f, 4); };
  put16(2, points);
  put16(6, 1);       // first frame
  put16(8, frames);  // last frame
  putf(12, -1.0f);   // scale < 0: float data
  put16(16, 4);      // data in block 4
  putf(20, 30.0f);
  std::vector<uint8_t> section = {0, 0, 2, 84};  // 2 blocks, Intel
  auto group = [&](const std::string& name, int id) {
    section.push_back(uint8_t(name.size()));
    section.push_back(uint8_t(-id));
    section.insert(section.end(), name.begin(), name.end());
    const std::vector<uint8_t> offset = Int16(3);  // offset(2) + description length(1)
    section.insert(section.end(), offset.begin(), offset.end());
    section.push_back(0);
  };
  group("POINT", 1);
  for (size_t i = 0; i < parameters.size(); ++i) {
    const RawParameter& p = parameters[i];
    const size_t start = section.size();
    section.push_back(uint8_t(p.name.size()));
    section.push_back(1);
    section.insert(section.end(), p.name.begin(), p.name.end());
    const int record = 2 + 1 + 1 + int(p.dims.size()) + int(p.data.size()) + 1;
    const bool last = i + 1 == parameters.size();
    const int offset = self_loop && i == 0 ? -(2 + int(p.name.size())) : last ? 0 : record;
    const std::vector<uint8_t> o = Int16(offset);
    section.insert(section.end(), o.begin(), o.end());
    section.push_back(uint8_t(p.type));
    section.push_back(uint8_t(p.dims.size()));
    section.insert(section.end(), p.dims.begin(), p.dims.end());
    section.insert(section.end(), p.data.begin(), p.data.end());
    section.push_back(0);
    (void)start;
  }
  section.resize(1024, 0);
  file.insert(file.end(), section.begin(), section.end());
  for (int f = 0; f < frames; ++f) {
    for (int i = 0; i < points; ++i) {
      for (const float v : {float(i), float(f), 10.0f * float(i + f), 0.0f}) {
        const std::vector<uint8_t> b = Float32(v);
        file.insert(file.end(), b.begin(), b.end());
      }
    }
  }
  file.resize((file.size() + 511) / 512 * 512, 0);
  return file;
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

std::string ReadC3dError(const std::string& path) {
  try {
    ReadC3d(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(C3dHostile, TheBuiltFileReads) {
  TempDir dir;
  WriteBytes(dir.File("ok.c3d"), BuildC3d({{"USED", 2, {}, Int16(3)}}, 3, 4));
  const C3dFile c = ReadC3d(dir.File("ok.c3d"));
  EXPECT_EQ(c.points.labels.size(), 3u);
  EXPECT_EQ(c.points.num_frames, 4);
  EXPECT_FLOAT_EQ(c.points.xyz[(3 * 3 + 2) * 3 + 2], 50.0f);  // frame 3, point 2, z
}

TEST(C3dHostile, ParametersWithoutDataAreErrors) {
  TempDir dir;
  for (const char* name : {"USED", "DATA_START"}) {
    SCOPED_TRACE(name);
    WriteBytes(dir.File("x.c3d"), BuildC3d({{name, 2, {0}, {}}}, 3, 4));
    EXPECT_NE(ReadC3dError(dir.File("x.c3d")).find(std::string("POINT:") + name + " has no value"),
              std::string::npos)
        << ReadC3dError(dir.File("x.c3d"));
  }
}

TEST(C3dHostile, AnOffsetPointingBackIsAnError) {
  TempDir dir;
  WriteBytes(dir.File("loop.c3d"), BuildC3d({{"USED", 2, {}, Int16(3)}}, 3, 4, /*self_loop=*/true));
  EXPECT_NE(ReadC3dError(dir.File("loop.c3d")).find("points back"), std::string::npos)
      << ReadC3dError(dir.File("loop.c3d"));
}

TEST(C3dHostile, AOneBytePointUsedIsReadAsOneByte) {
  TempDir dir;
  // A 2-byte read of it reads past the parameter's data into the heap (the count is then
  // whatever byte lies there; the sanitizer build reports the over-read, scripts/sanitize.sh).
  WriteBytes(dir.File("byte.c3d"), BuildC3d({{"USED", 1, {}, {3}}, {"X", 1, {}, {1}}}, 3, 4));
  const C3dFile c = ReadC3d(dir.File("byte.c3d"));
  EXPECT_EQ(c.points.labels.size(), 3u);
}

TEST(C3dHostile, FrameRatesThatAreNotPositiveAreErrors) {
  TempDir dir;
  for (const float rate : {0.0f, std::nanf(""), -30.0f, INFINITY}) {
    SCOPED_TRACE(rate);
    WriteBytes(dir.File("rate.c3d"),
               BuildC3d({{"USED", 2, {}, Int16(3)}, {"RATE", 4, {}, Float32(rate)}}, 3, 4));
    EXPECT_NE(ReadC3dError(dir.File("rate.c3d")).find("frame rate"), std::string::npos)
        << ReadC3dError(dir.File("rate.c3d"));
  }
}

TEST(C3dHostile, TooManyDimensionsAreAnError) {
  TempDir dir;
  WriteBytes(
      dir.File("dims.c3d"),
      BuildC3d({{"USED", 2, {}, Int16(3)}, {"LABELS", -1, std::vector<uint8_t>(9, 2), {}}}, 3, 4));
  EXPECT_NE(ReadC3dError(dir.File("dims.c3d")).find("dimensions"), std::string::npos)
      << ReadC3dError(dir.File("dims.c3d"));
}

}  // namespace
}  // namespace facecap
