#include "engine/teach_repeat/route_frame.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

constexpr double kLinkM = 0.2;  // a viewframe every 20 cm

// A straight drive of `links` links with wheels whose yaw drifts by
// `bias_per_m` and vision links with independent noise `vision_sd`, every
// `bad_every`-th link (0: none) off by `bad_rad` more (wrong matches): the
// final error of the fused route yaw and, in `vision_only_drift`, of the
// vision links chained alone.
double FusedDrift(double bias_per_m, double vision_sd, int links, int bad_every,
                  double bad_rad, uint64_t seed, double* vision_only_drift) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> vision_noise(0.0, vision_sd);
  std::uniform_real_distribution<double> link_m(0.6 * kLinkM, 1.4 * kLinkM);
  OdometryYawFusion fusion(OdometryYawModel{}, 4.0);
  double fused_yaw = 0.0;
  double vision_yaw = 0.0;
  for (int k = 0; k < links; ++k) {
    // Five frames per link, the wheels turning by their bias only (the
    // true heading stays 0).
    const double d = link_m(random);
    for (int f = 0; f < 5; ++f) fusion.AddWheels(d / 5, bias_per_m * d / 5);
    double error = vision_noise(random);
    if (bad_every > 0 && k % bad_every == bad_every - 1) error += bad_rad;
    const OdometryYawFusion::Increment vision{error, vision_sd * vision_sd};
    bool used = false;
    fused_yaw += fusion.Fuse(vision, &used).yaw_rad;
    vision_yaw += vision.yaw_rad;
    fusion.LearnBias(vision);
  }
  *vision_only_drift = std::abs(vision_yaw);
  return std::abs(fused_yaw);
}

struct Rms {
  double fused_deg;
  double vision_deg;
};

Rms DriftRms(int bad_every, double bad_rad) {
  double fused_sum2 = 0.0;
  double vision_sum2 = 0.0;
  constexpr int kRuns = 40;
  for (int run = 0; run < kRuns; ++run) {
    double vision_only = 0.0;
    const double fused =
        FusedDrift(DegToRad(1.2), DegToRad(0.6), 300, bad_every, bad_rad,
                   static_cast<uint64_t>(run + 1), &vision_only);
    fused_sum2 += fused * fused;
    vision_sum2 += vision_only * vision_only;
  }
  return {RadToDeg(std::sqrt(fused_sum2 / kRuns)),
          RadToDeg(std::sqrt(vision_sum2 / kRuns))};
}

// Wheels 1.2°/m off (72° over these 60 m), vision links 0.6° each (about
// 10° over 300 links): with the bias unknown, the wheels can add little to
// good vision links, but they must not pull the route frame along with
// their bias.
TEST(OdometryYawFusion, LearnsTheWheelsBiasInsteadOfFollowingIt) {
  const Rms rms = DriftRms(0, 0.0);
  EXPECT_LT(rms.fused_deg, 1.25 * rms.vision_deg)
      << rms.fused_deg << "° vs " << rms.vision_deg << "°";
  EXPECT_LT(rms.fused_deg, 72.0 / 4);
}

// One link in 20 off by 6° (wrong matches): the gate leaves them out.
TEST(OdometryYawFusion, WheelsCatchWrongVisionLinks) {
  const Rms rms = DriftRms(20, DegToRad(6.0));
  EXPECT_GT(rms.vision_deg, 60.0);  // 15 bad links, 6° each
  EXPECT_LT(rms.fused_deg, 0.3 * rms.vision_deg)
      << rms.fused_deg << "° vs " << rms.vision_deg << "°";
}

TEST(OdometryYawFusion, BiasConvergesToTheWheels) {
  OdometryYawFusion fusion(OdometryYawModel{}, 4.0);
  for (int k = 0; k < 200; ++k) {
    fusion.AddWheels(kLinkM, DegToRad(1.0) * kLinkM);  // straight, 1°/m off
    fusion.LearnBias({0.0, DegToRad(0.5) * DegToRad(0.5)});
  }
  EXPECT_NEAR(RadToDeg(fusion.bias()(0)), 1.0, 0.15);
}

TEST(OdometryYawFusion, TurnBiasIsLearntSeparately) {
  // Turning in place: the wheels see 2 % too much turn.
  OdometryYawFusion fusion(OdometryYawModel{}, 4.0);
  for (int k = 0; k < 200; ++k) {
    const double turn = (k % 2 ? 1.0 : -1.0) * DegToRad(20.0);
    fusion.AddWheels(0.0, turn * 1.02);
    fusion.LearnBias({turn, DegToRad(0.3) * DegToRad(0.3)});
  }
  EXPECT_NEAR(fusion.bias()(1), 0.02, 0.005);
  EXPECT_NEAR(fusion.bias()(0), 0.0, 1e-3);
}

TEST(OdometryYawFusion, GatesAVisionLinkThatDisagrees) {
  OdometryYawFusion fusion(OdometryYawModel{}, 4.0);
  fusion.AddWheels(0.2, DegToRad(5.0));
  bool used = true;
  // Wheels: 5° ± ~0.25°; a vision link at 25° ± 0.5° is a wrong one.
  const OdometryYawFusion::Increment fused =
      fusion.Fuse({DegToRad(25.0), DegToRad(0.5) * DegToRad(0.5)}, &used);
  EXPECT_FALSE(used);
  EXPECT_NEAR(RadToDeg(fused.yaw_rad), 5.0, 1e-9);
  // One that agrees is weighted by the inverse variances.
  const OdometryYawFusion::Increment wheels = fusion.Wheels();
  const double vision_var = wheels.variance_rad2;  // equal weights
  const OdometryYawFusion::Increment even =
      fusion.Fuse({DegToRad(5.2), vision_var}, &used);
  EXPECT_TRUE(used);
  EXPECT_NEAR(RadToDeg(even.yaw_rad), 5.1, 1e-9);
  EXPECT_NEAR(even.variance_rad2, 0.5 * vision_var, 1e-15);
}

TEST(OdometryYawFusion, WheelsVarianceGrowsWithDistanceAndTurn) {
  OdometryYawFusion fusion(OdometryYawModel{}, 4.0);
  fusion.AddWheels(0.1, 0.0);
  const double short_var = fusion.Wheels().variance_rad2;
  fusion.AddWheels(0.9, 0.0);
  const double long_var = fusion.Wheels().variance_rad2;
  fusion.AddWheels(0.0, 1.0);
  const double turned_var = fusion.Wheels().variance_rad2;
  EXPECT_LT(short_var, long_var);
  EXPECT_LT(long_var, turned_var);
  fusion.StartStretch();
  EXPECT_LT(fusion.Wheels().variance_rad2, short_var);
}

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
