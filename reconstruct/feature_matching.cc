#include "reconstruct/feature_matching.h"

#include <sqlite3.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "core/error.h"
#include "core/files.h"
#include "core/log.h"

namespace facecap {
namespace {

struct ImageFeatures {
  int id = 0;
  std::string name;
  Eigen::MatrixXf descriptors;  // rows x 128, the uint8 values as floats
};

std::vector<ImageFeatures> ReadDescriptors(const std::string& path) {
  RequireRegularFile(path, "COLMAP database");
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    const std::string message = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw IoError("cannot read the COLMAP database " + path + ": " + message);
  }
  sqlite3_stmt* query = nullptr;
  const char* sql =
      "SELECT images.image_id, images.name, descriptors.rows, descriptors.cols, descriptors.data "
      "FROM images JOIN descriptors ON images.image_id = descriptors.image_id "
      "ORDER BY images.image_id";
  if (sqlite3_prepare_v2(db, sql, -1, &query, nullptr) != SQLITE_OK) {
    const std::string message = sqlite3_errmsg(db);
    sqlite3_close(db);
    throw IoError("cannot read the COLMAP database " + path + ": " + message);
  }
  std::vector<ImageFeatures> images;
  int step;
  while ((step = sqlite3_step(query)) == SQLITE_ROW) {
    ImageFeatures image;
    image.id = sqlite3_column_int(query, 0);
    const unsigned char* name = sqlite3_column_text(query, 1);
    image.name = name ? reinterpret_cast<const char*>(name) : "";
    const int rows = sqlite3_column_int(query, 2), cols = sqlite3_column_int(query, 3);
    const auto* data = static_cast<const uint8_t*>(sqlite3_column_blob(query, 4));
    const int bytes = sqlite3_column_bytes(query, 4);
    if (cols != 128 || rows < 0 || bytes != rows * cols || (rows > 0 && data == nullptr)) {
      sqlite3_finalize(query);
      sqlite3_close(db);
      throw InvalidInput(path + ": image " + image.name + " has " + std::to_string(rows) + " x " +
                         std::to_string(cols) + " descriptors in " + std::to_string(bytes) +
                         " bytes (128-byte SIFT expected)");
    }
    image.descriptors.resize(rows, 128);
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < 128; ++c) image.descriptors(r, c) = data[size_t(r) * 128 + size_t(c)];
    }
    images.push_back(std::move(image));
  }
  const std::string message = sqlite3_errmsg(db);
  sqlite3_finalize(query);
  sqlite3_close(db);
  if (step != SQLITE_DONE)
    throw IoError("cannot read the COLMAP database " + path + ": " + message);
  return images;
}

// For each row of `dots` (or column, `by_column`), the index of its best match that passes the
// distance and ratio tests, or -1. The dots are exact: integers below 2^24 (128 x 255^2).
std::vector<int> BestMatches(const Eigen::MatrixXf& dots, bool by_column,
                             const SiftMatchOptions& options) {
  constexpr double kNorm = 1.0 / (512.0 * 512.0);  // COLMAP's descriptors have norm ~512
  const Eigen::Index n = by_column ? dots.cols() : dots.rows();
  const Eigen::Index m = by_column ? dots.rows() : dots.cols();
  std::vector<int> best(static_cast<size_t>(n), -1);
  for (Eigen::Index i = 0; i < n; ++i) {
    float first = -1, second = -1;
    Eigen::Index at = -1;
    for (Eigen::Index j = 0; j < m; ++j) {
      const float dot = by_column ? dots(j, i) : dots(i, j);
      if (dot > first) {
        second = first;
        first = dot;
        at = j;
      } else if (dot > second) {
        second = dot;
      }
    }
    if (at < 0 || first <= 0) continue;
    const double angle1 = std::acos(std::min(kNorm * first, 1.0));
    if (angle1 > options.max_distance) continue;
    const double angle2 = second > 0 ? std::acos(std::min(kNorm * second, 1.0)) : M_PI / 2;
    if (angle1 >= options.max_ratio * angle2) continue;
    best[static_cast<size_t>(i)] = static_cast<int>(at);
  }
  return best;
}

}  // namespace

void SiftMatchOptions::Check() const {
  if (!(max_ratio > 0 && max_ratio <= 1)) {
    throw InvalidInput("SiftMatchOptions.max_ratio must be in (0, 1], got " +
                       FormatNumber(max_ratio));
  }
  if (!(max_distance > 0 && max_distance <= M_PI)) {
    throw InvalidInput("SiftMatchOptions.max_distance must be in (0, pi], got " +
                       FormatNumber(max_distance));
  }
}

std::vector<ImagePairMatches> MatchDatabaseFeatures(const std::string& database_path,
                                                    const SiftMatchOptions& options) {
  options.Check();
  const std::vector<ImageFeatures> images = ReadDescriptors(database_path);
  std::vector<ImagePairMatches> pairs;
  for (size_t a = 0; a < images.size(); ++a) {
    for (size_t b = a + 1; b < images.size(); ++b) {
      ImagePairMatches pair;
      pair.image1 = images[a].name;
      pair.image2 = images[b].name;
      const Eigen::MatrixXf dots = images[a].descriptors * images[b].descriptors.transpose();
      const std::vector<int> forward = BestMatches(dots, false, options);
      const std::vector<int> backward =
          options.cross_check ? BestMatches(dots, true, options) : std::vector<int>();
      for (size_t i = 0; i < forward.size(); ++i) {
        const int j = forward[i];
        if (j < 0) continue;
        if (options.cross_check && backward[static_cast<size_t>(j)] != static_cast<int>(i))
          continue;
        pair.matches.emplace_back(static_cast<int>(i), j);
      }
      LogVerbose("matching " + pair.image1 + " - " + pair.image2 + ": " +
                 std::to_string(images[a].descriptors.rows()) + " x " +
                 std::to_string(images[b].descriptors.rows()) + " features, " +
                 std::to_string(pair.matches.size()) + " matches");
      pairs.push_back(std::move(pair));
    }
  }
  return pairs;
}

void WriteMatchList(const std::string& path, const std::vector<ImagePairMatches>& pairs) {
  std::ostringstream text;
  for (const ImagePairMatches& p : pairs) {
    text << p.image1 << " " << p.image2 << "\n";
    for (const auto& [i, j] : p.matches) text << i << " " << j << "\n";
    text << "\n";
  }
  WriteTextAtomically(path, text.str());
}

}  // namespace facecap
