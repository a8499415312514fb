// Reading facecap's YAML configs (configs/synth/*.yaml, session.yaml) strictly: every key known,
// every value of the right type, and errors that name the file, the key and its line
// ("session.yaml:12: cameras[2].video: expected a string"). Include only in .cc files: it brings
// in yaml-cpp.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <limits>
#include <set>
#include <string>

namespace facecap {

// Nesting deeper than this is refused before a YAML parser sees the text.
inline constexpr int kMaxYamlDepth = 32;

// Throws InvalidInput "PATH:LINE: nested deeper than N levels" for a YAML text whose block or
// flow nesting exceeds `max_depth` (yaml-cpp and OpenCV's FileStorage parse recursively and
// crash on deep input). Also used for rig.yaml before OpenCV reads it.
void CheckYamlNesting(const std::string& text, const std::string& path,
                      int max_depth = kMaxYamlDepth);

// Parses `text` (named `path` in errors) strictly: CheckYamlNesting first, then yaml-cpp, then
// every map's keys (names only, none twice) and a bound on the nodes aliases expand to. Throws
// InvalidInput "PATH:LINE: ...".
YAML::Node LoadYamlStrict(const std::string& path, const std::string& text);

class YamlConfig {
 public:
  // Reads and parses `path`. Throws IoError when it cannot be read, InvalidInput (with the line)
  // when it is not valid YAML.
  explicit YamlConfig(std::string path);
  // Parses `text` as if it were the file `path` (for tests and generated configs).
  YamlConfig(std::string path, const std::string& text);

  const std::string& path() const { return path_; }
  const YAML::Node& root() const { return root_; }

  // Throws InvalidInput "PATH:LINE: KEY: MESSAGE" at `node`'s line.
  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key,
                         const std::string& message) const;
  // Checks that `map` is a map whose keys all lie in `known` (else names the first unknown key
  // and lists the known ones). `where` is the map's dotted name ("" for the top level).
  void CheckKeys(const YAML::Node& map, const std::string& where,
                 const std::set<std::string>& known) const;
  // Sets *value from map[key] when present (bool, whole numbers — refusing fractions and, for
  // unsigned types, negatives —, floating point or string); throws InvalidInput naming the
  // expected type otherwise. Returns whether the key was present.
  template <typename T>
  bool Get(const YAML::Node& map, const std::string& where, const std::string& key,
           T* value) const;
  // The same for a key that must be present.
  template <typename T>
  void Require(const YAML::Node& map, const std::string& where, const std::string& key,
               T* value) const {
    if (!Get(map, where, key, value)) Fail(map, Name(where, key), "is required");
  }

  // "where.key" (or "key" at the top level).
  static std::string Name(const std::string& where, const std::string& key) {
    return where.empty() ? key : where + "." + key;
  }

 private:
  std::string path_;
  YAML::Node root_;
};

template <typename T>
bool YamlConfig::Get(const YAML::Node& map, const std::string& where, const std::string& key,
                     T* value) const {
  const YAML::Node node = map[key];
  if (!node) return false;
  bool ok = node.IsScalar();
  if (ok) {
    try {
      if constexpr (std::is_same_v<T, bool>) {
        *value = node.as<bool>();
      } else if constexpr (std::is_integral_v<T>) {
        // Whole, and within T's range (99999999999 for an int is an error, not a wrapped value).
        const double d = node.as<double>();
        ok = std::isfinite(d) && d == std::floor(d) &&
             d >= static_cast<double>(std::numeric_limits<T>::min()) &&
             d <= static_cast<double>(std::numeric_limits<T>::max());
        if (ok) *value = static_cast<T>(node.as<long long>());
      } else if constexpr (std::is_floating_point_v<T>) {
        *value = node.as<T>();
      } else {
        *value = node.as<std::string>();
      }
    } catch (const YAML::Exception&) {
      ok = false;
    }
  }
  if (!ok) {
    std::string range;
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      range = " from " + std::to_string(std::numeric_limits<T>::min()) + " to " +
              std::to_string(std::numeric_limits<T>::max());
    }
    const char* type = std::is_same_v<T, bool>       ? "true or false"
                       : std::is_unsigned_v<T>       ? "a non-negative whole number"
                       : std::is_integral_v<T>       ? "a whole number"
                       : std::is_floating_point_v<T> ? "a number"
                                                     : "a string";
    Fail(node, Name(where, key), std::string("expected ") + type + range);
  }
  return true;
}

}  // namespace facecap
