#include "core/yaml_config.h"

#include <fstream>
#include <sstream>

#include "core/error.h"

namespace facecap {

namespace {

YAML::Node Parse(const std::string& path, const std::string& text) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InvalidInput(path + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " +
                       e.msg);
  }
}

std::string ReadText(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw IoError("cannot read config " + path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

}  // namespace

YamlConfig::YamlConfig(std::string path) : path_(std::move(path)) {
  root_ = Parse(path_, ReadText(path_));
}

YamlConfig::YamlConfig(std::string path, const std::string& text) : path_(std::move(path)) {
  root_ = Parse(path_, text);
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
