#include "pipeline/run_config.h"

#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/yaml_config.h"
#include "export/export_stage.h"

namespace facecap {

// The stage sections: each section is its stage's Options table (Describe(), beside the
// struct), nested under the section's name.
const OptionTable<RunConfig>& RunConfigTable() {
  using O = RunConfig;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Nest("capture", &O::capture, CaptureOptions::Describe())
          .Nest("reconstruct", &O::reconstruct, ReconstructOptions::Describe())
          .Nest("landmarks", &O::landmarks, LandmarksStageOptions::Describe())
          .Nest("select", &O::select, SelectOptions::Describe())
          .Nest("evaluate", &O::evaluate, ReconstructEvaluationOptions::Describe())
          .Nest("animate", &O::animate, AnimateStageOptions::Describe())
          .Nest("evaluate_animate", &O::evaluate_animate, AnimateEvaluationOptions::Describe())
          .Nest("export", &O::export_, ExportOptions::Describe())
          .Nest("retarget", &O::retarget, SessionRetargetOptions::Describe());
  return table;
}

namespace {

struct KeyEntry {
  RunConfigKey meta;
  const OptionField* field;
};

// Reads a YAML sequence into a list field (flow `[2, 5]` or block), each number in the range.
template <typename T>
void ReadList(const OptionField& f, const YamlConfig& yaml, const YAML::Node& node,
              const std::string& name, std::vector<T>* out) {
  if (!node.IsSequence()) yaml.Fail(node, name, "expected a list ([a, b, ...])");
  std::vector<T> values;
  for (size_t i = 0; i < node.size(); ++i) {
    const std::string item = name + "[" + std::to_string(i) + "]";
    T v{};
    bool ok = node[i].IsScalar();
    if (ok) {
      try {
        v = node[i].as<T>();
      } catch (const YAML::Exception&) {
        ok = false;
      }
    }
    if (!ok) {
      yaml.Fail(node[i], item,
                std::is_same_v<T, std::string> ? "expected a string" : "expected a number");
    }
    if constexpr (!std::is_same_v<T, std::string>) {
      if (!f.range.Contains(v)) {
        yaml.Fail(node[i], item, "must be " + f.range.Text() + ", got " + FormatNumber(v));
      }
    }
    values.push_back(v);
  }
  *out = std::move(values);
}

template <typename T>
void ReadScalar(const YamlConfig& yaml, const YAML::Node& map, const std::string& where,
                const std::string& leaf, void* field) {
  T v{};
  yaml.Get(map, where, leaf, &v);
  *static_cast<T*>(field) = v;
}

// Reads map[leaf] into the field, refusing a wrong type or a value out of the field's range.
void ReadField(const OptionField& f, const YamlConfig& yaml, const YAML::Node& map,
               const std::string& where, const std::string& leaf, RunConfig* c) {
  void* p = f.address(c);
  const std::string name = YamlConfig::Name(where, leaf);
  switch (f.type) {
    case OptionType::kBool:
      return ReadScalar<bool>(yaml, map, where, leaf, p);
    case OptionType::kString:
      return ReadScalar<std::string>(yaml, map, where, leaf, p);
    case OptionType::kInt:
      ReadScalar<int>(yaml, map, where, leaf, p);
      break;
    case OptionType::kUInt32:
      ReadScalar<uint32_t>(yaml, map, where, leaf, p);
      break;
    case OptionType::kDouble:
      ReadScalar<double>(yaml, map, where, leaf, p);
      break;
    case OptionType::kChoice: {
      std::string text;
      yaml.Get(map, where, leaf, &text);
      for (size_t i = 0; i < f.choices.size(); ++i) {
        if (f.choices[i] == text) return f.set_choice(p, static_cast<int>(i));
      }
      yaml.Fail(map[leaf], name, "must be " + f.RangeText() + ", got " + text);
    }
    case OptionType::kDoubleList:
      return ReadList(f, yaml, map[leaf], name, static_cast<std::vector<double>*>(p));
    case OptionType::kStringList:
      return ReadList(f, yaml, map[leaf], name, static_cast<std::vector<std::string>*>(p));
  }
  if (const std::string e = OptionRangeError(f, c); !e.empty()) yaml.Fail(map[leaf], name, e);
}

const std::vector<KeyEntry>& Table() {
  static const std::vector<KeyEntry> table = [] {
    std::vector<KeyEntry> entries;
    for (const OptionField& f : RunConfigTable().fields()) {
      KeyEntry e;
      const size_t dot = f.key.find('.');
      e.meta.section = f.key.substr(0, dot);
      e.meta.key = f.key.substr(dot + 1);
      e.meta.comment = f.help;
      e.meta.range = f.RangeText();
      e.meta.print = [&f](const RunConfig& c) { return OptionValueText(f, &c); };
      e.field = &f;
      entries.push_back(std::move(e));
    }
    return entries;
  }();
  return table;
}

// Checks a section's Options; its error gets the section's line.
void CheckSection(const YamlConfig& yaml, const YAML::Node& node, const std::string& section,
                  const RunConfig& c) {
  try {
    CheckRunConfigSection(c, section);
  } catch (const InvalidInput& e) {
    // "FILE:LINE: landmarks: frames must ..." (the stages' Check() messages may already start
    // with their section's name: not twice).
    std::string message = e.what();
    if (message.rfind(section + ": ", 0) == 0) message.erase(0, section.size() + 2);
    yaml.Fail(node, section, message);
  }
}

// Reads the map `node` (dotted name `where`, e.g. "reconstruct.stereo") of section `section`.
void ReadMap(const YamlConfig& yaml, const YAML::Node& node, const std::string& section,
             const std::string& prefix, const std::string& where, RunConfig* c) {
  std::map<std::string, const KeyEntry*> leaves;
  std::set<std::string> groups;
  for (const KeyEntry& e : Table()) {
    if (e.meta.section != section) continue;
    if (e.meta.key.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = e.meta.key.substr(prefix.size());
    const size_t dot = rest.find('.');
    if (dot == std::string::npos)
      leaves[rest] = &e;
    else
      groups.insert(rest.substr(0, dot));
  }
  std::set<std::string> known = groups;
  for (const auto& [k, e] : leaves) known.insert(k);
  if (node.IsNull()) return;  // "reconstruct:" with nothing under it
  yaml.CheckKeys(node, where, known);
  for (const auto& item : node) {
    const std::string key = item.first.as<std::string>();
    if (const auto it = leaves.find(key); it != leaves.end()) {
      ReadField(*it->second->field, yaml, node, where, key, c);
    } else {
      ReadMap(yaml, item.second, section, prefix + key + ".", where + "." + key, c);
    }
  }
}

bool IsStageSection(const std::string& key) {
  for (const std::string& s : RunConfigSections()) {
    if (s == key) return true;
  }
  return false;
}

RunConfig Parse(const YamlConfig& yaml) {
  RunConfig c;
  const YAML::Node& root = yaml.root();
  if (!root.IsMap()) return c;
  for (const auto& item : root) {
    const std::string section = item.first.as<std::string>();
    if (!IsStageSection(section)) continue;
    ReadMap(yaml, item.second, section, "", section, &c);
    CheckSection(yaml, item.first, section, c);  // at the section's own line
  }
  return c;
}

// Top-level blocks of a YAML text: each starts at a line with a key at column 0 and runs to the
// next; comment and blank lines directly before a key belong to the block before (so that a
// comment above a section stays with what follows only when it is not a stage section's).
struct Block {
  std::string key;  // "" for leading comments / a document marker
  std::string text;
};

std::vector<Block> SplitBlocks(const std::string& text) {
  std::vector<Block> blocks(1);
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const bool top_key = !line.empty() && line[0] != ' ' && line[0] != '#' && line[0] != '-' &&
                         line[0] != '\t' && line.find(':') != std::string::npos &&
                         line.rfind("---", 0) != 0 && line.rfind("...", 0) != 0;
    if (top_key) {
      Block b;
      b.key = line.substr(0, line.find(':'));
      while (!b.key.empty() && b.key.back() == ' ') b.key.pop_back();
      blocks.push_back(b);
    }
    blocks.back().text += line + "\n";
  }
  return blocks;
}

}  // namespace



void CheckRunConfigSection(const RunConfig& c, const std::string& section) {
  if (section == "capture") c.capture.Check();
  if (section == "reconstruct") c.reconstruct.Check();
  if (section == "landmarks") c.landmarks.Check();
  if (section == "select") c.select.Check();
  if (section == "evaluate") c.evaluate.Check();
  if (section == "animate") c.animate.Check();
  if (section == "evaluate_animate") c.evaluate_animate.Check();
  if (section == "export") c.export_.Check();
  if (section == "retarget") c.retarget.Check();
}


const OptionTable<SessionRetargetOptions>& SessionRetargetOptions::Describe() {
  using O = SessionRetargetOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("target", &O::target,
               "target face mesh, relative to the session (\"\" = targets/face.ply)")
          .Add("target_landmarks", &O::target_landmarks,
               "its landmarks.json (\"\" = targets/landmarks.json with the default target, else "
               "found on the mesh)")
          .Nest("options", &O::options, RetargetOptions::Describe())
          .Nest("glb", &O::glb, GlbOptions::Describe(), {"frame_stride"});
  return table;
}

void SessionRetargetOptions::Check() const {
  options.Check();
  glb.Check();
}

AnimateEvaluationOptions RunAnimateEvaluationDefaults() { return AnimateEvaluationOptions(); }

const std::vector<std::string>& RunConfigSections() {
  static const std::vector<std::string> sections = {"capture",          "reconstruct", "landmarks",
                                                    "select",           "evaluate",    "animate",
                                                    "evaluate_animate", "export",      "retarget"};
  return sections;
}

const std::vector<RunConfigKey>& RunConfigKeys() {
  static const std::vector<RunConfigKey> keys = [] {
    std::vector<RunConfigKey> k;
    for (const KeyEntry& e : Table()) k.push_back(e.meta);
    return k;
  }();
  return keys;
}

RunConfig LoadRunConfig(const std::string& yaml_path) { return Parse(YamlConfig(yaml_path)); }

RunConfig ParseRunConfig(const std::string& path, const std::string& text) {
  return Parse(YamlConfig(path, text));
}

std::string RunConfigSectionYaml(const std::string& section, const RunConfig& config,
                                 bool with_comments) {
  // Nested maps in block style, in the table's order (entries of one group are adjacent).
  std::ostringstream out;
  out << section << ":\n";
  std::vector<std::string> open;  // the groups of the previous key
  for (const KeyEntry& e : Table()) {
    if (e.meta.section != section) continue;
    std::vector<std::string> parts;
    std::stringstream ks(e.meta.key);
    for (std::string p; std::getline(ks, p, '.');) parts.push_back(p);
    const std::vector<std::string> groups(parts.begin(), parts.end() - 1);
    size_t common = 0;
    while (common < open.size() && common < groups.size() && open[common] == groups[common]) {
      ++common;
    }
    for (size_t g = common; g < groups.size(); ++g) {
      out << std::string(2 * (g + 1), ' ') << groups[g] << ":\n";
    }
    open = groups;
    std::string line =
        std::string(2 * parts.size(), ' ') + parts.back() + ": " + e.meta.print(config);
    if (with_comments) {
      if (line.size() < 48) line.resize(48, ' ');
      line += "  # " + e.meta.comment;
      if (!e.meta.range.empty()) line += " [" + e.meta.range + "]";
    }
    out << line << "\n";
  }
  return out.str();
}

std::string RunConfigYaml(const RunConfig& config, bool with_comments) {
  std::string out;
  for (const std::string& s : RunConfigSections()) {
    out += RunConfigSectionYaml(s, config, with_comments);
  }
  return out;
}

std::string ResolvedSessionYaml(const std::string& text, const RunConfig& config) {
  const std::string header =
      "# Stage options, resolved by facecap run: every key with its value (`facecap config\n"
      "# --print-defaults` lists the defaults). Edit and run again: only the stages whose options\n"
      "# or inputs changed run.\n";
  std::string kept;
  for (const Block& b : SplitBlocks(text)) {
    if (!IsStageSection(b.key)) kept += b.text;
  }
  // Drop the header of an earlier resolution (it sits at the end of the block before).
  std::string out;
  std::istringstream in(kept);
  std::set<std::string> header_lines;
  {
    std::istringstream h(header);
    for (std::string l; std::getline(h, l);) header_lines.insert(l);
  }
  for (std::string l; std::getline(in, l);) {
    if (!header_lines.count(l)) out += l + "\n";
  }
  return out + header + RunConfigYaml(config, true);
}

std::string SessionBlocksCanonical(const std::string& path, const std::string& text) {
  const YamlConfig yaml(path, text);
  YAML::Node copy(YAML::NodeType::Map);
  if (yaml.root().IsMap()) {
    for (const auto& item : yaml.root()) {
      const std::string key = item.first.as<std::string>();
      if (!IsStageSection(key)) copy[key] = item.second;
    }
  }
  YAML::Emitter emitter;
  emitter << copy;
  return emitter.c_str();
}


}  // namespace facecap
