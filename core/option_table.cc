#include "core/option_table.h"

#include <cmath>

#include "core/error.h"

namespace facecap {

bool OptionRange::Contains(double value) const {
  if (!std::isfinite(value)) return false;
  if (lo_open ? !(value > lo) : !(value >= lo)) return false;
  return hi_open ? value < hi : value <= hi;
}

std::string OptionRange::Text() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  const std::string low = (lo_open ? "> " : ">= ") + FormatNumber(lo);
  const std::string high = (hi_open ? "< " : "<= ") + FormatNumber(hi);
  if (has_lo && has_hi) {
    if (!lo_open && !hi_open) return FormatNumber(lo) + " .. " + FormatNumber(hi);
    return low + " and " + high;
  }
  if (has_lo) return low;
  if (has_hi) return high;
  return "";
}

std::string OptionField::RangeText() const {
  switch (type) {
    case OptionType::kBool:
      return "true | false";
    case OptionType::kString:
    case OptionType::kStringList:
      return "";
    case OptionType::kChoice: {
      std::string out;
      for (const std::string& c : choices) out += (out.empty() ? "" : " | ") + c;
      return out;
    }
    case OptionType::kDoubleList:
      return range.Text().empty() ? "" : "each " + range.Text();
    default:
      return range.Text();
  }
}

namespace {

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

}  // namespace

std::string OptionValueText(const OptionField& field, const void* options) {
  const void* p = field.Address(options);
  switch (field.type) {
    case OptionType::kBool:
      return *static_cast<const bool*>(p) ? "true" : "false";
    case OptionType::kInt:
      return FormatNumber(*static_cast<const int*>(p));
    case OptionType::kUInt32:
      return FormatNumber(*static_cast<const uint32_t*>(p));
    case OptionType::kDouble:
      return FormatNumber(*static_cast<const double*>(p));
    case OptionType::kString:
      return Quote(*static_cast<const std::string*>(p));
    case OptionType::kChoice: {
      const int i = field.choice_index(p);
      return i < 0 ? "?" : field.choices[i];
    }
    case OptionType::kDoubleList: {
      std::string out = "[";
      for (double v : *static_cast<const std::vector<double>*>(p)) {
        out += (out.size() > 1 ? ", " : "") + FormatNumber(v);
      }
      return out + "]";
    }
    case OptionType::kStringList: {
      std::string out = "[";
      for (const std::string& v : *static_cast<const std::vector<std::string>*>(p)) {
        out += (out.size() > 1 ? ", " : "") + v;
      }
      return out + "]";
    }
  }
  return "?";
}

std::string OptionRangeError(const OptionField& field, const void* options) {
  const void* p = field.Address(options);
  const auto check = [&field](double v) -> std::string {
    if (field.range.Contains(v)) return "";
    return "must be " + field.range.Text() + ", got " + FormatNumber(v);
  };
  switch (field.type) {
    case OptionType::kInt:
      return check(*static_cast<const int*>(p));
    case OptionType::kUInt32:
      return check(*static_cast<const uint32_t*>(p));
    case OptionType::kDouble:
      return check(*static_cast<const double*>(p));
    case OptionType::kChoice:
      return field.choice_index(p) < 0 ? "must be " + field.RangeText() : "";
    case OptionType::kDoubleList: {
      const auto& values = *static_cast<const std::vector<double>*>(p);
      for (size_t i = 0; i < values.size(); ++i) {
        const std::string e = check(values[i]);
        if (!e.empty()) return "[" + std::to_string(i) + "] " + e;
      }
      return "";
    }
    default:
      return "";
  }
}

void CopyOptionValue(const OptionField& field, const void* from, void* to) {
  const void* a = field.Address(from);
  void* b = field.address(to);
  switch (field.type) {
    case OptionType::kBool:
      *static_cast<bool*>(b) = *static_cast<const bool*>(a);
      return;
    case OptionType::kInt:
      *static_cast<int*>(b) = *static_cast<const int*>(a);
      return;
    case OptionType::kUInt32:
      *static_cast<uint32_t*>(b) = *static_cast<const uint32_t*>(a);
      return;
    case OptionType::kDouble:
      *static_cast<double*>(b) = *static_cast<const double*>(a);
      return;
    case OptionType::kString:
      *static_cast<std::string*>(b) = *static_cast<const std::string*>(a);
      return;
    case OptionType::kChoice:
      field.set_choice(b, field.choice_index(a));
      return;
    case OptionType::kDoubleList:
      *static_cast<std::vector<double>*>(b) = *static_cast<const std::vector<double>*>(a);
      return;
    case OptionType::kStringList:
      *static_cast<std::vector<std::string>*>(b) = *static_cast<const std::vector<std::string>*>(a);
      return;
  }
}

void CheckOptionRanges(const std::vector<OptionField>& fields, const void* options,
                       const std::string& prefix) {
  for (const OptionField& f : fields) {
    const std::string e = OptionRangeError(f, options);
    if (!e.empty()) {
      throw InvalidInput((prefix.empty() ? "" : prefix + ".") + f.key + (e[0] == '[' ? "" : " ") +
                         e);
    }
  }
}

}  // namespace facecap
