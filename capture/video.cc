#include "capture/video.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <system_error>

#include "core/error.h"
#include "core/files.h"

namespace facecap {

std::string ToString(VideoCodec codec) {
  switch (codec) {
    case VideoCodec::kFfv1: return "ffv1";
    case VideoCodec::kMjpg: return "mjpg";
    case VideoCodec::kH264: return "h264";
  }
  return "?";
}

VideoCodec ParseVideoCodec(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "ffv1") return VideoCodec::kFfv1;
  if (lower == "mjpg" || lower == "mjpeg") return VideoCodec::kMjpg;
  if (lower == "h264" || lower == "avc") return VideoCodec::kH264;
  throw InvalidInput("unknown video codec '" + name + "' (accepted: ffv1, mjpg, h264)");
}

namespace {

std::string FourccToString(double value) {
  const int code = static_cast<int>(value);
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((code >> (8 * i)) & 0xff);
    s += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  }
  return s;
}

// Opens a capture with the FFmpeg backend and reads its header.
VideoInfo OpenCapture(const std::string& path, cv::VideoCapture* capture) {
  RequireRegularFile(path, "video");
  if (!capture->open(path, cv::CAP_FFMPEG) || !capture->isOpened()) {
    throw IoError("video " + path +
                  " cannot be opened: not a video, or a codec OpenCV's FFmpeg cannot decode");
  }
  VideoInfo info;
  info.width = static_cast<int>(capture->get(cv::CAP_PROP_FRAME_WIDTH));
  info.height = static_cast<int>(capture->get(cv::CAP_PROP_FRAME_HEIGHT));
  info.frame_count = static_cast<int>(capture->get(cv::CAP_PROP_FRAME_COUNT));
  info.frames_per_second = capture->get(cv::CAP_PROP_FPS);
  info.fourcc = FourccToString(capture->get(cv::CAP_PROP_FOURCC));
  if (info.width <= 0 || info.height <= 0) {
    throw InvalidInput("video " + path + " reports no frame size");
  }
  if (info.frame_count <= 0) throw InvalidInput("video " + path + " has no frames");
  return info;
}

}  // namespace

VideoInfo ProbeVideo(const std::string& path) {
  cv::VideoCapture capture;
  return OpenCapture(path, &capture);
}

struct VideoWriter::Impl {
  std::string path;
  std::string tmp_path;
  int width = 0;
  int height = 0;
  int frames = 0;
  bool closed = false;
  cv::VideoWriter writer;
  cv::Mat bgr;
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, double frames_per_second,
                         VideoCodec codec)
    : impl_(std::make_unique<Impl>()) {
  if (width < 16 || height < 16 || width > 16384 || height > 16384 || width % 2 || height % 2) {
    throw InvalidInput("video " + path + ": frame size " + std::to_string(width) + "x" +
                       std::to_string(height) + " must be even and within 16..16384");
  }
  if (!(frames_per_second > 0) || !std::isfinite(frames_per_second)) {
    throw InvalidInput("video " + path + ": frame rate must be positive, got " +
                       FormatNumber(frames_per_second));
  }
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
    throw IoError("cannot write video " + path + ": folder " + parent.string() +
                  " does not exist");
  }
  impl_->path = path;
  impl_->tmp_path = TemporaryPathFor(path);
  impl_->width = width;
  impl_->height = height;
  const int fourcc = codec == VideoCodec::kFfv1   ? cv::VideoWriter::fourcc('F', 'F', 'V', '1')
                     : codec == VideoCodec::kMjpg ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                                  : cv::VideoWriter::fourcc('H', '2', '6', '4');
  if (!impl_->writer.open(impl_->tmp_path, cv::CAP_FFMPEG, fourcc, frames_per_second,
                          cv::Size(width, height)) ||
      !impl_->writer.isOpened()) {
    std::filesystem::remove(impl_->tmp_path, ec);
    throw IoError("cannot write video " + path + " with codec " + ToString(codec) +
                  " (OpenCV's FFmpeg backend refused it)");
  }
}

VideoWriter::~VideoWriter() {
  if (impl_ && !impl_->closed) {
    impl_->writer.release();
    std::error_code ec;
    std::filesystem::remove(impl_->tmp_path, ec);
  }
}

void VideoWriter::Write(const Image& frame) {
  if (impl_->closed) throw IoError("video " + impl_->path + " is already closed");
  if (frame.width != impl_->width || frame.height != impl_->height ||
      frame.rgb.size() != static_cast<size_t>(frame.width) * frame.height * 3) {
    throw InvalidInput("video " + impl_->path + ": frame " + std::to_string(impl_->frames) +
                       " is " + std::to_string(frame.width) + "x" + std::to_string(frame.height) +
                       ", the video is " + std::to_string(impl_->width) + "x" +
                       std::to_string(impl_->height));
  }
  const cv::Mat rgb(frame.height, frame.width, CV_8UC3, const_cast<uint8_t*>(frame.rgb.data()));
  cv::cvtColor(rgb, impl_->bgr, cv::COLOR_RGB2BGR);
  impl_->writer.write(impl_->bgr);
  ++impl_->frames;
}

void VideoWriter::Close() {
  if (impl_->closed) return;
  if (impl_->frames == 0) throw IoError("video " + impl_->path + ": no frame was written");
  impl_->writer.release();
  // OpenCV's FFmpeg writer does not report failed writes (a full disk gives a truncated file and
  // no error): the file is read back, its frame count checked, before it takes its name.
  try {
    WriteAtomicallyViaPath(impl_->path, [&](const std::string& tmp) {
      std::error_code ec;
      std::filesystem::rename(impl_->tmp_path, tmp, ec);
      if (ec) throw IoError("cannot write video " + impl_->path + ": " + ec.message());
      cv::VideoCapture check;
      const bool opened = check.open(tmp, cv::CAP_FFMPEG) && check.isOpened();
      const int frames = opened ? static_cast<int>(check.get(cv::CAP_PROP_FRAME_COUNT)) : 0;
      if (frames != impl_->frames) {
        throw IoError("cannot write video " + impl_->path + ": " + std::to_string(impl_->frames) +
                      " frames were written, the file holds " + std::to_string(frames) +
                      " (is the disk full?)");
      }
    });
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(impl_->tmp_path, ignored);
    impl_->closed = true;
    throw;
  }
  impl_->closed = true;
}

int VideoWriter::frames_written() const { return impl_->frames; }
const std::string& VideoWriter::path() const { return impl_->path; }

struct VideoReader::Impl {
  std::string path;
  VideoInfo info;
  int position = 0;
  cv::VideoCapture capture;
  cv::Mat bgr;
};

VideoReader::VideoReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->info = OpenCapture(path, &impl_->capture);
}

VideoReader::~VideoReader() = default;

const VideoInfo& VideoReader::info() const { return impl_->info; }
int VideoReader::position() const { return impl_->position; }

bool VideoReader::Read(Image* frame) {
  if (impl_->position >= impl_->info.frame_count) return false;
  if (!impl_->capture.read(impl_->bgr) || impl_->bgr.empty()) {
    throw IoError("video " + impl_->path + " ends at frame " + std::to_string(impl_->position) +
                  ", its header promises " + std::to_string(impl_->info.frame_count) +
                  " frames (a truncated or corrupt file)");
  }
  if (impl_->bgr.cols != impl_->info.width || impl_->bgr.rows != impl_->info.height ||
      impl_->bgr.type() != CV_8UC3) {
    throw IoError("video " + impl_->path + ": frame " + std::to_string(impl_->position) +
                  " is not " + std::to_string(impl_->info.width) + "x" +
                  std::to_string(impl_->info.height) + " 8-bit colour");
  }
  frame->width = impl_->bgr.cols;
  frame->height = impl_->bgr.rows;
  frame->rgb.resize(static_cast<size_t>(frame->width) * frame->height * 3);
  cv::Mat rgb(frame->height, frame->width, CV_8UC3, frame->rgb.data());
  cv::cvtColor(impl_->bgr, rgb, cv::COLOR_BGR2RGB);
  ++impl_->position;
  return true;
}

void VideoReader::SkipTo(int index) {
  if (index < impl_->position || index > impl_->info.frame_count) {
    throw InvalidInput("video " + impl_->path + ": cannot skip to frame " + std::to_string(index) +
                       " from frame " + std::to_string(impl_->position) + " (it has " +
                       std::to_string(impl_->info.frame_count) + " frames)");
  }
  while (impl_->position < index) {
    if (!impl_->capture.grab()) {
      throw IoError("video " + impl_->path + " ends at frame " +
                    std::to_string(impl_->position) + ", its header promises " +
                    std::to_string(impl_->info.frame_count) + " frames");
    }
    ++impl_->position;
  }
}

}  // namespace facecap
