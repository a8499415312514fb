// The options of a stage as JSON, from their description (core/option_table.h): the keys are the
// table's, nested as in the struct ({"stereo": {"min_depth_mm": 350}}), the values as in a config
// (choices by name). For the reports the stages write. Include only in .cc files: it brings in
// nlohmann/json.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "core/option_table.h"

namespace facecap {

nlohmann::json OptionsJson(const std::vector<OptionField>& fields, const void* options);

template <typename O>
nlohmann::json OptionsJson(const OptionTable<O>& table, const O& options) {
  return OptionsJson(table.fields(), &options);
}

}  // namespace facecap
