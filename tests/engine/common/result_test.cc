#include "engine/common/result.h"

#include <gtest/gtest.h>

#include <string>

namespace ltnav::engine {
namespace {

Result<int> Half(int x) {
  if (x % 2 != 0) {
    return InvalidArgument("x must be even, got " + std::to_string(x), "/x");
  }
  return x / 2;
}

TEST(Result, HoldsValueOnSuccess) {
  const Result<int> r = Half(4);

  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(*r, 2);
}

TEST(Result, HoldsErrorWithCodeMessageAndPointer) {
  const Result<int> r = Half(3);

  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(r.error().message, "x must be even, got 3");
  EXPECT_EQ(r.error().pointer, "/x");
  EXPECT_EQ(r.value_or(-1), -1);
}

TEST(Status, DefaultIsOk) {
  const Status s = OkStatus();

  EXPECT_TRUE(s.has_value());
}

TEST(ErrorCodeName, NamesEveryCode) {
  EXPECT_EQ(ErrorCodeName(ErrorCode::kNotFound), "not-found");
  EXPECT_EQ(ErrorCodeName(ErrorCode::kFailedPrecondition),
            "failed-precondition");
  EXPECT_EQ(ErrorCodeName(ErrorCode::kUnavailable), "unavailable");
}

TEST(ResultDeathTest, ValueOfAnErrorIsABug) {
  const Result<int> r = Half(3);

  EXPECT_DEATH((void)r.value(), "value\\(\\) of an error: x must be even");
}

TEST(CheckDeathTest, FailedCheckAbortsWithContext) {
  const int speed = -2;

  EXPECT_DEATH(LTNAV_CHECK(speed > 0) << "speed " << speed,
               "check failed at .*speed > 0: speed -2");
}

}  // namespace
}  // namespace ltnav::engine
