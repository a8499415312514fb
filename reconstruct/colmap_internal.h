// Helpers that the sources of the COLMAP driver (colmap_runner.cc, colmap_model.cc, rig_check.cc,
// colmap_dense.cc) have in common: how numbers are written into COLMAP's files and options, folder
// and file helpers that throw IoError, the mean of a list and the quaternion of a rotation.
// Internal to reconstruct/: only reconstruct/*.cc include it, never a header.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "core/error.h"
#include "core/files.h"

namespace facecap::colmap_internal {

// %.17g: reading the text gives back the identical double.
inline std::string Exact(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.17g", value);
  return buffer;
}

// A number as the value of a COLMAP option: exactly, as Exact.
inline std::string Num(double value) { return Exact(value); }

inline std::string Short(double value, int digits = 3) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

inline void MakeDirectories(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec || !std::filesystem::is_directory(path)) {
    throw IoError("cannot create folder " + path + ": " + (ec ? ec.message() : "not a folder"));
  }
}

inline void RemovePath(const std::string& path) {
  std::error_code ec;
  std::filesystem::remove_all(path, ec);
  if (ec) throw IoError("cannot remove " + path + ": " + ec.message());
}

// Writes `text` to `path` atomically.
inline void WriteTextFile(const std::string& path, const std::string& text) {
  WriteTextAtomically(path, text);
}

inline std::string Trim(const std::string& s) {
  const size_t begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return "";
  const size_t end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

inline double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double sum = 0.0;
  for (const double v : values) sum += v;
  return sum / values.size();
}

// COLMAP's qvec (qw, qx, qy, qz) of a rotation matrix, with qw >= 0.
inline Eigen::Vector4d QuaternionOf(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
}

}  // namespace facecap::colmap_internal
