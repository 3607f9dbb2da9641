#include "engine/teach_repeat/route_frame.h"

#include <gtest/gtest.h>

namespace ltnav::engine {
namespace {

TEST(OdometryYawModel, ValidateNamesTheField) {
  OdometryYawModel model;
  EXPECT_TRUE(model.Validate().has_value());
  model.noise_per_sqrt_m = 0.0;
  EXPECT_EQ(model.Validate().error().pointer, "/noise_per_sqrt_m");
  model = OdometryYawModel{};
  model.bias_per_m = -1.0;
  EXPECT_EQ(model.Validate().error().pointer, "/bias_per_m");
}

}  // namespace
}  // namespace ltnav::engine
