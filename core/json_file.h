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

}  // namespace facecap
