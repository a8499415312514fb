#include "core/json_file.h"

#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "core/files.h"

namespace facecap {

nlohmann::json ParseJsonText(const std::string& text, const std::string& path, int max_depth) {
  // Depth first, outside strings: nlohmann's parser and destructor hold up, but what reads the
  // document afterwards (dump, copies) recurses.
  int depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        throw InvalidInput(path + ": JSON nested deeper than " + std::to_string(max_depth) +
                           " levels");
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  std::vector<std::set<std::string>> keys;
  std::string duplicate;
  const nlohmann::json::parser_callback_t check = [&](int, nlohmann::json::parse_event_t event,
                                                      nlohmann::json& parsed) {
    switch (event) {
      case nlohmann::json::parse_event_t::object_start:
        keys.emplace_back();
        break;
      case nlohmann::json::parse_event_t::object_end:
        if (!keys.empty()) keys.pop_back();
        break;
      case nlohmann::json::parse_event_t::key:
        if (!keys.empty() && !keys.back().insert(parsed.get<std::string>()).second &&
            duplicate.empty()) {
          duplicate = parsed.get<std::string>();
        }
        break;
      default:
        break;
    }
    return true;
  };
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text, check);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  if (!duplicate.empty()) {
    throw InvalidInput(path + ": the key \"" + duplicate + "\" appears twice in one object");
  }
  return doc;
}

nlohmann::json ParseJsonChecked(std::istream& in, const std::string& path, int max_depth) {
  std::ostringstream text;
  text << in.rdbuf();
  return ParseJsonText(text.str(), path, max_depth);
}

nlohmann::json ReadJsonFile(const std::string& path, const std::string& what) {
  RequireRegularFile(path, what);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read " + (what.empty() ? path : what + " " + path));
  return ParseJsonChecked(in, path);
}

}  // namespace facecap
