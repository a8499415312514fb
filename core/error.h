// Typed errors of facecap. Every stage throws one of these with a message a user can act on
// ("frame 17 of cam02.avi is missing: the video has 16 frames"); the CLI catches them, prints
// one line and exits non-zero. No assert or abort is used for input checks.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace facecap {

// Base of every facecap error.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// The input (a file's content, an option, an argument) is invalid.
class InvalidInput : public Error {
 public:
  using Error::Error;
};

// A file could not be read or written.
class IoError : public Error {
 public:
  using Error::Error;
};

// A mesh's connectivity is unusable (non-manifold, mismatched between frames, ...).
class TopologyError : public Error {
 public:
  using Error::Error;
};

// An external program (COLMAP, ...) is missing or failed.
class ExternalToolError : public Error {
 public:
  using Error::Error;
};

// A number for an error message, with up to 10 significant digits ("0.3", "1e-12").
inline std::string FormatNumber(double value) {
  std::ostringstream out;
  out.precision(10);
  out << value;
  return out.str();
}

}  // namespace facecap
