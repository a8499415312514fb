// Reading JSON that facecap did not necessarily write (landmarks.json, feature_points.json, the
// stage outputs a later stage reads) strictly: nesting at most 64 levels (deeper input is
// refused before the parser sees it), duplicate keys refused (a parser would keep one silently),
// numbers beyond double's range refused; every error is one InvalidInput line naming the file.
// Include only in .cc files: it brings in nlohmann/json.
#pragma once

#include <istream>
#include <nlohmann/json.hpp>
#include <string>

namespace facecap {

// Parses `text` as the content of `path`. Throws InvalidInput.
nlohmann::json ParseJsonText(const std::string& text, const std::string& path, int max_depth = 64);

// Reads the rest of `in` and parses it. Throws InvalidInput.
nlohmann::json ParseJsonChecked(std::istream& in, const std::string& path, int max_depth = 64);

// Reads and parses a file; `what` names it in errors ("landmarks file"). Throws IoError when it
// is missing or not a regular file, InvalidInput when it is not valid JSON.
nlohmann::json ReadJsonFile(const std::string& path, const std::string& what);

// Timings. A stage's figures are the same for the same inputs and options, its timings are not:
// they go to a file of their own beside the figures (X.json -> X.timings.json), so that every
// other output can be compared byte for byte between two runs (a resumed run against an
// uninterrupted one). The timings are every member named "seconds" or "timings_s", at any depth,
// and every entry of a "goals" list whose "unit" is "s".
//
// Moves the timings out of `doc` and returns them, at the same places (objects keep only the
// members that held timings; arrays keep their length, null where nothing moved; goals go to a
// top-level "goals" list). Null when `doc` has none.
nlohmann::json SplitTimings(nlohmann::json* doc);

// The inverse, for readers of both (the report): timings merged back into `doc`.
void MergeTimings(nlohmann::json* doc, const nlohmann::json& timings);

// "dir/X.json" -> "dir/X.timings.json".
std::string TimingsPathFor(const std::string& json_path);

// Writes `doc` without its timings to `path` (dump(indent)) and the timings, when it has any, to
// TimingsPathFor(path). Both atomically. Throws IoError.
void WriteJsonWithTimings(const std::string& path, nlohmann::json doc, int indent);

}  // namespace facecap
