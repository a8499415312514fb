#include "core/yaml_config.h"

#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "core/files.h"

namespace facecap {

namespace {

// Refuses a key that appears twice in one map (yaml-cpp keeps both and finds the first), and a
// document that aliases expand beyond `budget` nodes.
void CheckNode(const YAML::Node& node, const std::string& path, int depth, int64_t* budget) {
  if (--*budget < 0) {
    throw InvalidInput(path + ": the document expands to more than a million nodes (aliases?)");
  }
  if (depth > kMaxYamlDepth) {
    throw InvalidInput(path + ": nested deeper than " + std::to_string(kMaxYamlDepth) + " levels");
  }
  if (node.IsMap()) {
    std::set<std::string> keys;
    for (const auto& item : node) {
      const std::string line = std::to_string(item.first.Mark().line + 1);
      if (!item.first.IsScalar()) {
        throw InvalidInput(path + ":" + line + ": a key must be a name, not a list or a map");
      }
      const std::string key = item.first.Scalar();
      if (!keys.insert(key).second) {
        throw InvalidInput(path + ":" + line + ": " + key + ": the key appears twice in one map");
      }
      CheckNode(item.second, path, depth + 1, budget);
    }
  } else if (node.IsSequence()) {
    for (const auto& item : node) CheckNode(item, path, depth + 1, budget);
  }
}

}  // namespace

YAML::Node LoadYamlStrict(const std::string& path, const std::string& text) {
  CheckYamlNesting(text, path);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InvalidInput(path + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " +
                       e.msg);
  }
  int64_t budget = 1000000;
  CheckNode(root, path, 0, &budget);
  return root;
}

namespace {

std::string ReadText(const std::string& path) {
  RequireRegularFile(path, "config");
  std::ifstream file(path);
  if (!file) throw IoError("cannot read config " + path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

}  // namespace

void CheckYamlNesting(const std::string& text, const std::string& path, int max_depth) {
  // Block nesting from indentation (each deeper indentation, and each "- " that opens a
  // sequence entry on a line, is a level), flow nesting from brackets outside quotes and
  // comments. A rough count, generous for real configs, that keeps the parsers' recursion
  // (yaml-cpp's, OpenCV's) far from the stack's end.
  std::vector<size_t> indents;
  int flow = 0;
  int line_number = 0;
  size_t at = 0;
  auto fail = [&]() {
    throw InvalidInput(path + ":" + std::to_string(line_number) + ": nested deeper than " +
                       std::to_string(max_depth) + " levels");
  };
  while (at <= text.size()) {
    size_t nl = text.find('\n', at);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(at, nl - at);
    at = nl + 1;
    ++line_number;
    size_t i = 0;
    while (i < line.size() && line[i] == ' ') ++i;
    if (i == line.size() || line[i] == '#') continue;
    if (flow == 0) {
      while (!indents.empty() && indents.back() >= i) indents.pop_back();
      indents.push_back(i);
      int dashes = 0;
      size_t j = i;
      while (j + 1 < line.size() && line[j] == '-' && (line[j + 1] == ' ' || line[j + 1] == '\t')) {
        ++dashes;
        j += 2;
        while (j < line.size() && line[j] == ' ') ++j;
      }
      if (static_cast<int>(indents.size()) + dashes > max_depth) fail();
    }
    char quote = 0;
    for (size_t k = i; k < line.size(); ++k) {
      const char c = line[k];
      if (quote != 0) {
        if (c == quote) quote = 0;
        continue;
      }
      if (c == '\'' || c == '"') {
        quote = c;
      } else if (c == '#' && (k == 0 || line[k - 1] == ' ')) {
        break;
      } else if (c == '[' || c == '{') {
        if (++flow + static_cast<int>(indents.size()) > max_depth) fail();
      } else if ((c == ']' || c == '}') && flow > 0) {
        --flow;
      }
    }
  }
}

YamlConfig::YamlConfig(std::string path) : path_(std::move(path)) {
  root_ = LoadYamlStrict(path_, ReadText(path_));
}

YamlConfig::YamlConfig(std::string path, const std::string& text) : path_(std::move(path)) {
  root_ = LoadYamlStrict(path_, text);
}

void YamlConfig::Fail(const YAML::Node& node, const std::string& key,
                      const std::string& message) const {
  const int line = node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
  throw InvalidInput(path_ + ":" + std::to_string(line) + ": " + key + ": " + message);
}

void YamlConfig::CheckKeys(const YAML::Node& map, const std::string& where,
                           const std::set<std::string>& known) const {
  if (!map.IsMap()) Fail(map, where.empty() ? "(top level)" : where, "expected a map of keys");
  for (const auto& item : map) {
    const std::string key = item.first.as<std::string>();
    if (!known.count(key)) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      Fail(item.first, Name(where, key), "unknown key (known: " + list + ")");
    }
  }
}

}  // namespace facecap
