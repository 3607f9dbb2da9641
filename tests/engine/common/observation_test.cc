#include "engine/common/observation.h"

#include <gtest/gtest.h>

namespace ltnav::engine {
namespace {

TEST(HammingDistance, CountsDifferingBits) {
  Descriptor a;
  Descriptor b;
  b.bytes[0] = 0b1011;
  b.bytes[63] = 0x80;

  EXPECT_EQ(HammingDistance(a, a), 0);
  EXPECT_EQ(HammingDistance(a, b), 4);
  a.bytes.fill(0xff);
  EXPECT_EQ(HammingDistance(a, Descriptor{}), 512);
}

}  // namespace
}  // namespace ltnav::engine
