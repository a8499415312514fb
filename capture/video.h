// Video files of a capture session: writing the synthetic rig's footage and reading any camera's
// footage frame by frame, through OpenCV's videoio (FFmpeg backend). Frames are core Images
// (8-bit sRGB, R G B), whatever order the codec stores.
//
// Codecs written: FFV1 (lossless, the default: what a stereo pipeline should see), MJPG
// (lossy, small, what many machine-vision cameras deliver) and H.264 (FFmpeg's libx264 at its
// default rate factor 23, inter-frame coded: what consumer and broadcast cameras deliver), in
// an AVI container. Any codec the
// installed FFmpeg decodes can be read. MJPG is written at FFmpeg's default quantiser: OpenCV
// 4.6's FFmpeg backend ignores VIDEOWRITER_PROP_QUALITY (refused as an open parameter, without
// effect when set afterwards: measured, the file size does not change), so there is no quality
// option; on a noisy test frame it gives about 35 dB PSNR.
#pragma once

#include <memory>
#include <string>

#include "core/image.h"

namespace facecap {

enum class VideoCodec { kFfv1, kMjpg, kH264 };
// "ffv1" / "mjpg" / "h264".
std::string ToString(VideoCodec codec);
// Parses "ffv1", "mjpg" or "h264" (case-insensitive); throws InvalidInput naming the accepted values.
VideoCodec ParseVideoCodec(const std::string& name);

struct VideoInfo {
  int width = 0;
  int height = 0;
  // The frame count the container reports (exact for the AVI files facecap writes; VideoReader
  // checks it while reading).
  int frame_count = 0;
  double frames_per_second = 0.0;
  // The four-character code of the codec, e.g. "FFV1".
  std::string fourcc;
};

// Opens `path` and reads its header. Throws IoError when the file is missing, or cannot be opened
// or decoded (naming the file and what to do), InvalidInput when it reports no frames or no size.
VideoInfo ProbeVideo(const std::string& path);

// Writes a video under a temporary name beside `path` and renames it on Close(): a writer that is
// destroyed without Close() (an exception, an interrupted run) leaves no file at `path`.
class VideoWriter {
 public:
  // Throws InvalidInput for a size outside [16, 16384] or odd (MJPG needs even sizes) or a rate
  // that is not positive; IoError when the file cannot be created (a missing folder, a codec the
  // FFmpeg build lacks).
  VideoWriter(const std::string& path, int width, int height, double frames_per_second,
              VideoCodec codec = VideoCodec::kFfv1);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  // Appends one frame. Throws InvalidInput when its size differs from the video's, IoError after
  // Close().
  void Write(const Image& frame);
  // Finishes the file and renames it to `path` (replacing an existing file). Throws IoError when
  // no frame was written or the rename fails.
  void Close();
  int frames_written() const;
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads a video's frames in order.
class VideoReader {
 public:
  // Throws as ProbeVideo.
  explicit VideoReader(const std::string& path);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  const VideoInfo& info() const;
  // The index of the frame the next Read() returns.
  int position() const;
  // Reads the next frame into `frame`; returns false after the last one. Throws IoError when the
  // stream ends before the frame count the header reports or a frame has another size (a
  // truncated or corrupt file), naming the file and the frame.
  bool Read(Image* frame);
  // Skips to frame `index` (by reading: exact for every codec). Throws InvalidInput for an index
  // outside [position(), frame_count] and IoError as Read().
  void SkipTo(int index);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facecap
