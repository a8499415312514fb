// SIFT matching of a COLMAP database's features that gives the same matches every run, for the
// rig check (reconstruct/rig_check.h). COLMAP 3.8's CPU exhaustive_matcher searches FLANN kd-trees
// seeded from std::random_device, so its matches, the triangulation, the depth range taken
// from it and so every reconstruction after it changed from run to run; there is no
// CPU brute-force option. This matches every pair of images by brute force the way COLMAP's
// matcher defines a match (the angle between the uint8 descriptors, normalised to 512: ratio
// test, distance limit, cross check) and writes the matches as a list for `colmap
// matches_importer --match_type raw`, which verifies them geometrically as exhaustive_matcher
// would.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace facecap {

struct SiftMatchOptions {
  // A match's angle must be below this fraction of the second-best's (COLMAP's max_ratio).
  double max_ratio = 0.8;
  // ... and below this angle, radians (COLMAP's max_distance).
  double max_distance = 0.7;
  // Keep only matches that are each other's best in both directions (COLMAP's cross_check).
  bool cross_check = true;
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

struct ImagePairMatches {
  std::string image1, image2;                // image names, as in the database
  std::vector<std::pair<int, int>> matches;  // feature indices in image1, image2
};

// Matches every pair of images of the database (image id order, each pair once). Throws IoError
// when the database cannot be read, InvalidInput when its descriptors are not 128-byte SIFT.
std::vector<ImagePairMatches> MatchDatabaseFeatures(const std::string& database_path,
                                                    const SiftMatchOptions& options = {});

// Writes the pairs as COLMAP's raw match list ("NAME1 NAME2", one "i j" line per match, a blank
// line after each pair). Throws IoError.
void WriteMatchList(const std::string& path, const std::vector<ImagePairMatches>& pairs);

}  // namespace facecap
