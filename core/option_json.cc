#include "core/option_json.h"

#include <sstream>
#include <string>

namespace facecap {

namespace {

nlohmann::json Value(const OptionField& f, const void* options) {
  const void* p = f.Address(options);
  switch (f.type) {
    case OptionType::kBool:
      return *static_cast<const bool*>(p);
    case OptionType::kInt:
      return *static_cast<const int*>(p);
    case OptionType::kUInt32:
      return *static_cast<const uint32_t*>(p);
    case OptionType::kDouble:
      return *static_cast<const double*>(p);
    case OptionType::kString:
      return *static_cast<const std::string*>(p);
    case OptionType::kChoice: {
      const int i = f.choice_index(p);
      return i < 0 ? nlohmann::json() : nlohmann::json(f.choices[i]);
    }
    case OptionType::kDoubleList:
      return *static_cast<const std::vector<double>*>(p);
    case OptionType::kStringList:
      return *static_cast<const std::vector<std::string>*>(p);
  }
  return nullptr;
}

}  // namespace

nlohmann::json OptionsJson(const std::vector<OptionField>& fields, const void* options) {
  nlohmann::json out = nlohmann::json::object();
  for (const OptionField& f : fields) {
    nlohmann::json* node = &out;
    std::stringstream key(f.key);
    std::string part, next;
    std::getline(key, part, '.');
    while (std::getline(key, next, '.')) {
      node = &(*node)[part];
      part = next;
    }
    (*node)[part] = Value(f, options);
  }
  return out;
}

}  // namespace facecap
