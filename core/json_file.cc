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

namespace {

bool IsTimingKey(const std::string& key) { return key == "seconds" || key == "timings_s"; }

nlohmann::json Split(nlohmann::json* node, nlohmann::json* goals) {
  if (node->is_object()) {
    nlohmann::json moved = nlohmann::json::object();
    std::vector<std::string> timing_keys;
    for (auto it = node->begin(); it != node->end(); ++it) {
      if (IsTimingKey(it.key())) {
        timing_keys.push_back(it.key());
      } else if (it.key() == "goals" && it->is_array()) {
        nlohmann::json kept = nlohmann::json::array();
        for (const nlohmann::json& g : *it) {
          if (g.is_object() && g.value("unit", "") == "s") {
            goals->push_back(g);
          } else {
            kept.push_back(g);
          }
        }
        *it = kept;
      } else {
        nlohmann::json inner = Split(&*it, goals);
        if (!inner.is_null()) moved[it.key()] = inner;
      }
    }
    for (const std::string& key : timing_keys) {
      moved[key] = (*node)[key];
      node->erase(key);
    }
    return moved.empty() ? nlohmann::json() : moved;
  }
  if (node->is_array()) {
    nlohmann::json moved = nlohmann::json::array();
    bool any = false;
    for (nlohmann::json& element : *node) {
      nlohmann::json inner = Split(&element, goals);
      any = any || !inner.is_null();
      moved.push_back(inner);
    }
    return any ? moved : nlohmann::json();
  }
  return nlohmann::json();
}

void Merge(nlohmann::json* node, const nlohmann::json& timings) {
  if (timings.is_object() && node->is_object()) {
    for (auto it = timings.begin(); it != timings.end(); ++it) {
      if (node->contains(it.key())) {
        Merge(&(*node)[it.key()], *it);
      } else {
        (*node)[it.key()] = *it;
      }
    }
  } else if (timings.is_array() && node->is_array()) {
    for (size_t i = 0; i < timings.size() && i < node->size(); ++i) {
      if (!timings[i].is_null()) Merge(&(*node)[i], timings[i]);
    }
  }
}

}  // namespace

nlohmann::json SplitTimings(nlohmann::json* doc) {
  nlohmann::json goals = nlohmann::json::array();
  nlohmann::json moved = Split(doc, &goals);
  if (!goals.empty()) {
    if (moved.is_null()) moved = nlohmann::json::object();
    moved["goals"] = goals;
  }
  return moved;
}

void MergeTimings(nlohmann::json* doc, const nlohmann::json& timings) {
  if (!timings.is_object() || !doc->is_object()) return;
  nlohmann::json rest = timings;
  if (rest.contains("goals") && rest["goals"].is_array()) {
    if (!doc->contains("goals") || !(*doc)["goals"].is_array()) {
      (*doc)["goals"] = nlohmann::json::array();
    }
    for (const nlohmann::json& g : rest["goals"]) (*doc)["goals"].push_back(g);
    rest.erase("goals");
  }
  Merge(doc, rest);
}

std::string TimingsPathFor(const std::string& json_path) {
  const std::string ext = ".json";
  if (json_path.size() > ext.size() &&
      json_path.compare(json_path.size() - ext.size(), ext.size(), ext) == 0) {
    return json_path.substr(0, json_path.size() - ext.size()) + ".timings.json";
  }
  return json_path + ".timings.json";
}

void WriteJsonWithTimings(const std::string& path, nlohmann::json doc, int indent) {
  const nlohmann::json timings = SplitTimings(&doc);
  WriteTextAtomically(path, doc.dump(indent) + "\n");
  if (!timings.is_null()) WriteTextAtomically(TimingsPathFor(path), timings.dump(indent) + "\n");
}

nlohmann::json ReadJsonFile(const std::string& path, const std::string& what) {
  RequireRegularFile(path, what);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read " + (what.empty() ? path : what + " " + path));
  return ParseJsonChecked(in, path);
}

}  // namespace facecap
