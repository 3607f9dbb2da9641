#include "engine/common/validate.h"

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <limits>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The error of `s` as message + pointer, "" when it holds.
std::string Describe(const Status& s) {
  if (s) return "";
  return s.error().message + " @" + s.error().pointer;
}

TEST(FormatNumber, PrintsTheShortestTextThatReadsBack) {
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(FormatNumber(-3e-7), "-3e-07");  // std::to_string: "-0.000000"
  EXPECT_EQ(FormatNumber(-0.2), "-0.2");
  EXPECT_EQ(FormatNumber(0.0), "0");
  EXPECT_EQ(FormatNumber(70000.0), "70000");
  EXPECT_EQ(FormatNumber(1e6), "1e+06");
  EXPECT_EQ(FormatNumber(0.123456789012), "0.123456789012");
  EXPECT_EQ(FormatNumber(kNan), "nan");
  EXPECT_EQ(FormatNumber(kInf), "inf");
  EXPECT_EQ(FormatNumber(-kInf), "-inf");
  for (double v : {kPi, 1.0 / 3.0, 2.5e-300, -1.7976931348623157e308}) {
    EXPECT_EQ(std::stod(FormatNumber(v)), v) << FormatNumber(v);
  }
}

TEST(FormatNumber, PrintsIntegersExactly) {
  EXPECT_EQ(FormatNumber(-5), "-5");
  EXPECT_EQ(FormatNumber(int64_t{9223372036854775807}), "9223372036854775807");
  EXPECT_EQ(FormatNumber(size_t{3}), "3");
}

TEST(Validate, RequirePositiveNamesFieldRuleAndValue) {
  EXPECT_TRUE(RequirePositive("speed_mps", 0.5));
  EXPECT_EQ(Describe(RequirePositive("speed_mps", -0.2)),
            "speed_mps must be > 0, got -0.2 @/speed_mps");
  EXPECT_EQ(Describe(RequirePositive("speed_mps", 0.0)),
            "speed_mps must be > 0, got 0 @/speed_mps");
  EXPECT_EQ(Describe(RequirePositive("speed_mps", kNan)),
            "speed_mps must be finite, got nan @/speed_mps");
  EXPECT_EQ(Describe(RequirePositive("speed_mps", kInf)),
            "speed_mps must be finite, got inf @/speed_mps");
  const Status s = RequirePositive("speed_mps", -1.0);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
}

TEST(Validate, RequireNonNegativeAcceptsZero) {
  EXPECT_TRUE(RequireNonNegative("noise", 0.0));
  EXPECT_EQ(Describe(RequireNonNegative("noise", -3e-7)),
            "noise must be >= 0, got -3e-07 @/noise");
  EXPECT_EQ(Describe(RequireNonNegative("noise", -kInf)),
            "noise must be finite, got -inf @/noise");
}

TEST(Validate, RequireFiniteRefusesNanAndInfinity) {
  EXPECT_TRUE(RequireFinite("x", -1e300));
  EXPECT_FALSE(RequireFinite("x", kNan));
  EXPECT_FALSE(RequireFinite("x", kInf));
}

TEST(Validate, RequireAtLeastForIntegersAndDoubles) {
  EXPECT_TRUE(RequireAtLeast("k_max", 1, 1));
  EXPECT_EQ(Describe(RequireAtLeast("k_max", 0, 1)),
            "k_max must be >= 1, got 0 @/k_max");
  EXPECT_EQ(Describe(RequireAtLeast("bytes", int64_t{-1}, 0)),
            "bytes must be >= 0, got -1 @/bytes");
  EXPECT_TRUE(RequireAtLeast("factor", 1.0, 1.0));
  EXPECT_EQ(Describe(RequireAtLeast("factor", 0.5, 1.0)),
            "factor must be >= 1, got 0.5 @/factor");
  EXPECT_EQ(Describe(RequireAtLeast("factor", kInf, 1.0)),
            "factor must be finite, got inf @/factor");
}

TEST(Validate, RangesPrintTheirEnds) {
  EXPECT_EQ(Closed(0, 1).Text(), "[0, 1]");
  EXPECT_EQ(Open(0, 1).Text(), "(0, 1)");
  EXPECT_EQ(OpenClosed(0, 0.5).Text(), "(0, 0.5]");
  EXPECT_EQ(ClosedOpen(0, kPi / 2).Shown("0", "π/2").Text(), "[0, π/2)");
}

TEST(Validate, RequireInRangeHonoursOpenAndClosedEnds) {
  EXPECT_TRUE(RequireInRange("c", 1.0, OpenClosed(0.0, 1.0)));
  EXPECT_FALSE(RequireInRange("c", 0.0, OpenClosed(0.0, 1.0)));
  EXPECT_TRUE(RequireInRange("c", 0.0, ClosedOpen(0.0, 1.0)));
  EXPECT_FALSE(RequireInRange("c", 1.0, ClosedOpen(0.0, 1.0)));
  EXPECT_FALSE(RequireInRange("c", kNan, Closed(0.0, 1.0)));
  EXPECT_EQ(Describe(RequireInRange("confidence", 1.0, Open(0.0, 1.0))),
            "confidence must be in (0, 1), got 1 @/confidence");
  EXPECT_EQ(Describe(RequireInRange("gap", 7.0,
                                    OpenClosed(0.0, 2 * kPi).Shown("0", "2π"))),
            "gap must be in (0, 2π], got 7 @/gap");
}

TEST(Validate, RequireInRangeForIntegers) {
  EXPECT_TRUE(RequireInRange("port", 65535, 1, 65535));
  EXPECT_EQ(Describe(RequireInRange("port", 0, 1, 65535)),
            "port must be in [1, 65535], got 0 @/port");
}

TEST(Validate, RequireTakesAOneOffRule) {
  EXPECT_TRUE(Require(true, "max_range_m", "> min_range_m", 1.0));
  EXPECT_EQ(Describe(Require(false, "max_range_m", "> min_range_m", 0.5)),
            "max_range_m must be > min_range_m, got 0.5 @/max_range_m");
  EXPECT_EQ(Describe(Require(false, "mode", "a or b", std::string("'c'"))),
            "mode must be a or b, got 'c' @/mode");
}

TEST(Validate, FirstErrorReturnsTheFirstInOrder) {
  EXPECT_TRUE(
      FirstError({RequirePositive("a", 1.0), RequireAtLeast("b", 2, 1)}));
  EXPECT_EQ(
      Describe(FirstError({RequirePositive("a", 1.0), RequireAtLeast("b", 0, 1),
                           RequirePositive("c", -1.0)})),
      "b must be >= 1, got 0 @/b");
}

TEST(Validate, NestedPrefixesMessageAndPointer) {
  EXPECT_TRUE(Nested("zinf", OkStatus()));
  EXPECT_EQ(Describe(Nested("zinf", RequireAtLeast("min_matches", 1, 4))),
            "zinf.min_matches must be >= 4, got 1 @/zinf/min_matches");
  EXPECT_EQ(
      Describe(Nested("trigger.rotation", RequirePositive("max_rad", 0.0))),
      "trigger.rotation.max_rad must be > 0, got 0 "
      "@/trigger/rotation/max_rad");
  EXPECT_EQ(FieldPointer("a.b.c"), "/a/b/c");
}

}  // namespace
}  // namespace ltnav::engine
