// The one description of an Options struct (core/option_table.h): ranges and their text, nested
// and inherited tables, range checks that name the key, copying a field, and the JSON form.
#include "core/option_table.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/option_json.h"

namespace facecap {
namespace {

enum class Shape { kRound, kSquare };

struct Inner {
  double size_mm = 2;
  static const OptionTable<Inner>& Describe() {
    static const OptionTable<Inner> t =
        OptionTable<Inner>().Add("size_mm", &Inner::size_mm, Above(0, 10), "a size");
    return t;
  }
};

struct Base {
  int count = 3;
  static const OptionTable<Base>& Describe() {
    static const OptionTable<Base> t =
        OptionTable<Base>().Add("count", &Base::count, Between(1, 5), "how many");
    return t;
  }
};

struct Outer : Base {
  bool on = true;
  std::string name = "x";
  Shape shape = Shape::kSquare;
  std::vector<double> list = {1, 2};
  uint32_t seed = 7;
  Inner inner;
  Inner other;
  static const OptionTable<Outer>& Describe() {
    static const OptionTable<Outer> t =
        OptionTable<Outer>()
            .Inherit(Base::Describe())
            .Add("on", &Outer::on, "a switch")
            .Add("name", &Outer::name, "a name")
            .Choice("shape", &Outer::shape, {{"round", Shape::kRound}, {"square", Shape::kSquare}},
                    "a shape")
            .Add("list", &Outer::list, AtLeast(0), "numbers")
            .Add("seed", &Outer::seed, Between(0, 4294967295.0), "a seed")
            .Nest("inner", &Outer::inner, Inner::Describe())
            .Nest("other", &Outer::other, Inner::Describe(), {"nothing"});
    return t;
  }
};

TEST(OptionRange, EndsOpenOrClosedAndNeverNanOrInfinity) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(Between(1, 16).Contains(1));
  EXPECT_TRUE(Between(1, 16).Contains(16));
  EXPECT_FALSE(Between(1, 16).Contains(16.5));
  EXPECT_FALSE(Above(0, 1).Contains(0));
  EXPECT_TRUE(Above(0, 1).Contains(1));
  EXPECT_FALSE((OptionRange{0, 1, true, true}).Contains(1));
  EXPECT_FALSE(AtLeast(0).Contains(inf));
  EXPECT_FALSE(AnyFinite().Contains(std::nan("")));
  EXPECT_FALSE(AnyFinite().Contains(-inf));
  EXPECT_EQ(Between(1, 16).Text(), "1 .. 16");
  EXPECT_EQ(AtLeast(0).Text(), ">= 0");
  EXPECT_EQ(Above(0).Text(), "> 0");
  EXPECT_EQ(Above(0, 1).Text(), "> 0 and <= 1");
  EXPECT_EQ((OptionRange{1, 10, true, true}).Text(), "> 1 and < 10");
  EXPECT_EQ(AnyFinite().Text(), "");
}

TEST(OptionTable, NestsInheritsAndSelects) {
  const auto& fields = Outer::Describe().fields();
  std::vector<std::string> keys;
  for (const OptionField& f : fields) keys.push_back(f.key);
  EXPECT_EQ(keys, (std::vector<std::string>{"count", "on", "name", "shape", "list", "seed",
                                            "inner.size_mm"}));
  Outer o;
  o.count = 4;
  o.inner.size_mm = 9;
  EXPECT_EQ(OptionValueText(Outer::Describe().Find("count"), &o), "4");
  EXPECT_EQ(OptionValueText(Outer::Describe().Find("inner.size_mm"), &o), "9");
  EXPECT_EQ(OptionValueText(Outer::Describe().Find("shape"), &o), "square");
  EXPECT_EQ(OptionValueText(Outer::Describe().Find("name"), &o), "\"x\"");
  EXPECT_EQ(OptionValueText(Outer::Describe().Find("list"), &o), "[1, 2]");
  EXPECT_EQ(Outer::Describe().Find("shape").RangeText(), "round | square");
  EXPECT_EQ(Outer::Describe().Find("list").RangeText(), "each >= 0");
  EXPECT_THROW(Outer::Describe().Find("missing"), std::logic_error);
}

TEST(OptionTable, CheckRangesNamesTheFirstKeyOutside) {
  Outer o;
  EXPECT_NO_THROW(Outer::Describe().CheckRanges(o, "outer"));
  o.inner.size_mm = 0;
  try {
    Outer::Describe().CheckRanges(o, "outer");
    FAIL() << "size_mm 0 passed";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "outer.inner.size_mm must be > 0 and <= 10, got 0");
  }
  o.inner.size_mm = 1;
  o.list = {1, -1};
  try {
    Outer::Describe().CheckRanges(o, "outer");
    FAIL() << "list -1 passed";
  } catch (const InvalidInput& e) {
    EXPECT_STREQ(e.what(), "outer.list[1] must be >= 0, got -1");
  }
  o.list = {};
  o.count = 0;  // the inherited field
  EXPECT_THROW(Outer::Describe().CheckRanges(o, "outer"), InvalidInput);
  o.count = 1;
  o.other.size_mm = -5;  // not in the table: not checked by it
  EXPECT_NO_THROW(Outer::Describe().CheckRanges(o, "outer"));
}

TEST(OptionTable, CopiesOneFieldAndWritesJson) {
  Outer a, b;
  a.shape = Shape::kRound;
  a.inner.size_mm = 5;
  a.name = "y";
  for (const char* key : {"shape", "inner.size_mm"}) {
    CopyOptionValue(Outer::Describe().Find(key), &a, &b);
  }
  EXPECT_EQ(b.shape, Shape::kRound);
  EXPECT_EQ(b.inner.size_mm, 5);
  EXPECT_EQ(b.name, "x");  // not copied
  const nlohmann::json j = OptionsJson(Outer::Describe(), a);
  EXPECT_EQ(j.at("shape"), "round");
  EXPECT_EQ(j.at("inner").at("size_mm"), 5);
  EXPECT_EQ(j.at("count"), 3);
  EXPECT_EQ(j.at("seed"), 7u);
  EXPECT_EQ(j.at("on"), true);
  EXPECT_FALSE(j.contains("other"));
}

}  // namespace
}  // namespace facecap
