// C3D files (the motion-capture standard: c3d.org, "The C3D File Format User Guide") for
// feature-point trajectories, written and read by facecap itself (Debian has no C3D library).
//
// What facecap writes (Intel byte order, IEEE float data, one 3D frame per sequence frame, no
// analog data):
//   block 1        the header: word 1 = parameter block (2) and the key 0x50, word 2 = points,
//                  word 3 = analog measurements per frame (0), words 4-5 = first and last frame
//                  (1-based), word 6 = maximum interpolation gap (0), words 7-8 = POINT:SCALE
//                  (float, negative: the data are floats), word 9 = DATA_START, word 10 = analog
//                  samples per frame (0), words 11-12 = frame rate (float, Hz), word 150 = 0x3039
//                  (4-character event labels), no events;
//   block 2...     the parameter section: bytes 1-2 = 0x01 0x50, byte 3 = number of parameter
//                  blocks, byte 4 = processor type 84 (83 + 1: Intel); then the groups POINT
//                  (USED, FRAMES, SCALE, RATE, DATA_START, UNITS, LABELS, DESCRIPTIONS, with
//                  LABELS2, DESCRIPTIONS2, ... for every further 255 points), ANALOG (USED 0,
//                  RATE) and TRIAL (ACTUAL_START_FIELD, ACTUAL_END_FIELD, CAMERA_RATE), and a
//                  MANUFACTURER group (COMPANY, SOFTWARE);
//   DATA_START...  per frame, per point: X, Y, Z (float32, in POINT:UNITS) and a fourth float
//                  that holds a 16-bit integer: high byte = camera mask, low byte = residual /
//                  |POINT:SCALE|; facecap writes 0 (valid, computed rather than measured by
//                  cameras) or -1 (the point is invalid in this frame: X, Y, Z are 0).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace facecap {

// Feature-point trajectories, the content of a C3D file facecap writes.
struct MarkerTrajectories {
  std::vector<std::string> labels;        // one per point, unique; at most 32 characters
  std::vector<std::string> descriptions;  // empty, or one per point
  std::string units = "mm";               // POINT:UNITS
  float frame_rate = 30.0f;               // Hz
  int first_frame = 1;                    // the header's first frame number (1-based)
  int num_frames = 0;
  // num_frames * labels.size() * 3, frame-major (frame, point, xyz), in `units`. A non-finite
  // coordinate marks the point invalid in that frame (residual word -1).
  std::vector<float> xyz;

  int num_points() const { return static_cast<int>(labels.size()); }
  // Throws InvalidInput naming the problem (sizes, label length and uniqueness, frame count
  // beyond the header's 16-bit fields, rate not positive).
  void Check() const;
};

// Writes a C3D file atomically. Throws InvalidInput (MarkerTrajectories::Check) or IoError.
void WriteC3d(const std::string& path, const MarkerTrajectories& trajectories);

// One parameter of a C3D file as read back: type -1 (char), 1 (byte), 2 (int16), 4 (float).
struct C3dParameter {
  int type = 0;
  std::vector<int> dimensions;
  std::vector<uint8_t> data;  // raw bytes, Intel order
  std::string description;

  std::vector<std::string> Strings() const;  // a char array [length, count] as trimmed strings
  std::string String() const;                // a char parameter as one trimmed string
  std::vector<int> Ints() const;             // int16 (or byte) values
  std::vector<float> Floats() const;         // float values
};

// A C3D file as read by ReadC3d: the header words, the parameters by "GROUP:NAME", the points.
struct C3dFile {
  // The header block.
  int parameter_block = 0;   // word 1, byte 1
  int header_key = 0;        // word 1, byte 2 (0x50)
  int num_points = 0;        // word 2
  int analog_per_frame = 0;  // word 3
  int first_frame = 0;       // word 4
  int last_frame = 0;        // word 5
  int max_gap = 0;           // word 6
  float scale = 0;           // words 7-8
  int data_start = 0;        // word 9
  int analog_samples = 0;    // word 10
  float frame_rate = 0;      // words 11-12
  int event_label_key = 0;   // word 150
  // The parameter section's first four bytes.
  int parameter_bytes[4] = {0, 0, 0, 0};
  std::map<std::string, C3dParameter> parameters;  // "POINT:LABELS", ...
  std::map<std::string, std::string> group_descriptions;
  // Labels (POINT:LABELS, LABELS2, ...), units, rate (POINT:RATE) and the points: xyz as written,
  // residual words per frame and point (num_frames * num_points).
  MarkerTrajectories points;
  std::vector<float> residual_words;

  const C3dParameter& Parameter(const std::string& group_colon_name) const;  // throws InvalidInput
  bool HasParameter(const std::string& group_colon_name) const {
    return parameters.count(group_colon_name) > 0;
  }
};

// Reads an Intel-format C3D file with float or integer 3D data (analog data are skipped). Throws
// IoError (missing, truncated) or InvalidInput (not a C3D file, another processor type, a
// parameter section that does not parse), naming the file.
C3dFile ReadC3d(const std::string& path);

}  // namespace facecap
