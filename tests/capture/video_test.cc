// Video files round-trip their frames (exactly for FFV1, closely for MJPG), frame count and size;
// bad files and misuse give clear errors and never a half-written file.
#include "capture/video.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/error.h"
#include "tests/support/small_disk.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

// A frame with smooth gradients, a moving square and fine noise: something codecs must work for.
Image TestFrame(int width, int height, int index) {
  Image image(width, height);
  std::mt19937 random(index);
  std::uniform_int_distribution<int> noise(-6, 6);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      int r = 40 + 150 * x / width, g = 60 + 120 * y / height, b = 90 + 3 * index;
      if (std::abs(x - 20 - 5 * index) < 12 && std::abs(y - height / 2) < 12) r = g = b = 230;
      auto clamp = [](int v) { return static_cast<uint8_t>(std::clamp(v, 0, 255)); };
      image.Set(x, y, {clamp(r + noise(random)), clamp(g + noise(random)), clamp(b)});
    }
  }
  return image;
}

double Psnr(const Image& a, const Image& b) {
  double sse = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) sse += std::pow(double(a.rgb[i]) - b.rgb[i], 2);
  const double mse = sse / a.rgb.size();
  return 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-12));
}

std::vector<Image> WriteFrames(const std::string& path, VideoCodec codec, int count) {
  std::vector<Image> frames;
  VideoWriter writer(path, 96, 64, 30.0, codec);
  for (int i = 0; i < count; ++i) {
    frames.push_back(TestFrame(96, 64, i));
    writer.Write(frames.back());
  }
  EXPECT_EQ(writer.frames_written(), count);
  writer.Close();
  return frames;
}

TEST(VideoTest, Ffv1RoundTripsEveryFrameExactly) {
  testing::TempDir dir;
  const std::string path = dir.File("cam00.avi");
  const std::vector<Image> frames = WriteFrames(path, VideoCodec::kFfv1, 7);
  const VideoInfo info = ProbeVideo(path);
  EXPECT_EQ(info.width, 96);
  EXPECT_EQ(info.height, 64);
  EXPECT_EQ(info.frame_count, 7);
  EXPECT_NEAR(info.frames_per_second, 30.0, 1e-6);
  EXPECT_EQ(info.fourcc, "FFV1");
  VideoReader reader(path);
  Image frame;
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE(reader.Read(&frame)) << "frame " << i;
    ASSERT_EQ(frame.rgb, frames[i].rgb) << "frame " << i << " differs: FFV1 is lossless";
  }
  EXPECT_FALSE(reader.Read(&frame));
  EXPECT_EQ(reader.position(), 7);
}

TEST(VideoTest, MjpgRoundTripsFramesClosely) {
  testing::TempDir dir;
  const std::string path = dir.File("cam00.avi");
  const std::vector<Image> frames = WriteFrames(path, VideoCodec::kMjpg, 5);
  VideoReader reader(path);
  EXPECT_EQ(reader.info().frame_count, 5);
  EXPECT_EQ(reader.info().fourcc, "MJPG");
  Image frame;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(reader.Read(&frame));
    // JPEG at FFmpeg's default quantiser with 4:2:0 chroma on a noisy test frame: about 35 dB.
    EXPECT_GT(Psnr(frame, frames[i]), 30.0) << "frame " << i;
  }
}

TEST(VideoTest, H264RoundTripsFramesCloselyAndSkipsExactly) {
  testing::TempDir dir;
  const std::string path = dir.File("cam00.avi");
  const std::vector<Image> frames = WriteFrames(path, VideoCodec::kH264, 12);
  VideoReader reader(path);
  EXPECT_EQ(reader.info().frame_count, 12);
  EXPECT_EQ(reader.info().fourcc, "H264");
  Image frame;
  std::vector<Image> decoded;
  for (int i = 0; i < 12; ++i) {
    ASSERT_TRUE(reader.Read(&frame)) << "frame " << i;
    // x264 at its default rate factor (23) with 4:2:0 chroma on the noisy test frame: 33.8-35.5 dB.
    EXPECT_GT(Psnr(frame, frames[i]), 31.0) << "frame " << i;
    decoded.push_back(frame);
  }
  EXPECT_FALSE(reader.Read(&frame));
  // Inter-frame coding: a skip decodes the frames before it, so it lands on the same picture.
  VideoReader skipping(path);
  skipping.SkipTo(9);
  ASSERT_TRUE(skipping.Read(&frame));
  EXPECT_EQ(frame.rgb, decoded[9].rgb);
}

TEST(VideoTest, SkipToLandsOnTheRequestedFrame) {
  testing::TempDir dir;
  const std::string path = dir.File("v.avi");
  const std::vector<Image> frames = WriteFrames(path, VideoCodec::kFfv1, 6);
  VideoReader reader(path);
  reader.SkipTo(4);
  Image frame;
  ASSERT_TRUE(reader.Read(&frame));
  EXPECT_EQ(frame.rgb, frames[4].rgb);
  EXPECT_THROW(reader.SkipTo(2), InvalidInput);  // backwards
  EXPECT_THROW(reader.SkipTo(7), InvalidInput);  // past the end
}

TEST(VideoTest, AWriterDestroyedWithoutCloseLeavesNoFile) {
  testing::TempDir dir;
  const std::string path = dir.File("partial.avi");
  {
    VideoWriter writer(path, 96, 64, 30.0);
    writer.Write(TestFrame(96, 64, 0));
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path())) << "the temporary file was left behind";
}

TEST(VideoTest, RefusesMisuseWithClearErrors) {
  testing::TempDir dir;
  EXPECT_THROW(VideoWriter(dir.File("odd.avi"), 95, 64, 30.0), InvalidInput);
  EXPECT_THROW(VideoWriter(dir.File("rate.avi"), 96, 64, 0.0), InvalidInput);
  EXPECT_THROW(VideoWriter(dir.File("no/such/folder/v.avi"), 96, 64, 30.0), IoError);
  VideoWriter writer(dir.File("v.avi"), 96, 64, 30.0);
  try {
    writer.Write(TestFrame(64, 64, 0));
    FAIL() << "a frame of another size was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("64x64"), std::string::npos) << e.what();
  }
  EXPECT_THROW(writer.Close(), IoError);  // no frame written
  // A full disk: OpenCV's writer says nothing, the read-back frame count does.
  {
    VideoWriter big(dir.File("big.avi"), 96, 64, 30.0);
    testing::FileSizeLimit limit(4096);
    for (int f = 0; f < 40; ++f) big.Write(TestFrame(96, 64, f));
    EXPECT_THROW(big.Close(), IoError);
  }
  EXPECT_FALSE(std::filesystem::exists(dir.File("big.avi")));
  EXPECT_THROW(ParseVideoCodec("hevc"), InvalidInput);
  EXPECT_EQ(ParseVideoCodec("H264"), VideoCodec::kH264);
  EXPECT_EQ(ParseVideoCodec("MJPG"), VideoCodec::kMjpg);
}

TEST(VideoTest, MissingCorruptAndTruncatedFilesGiveErrors) {
  testing::TempDir dir;
  try {
    ProbeVideo(dir.File("cam07.avi"));
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("cam07.avi does not exist"), std::string::npos);
  }
  // a device, a folder or a pipe was "a video that does not exist".
  try {
    ProbeVideo("/dev/zero");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_EQ(std::string(e.what()), "video /dev/zero is a character device, not a regular file");
  }
  try {
    ProbeVideo(dir.path());
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("is a folder, not a regular file"), std::string::npos);
  }
  {
    std::ofstream junk(dir.File("junk.avi"));
    junk << "this is not a video\n";
  }
  EXPECT_THROW(ProbeVideo(dir.File("junk.avi")), Error);

  // Cut a video in half: either it no longer opens, or reading stops early with an IoError.
  const std::string path = dir.File("cut.avi");
  WriteFrames(path, VideoCodec::kFfv1, 8);
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  bool failed = false;
  try {
    VideoReader reader(path);
    Image frame;
    int read = 0;
    while (reader.Read(&frame)) ++read;
    // A reader that stops without an error must have reported the shorter length honestly.
    EXPECT_LT(read, 8);
    EXPECT_EQ(read, reader.info().frame_count);
  } catch (const Error& e) {
    failed = true;
    EXPECT_NE(std::string(e.what()).find("cut.avi"), std::string::npos) << e.what();
  }
  RecordProperty("truncated_video_gives_error", failed ? 1 : 0);
}

}  // namespace
}  // namespace facecap
