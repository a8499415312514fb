// The one description of an Options struct's fields: for each field its key, type, accepted
// values and help text, written once beside the struct's Check() (`static const
// OptionTable<XxxOptions>& Describe();`). Everything that names an option reads it from there:
//   - Check() tests the ranges with CheckRanges() and adds only the rules between fields;
//   - the stage sections of session.yaml (pipeline/run_config.h) are the Describe() tables of
//     the stages' Options nested under their section name: the reader, `facecap config
//     --print-defaults` and the resolved session.yaml;
//   - the CLI flags of the single-stage commands take their help and range from the field they
//     set (pipeline/stage_options.h);
//   - OptionsJson() writes the options of a stage into its JSON report.
// A table may nest the table of a member struct (its keys become "member.key") and take the
// fields of a base struct. The header is light (no YAML, no JSON library) so that every Options
// header can include it.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace facecap {

// The values a number (or each number of a list) may take: lo .. hi, an end excluded when it is
// open. NaN and infinities are never in a range.
struct OptionRange {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  bool Contains(double value) const;
  // "1 .. 16", ">= 0", "> 0", "> 0 .. 1", "<= 5", "" for any finite value.
  std::string Text() const;
};

// lo <= v <= hi.
inline OptionRange Between(double lo, double hi) { return {lo, hi, false, false}; }
// v >= lo (finite).
inline OptionRange AtLeast(double lo) { return {lo, std::numeric_limits<double>::infinity()}; }
// lo < v (<= hi).
inline OptionRange Above(double lo, double hi = std::numeric_limits<double>::infinity()) {
  return {lo, hi, true, false};
}
// Any finite value.
inline OptionRange AnyFinite() { return {}; }

enum class OptionType { kBool, kInt, kUInt32, kDouble, kString, kChoice, kDoubleList, kStringList };

// One field, type-erased: address(options) is the field inside an options object of the table's
// struct.
struct OptionField {
  std::string key;  // dotted path in the struct: "stereo.min_depth_mm"
  std::string help;
  OptionType type = OptionType::kDouble;
  OptionRange range;                 // numbers and number lists
  std::vector<std::string> choices;  // kChoice: the names, in order
  std::function<void*(void*)> address;
  // kChoice: the index in `choices` of the value at `field` (-1 for none), and setting it.
  std::function<int(const void* field)> choice_index;
  std::function<void(void* field, int index)> set_choice;

  // "1 .. 16", "fine | medium", "true | false", "each 0.001 .. 100", "" for any string.
  std::string RangeText() const;
  const void* Address(const void* options) const { return address(const_cast<void*>(options)); }
};

// The field's value as YAML text: 3, 0.5, true, "a string", fine, [2, 5], [a, b].
std::string OptionValueText(const OptionField& field, const void* options);
// "" when the field's value is in its range (a known choice), else "must be RANGE, got VALUE".
std::string OptionRangeError(const OptionField& field, const void* options);
// Copies the field's value from one options object to another (of the table's struct).
void CopyOptionValue(const OptionField& field, const void* from, void* to);
// Throws InvalidInput "PREFIX.KEY must be RANGE, got VALUE" for the first field out of range.
void CheckOptionRanges(const std::vector<OptionField>& fields, const void* options,
                       const std::string& prefix);

template <typename O>
class OptionTable {
 public:
  // A number (int, uint32_t, double) or a list of numbers (std::vector<double>) in `range`.
  template <typename T>
  OptionTable& Add(const char* key, T O::*member, OptionRange range, const char* help) {
    OptionField f = Make(key, help, member);
    if constexpr (std::is_same_v<T, int>) {
      f.type = OptionType::kInt;
    } else if constexpr (std::is_same_v<T, uint32_t>) {
      f.type = OptionType::kUInt32;
    } else if constexpr (std::is_same_v<T, double>) {
      f.type = OptionType::kDouble;
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      f.type = OptionType::kDoubleList;
    } else {
      static_assert(std::is_same_v<T, int>, "a number field is int, uint32_t, double or a list");
    }
    f.range = range;
    fields_.push_back(std::move(f));
    return *this;
  }
  // A switch.
  OptionTable& Add(const char* key, bool O::*member, const char* help) {
    OptionField f = Make(key, help, member);
    f.type = OptionType::kBool;
    fields_.push_back(std::move(f));
    return *this;
  }
  // Free text (a path, a name, a comma-separated list checked by Check()).
  OptionTable& Add(const char* key, std::string O::*member, const char* help) {
    OptionField f = Make(key, help, member);
    f.type = OptionType::kString;
    fields_.push_back(std::move(f));
    return *this;
  }
  // A list of names (each checked by Check()).
  OptionTable& Add(const char* key, std::vector<std::string> O::*member, const char* help) {
    OptionField f = Make(key, help, member);
    f.type = OptionType::kStringList;
    fields_.push_back(std::move(f));
    return *this;
  }
  // One of `names` (an enum, or a string with a fixed set of values).
  template <typename E>
  OptionTable& Choice(const char* key, E O::*member, std::vector<std::pair<std::string, E>> names,
                      const char* help) {
    OptionField f = Make(key, help, member);
    f.type = OptionType::kChoice;
    std::vector<E> values;
    for (auto& [name, value] : names) {
      f.choices.push_back(name);
      values.push_back(value);
    }
    f.choice_index = [values](const void* field) {
      for (size_t i = 0; i < values.size(); ++i) {
        if (values[i] == *static_cast<const E*>(field)) return static_cast<int>(i);
      }
      return -1;
    };
    f.set_choice = [values](void* field, int index) { *static_cast<E*>(field) = values[index]; };
    fields_.push_back(std::move(f));
    return *this;
  }
  // The fields of `inner`, the table of the member struct `member`, as "key.FIELD"; with `only`,
  // just those of its keys (and their nested ones).
  template <typename S>
  OptionTable& Nest(const char* key, S O::*member, const OptionTable<S>& inner,
                    const std::vector<std::string>& only = {}) {
    for (const OptionField& f : inner.fields()) {
      if (!Selected(f.key, only)) continue;
      OptionField g = f;
      g.key = std::string(key) + "." + f.key;
      g.address = [member, inner_address = f.address](void* o) {
        return inner_address(&(static_cast<O*>(o)->*member));
      };
      fields_.push_back(std::move(g));
    }
    return *this;
  }
  // The fields of a base struct B of O (with `only`, just those keys).
  template <typename B>
  OptionTable& Inherit(const OptionTable<B>& base, const std::vector<std::string>& only = {}) {
    static_assert(std::is_base_of_v<B, O>);
    for (const OptionField& f : base.fields()) {
      if (!Selected(f.key, only)) continue;
      OptionField g = f;
      g.address = [base_address = f.address](void* o) {
        return base_address(static_cast<B*>(static_cast<O*>(o)));
      };
      fields_.push_back(std::move(g));
    }
    return *this;
  }

  const std::vector<OptionField>& fields() const { return fields_; }
  // The field with this key; a missing key is a programming error (std::logic_error).
  const OptionField& Find(const std::string& key) const {
    for (const OptionField& f : fields_) {
      if (f.key == key) return f;
    }
    throw std::logic_error("no option '" + key + "' in this table");
  }
  // Throws InvalidInput "PREFIX.KEY must be RANGE, got VALUE" for the first field of `options`
  // outside its range.
  void CheckRanges(const O& options, const std::string& prefix) const {
    CheckOptionRanges(fields_, &options, prefix);
  }

 private:
  template <typename T>
  static OptionField Make(const char* key, const char* help, T O::*member) {
    OptionField f;
    f.key = key;
    f.help = help;
    f.address = [member](void* o) -> void* { return &(static_cast<O*>(o)->*member); };
    return f;
  }
  static bool Selected(const std::string& key, const std::vector<std::string>& only) {
    if (only.empty()) return true;
    for (const std::string& k : only) {
      if (key == k || key.rfind(k + ".", 0) == 0) return true;
    }
    return false;
  }

  std::vector<OptionField> fields_;
};

}  // namespace facecap
