#include "drivers/p2os/sip.h"

#include <cmath>

#include "engine/common/angles.h"

namespace ltnav::drivers::p2os {
namespace {

constexpr int kPositionBits = 15;
constexpr int kPositionModulus = 1 << kPositionBits;
// Bytes before the sonar readings: type, x, y, th, lvel, rvel, battery,
// two stall/bumper bytes, control, flags, compass, sonar count.
constexpr size_t kFixedPart = 1 + 2 * 5 + 1 + 2 + 2 + 2 + 1 + 1;
// After the sonar readings: timer, analog, digin, digout.
constexpr size_t kTail = 2 + 1 + 1 + 1;

uint16_t U16(std::span<const uint8_t> p, size_t at) {
  return static_cast<uint16_t>(p[at] | (p[at + 1] << 8));
}
int16_t S16(std::span<const uint8_t> p, size_t at) {
  return static_cast<int16_t>(U16(p, at));
}

// The signed change between two wrapping 15-bit counts.
int WrappedDelta(uint16_t now, uint16_t before) {
  int d = (static_cast<int>(now) - static_cast<int>(before)) % kPositionModulus;
  if (d >= kPositionModulus / 2) d -= kPositionModulus;
  if (d < -kPositionModulus / 2) d += kPositionModulus;
  return d;
}

}  // namespace

bool IsStandardSip(std::span<const uint8_t> payload) {
  return !payload.empty() && payload[0] >= 0x30 && payload[0] <= 0x34;
}

std::optional<StandardSip> ParseStandardSip(std::span<const uint8_t> p,
                                            const RobotParams& params) {
  if (!IsStandardSip(p) || p.size() < kFixedPart + kTail) return std::nullopt;
  const size_t sonar_count = p[kFixedPart - 1];
  if (p.size() < kFixedPart + 3 * sonar_count + kTail) return std::nullopt;

  StandardSip sip;
  sip.moving = p[0] == 0x33;
  sip.x_raw = U16(p, 1) & (kPositionModulus - 1);
  sip.y_raw = U16(p, 3) & (kPositionModulus - 1);
  sip.yaw_rad = engine::WrapToPi(S16(p, 5) * params.angle_conv_rad);
  sip.left_wheel_mps = S16(p, 7) * params.vel_conv_mmps / 1000.0;
  sip.right_wheel_mps = S16(p, 9) * params.vel_conv_mmps / 1000.0;
  sip.battery_v = p[11] / 10.0;
  sip.left_stall = (p[12] & 0x01) != 0;
  sip.right_stall = (p[13] & 0x01) != 0;
  sip.motors_enabled = (U16(p, 16) & 0x01) != 0;
  return sip;
}

const OdometryTracker::Pose& OdometryTracker::Update(
    const StandardSip& sip, const RobotParams& params) {
  if (!started_) {
    started_ = true;
    last_x_ = sip.x_raw;
    last_y_ = sip.y_raw;
    yaw0_rad_ = sip.yaw_rad;
    pose_ = {};
    return pose_;
  }
  // The robot's x/y are in its own start frame; rotate into ours, which
  // starts at the yaw of the first SIP.
  const double dx =
      WrappedDelta(sip.x_raw, last_x_) * params.dist_conv_mm / 1000.0;
  const double dy =
      WrappedDelta(sip.y_raw, last_y_) * params.dist_conv_mm / 1000.0;
  last_x_ = sip.x_raw;
  last_y_ = sip.y_raw;
  const double c = std::cos(-yaw0_rad_);
  const double s = std::sin(-yaw0_rad_);
  pose_.x_m += c * dx - s * dy;
  pose_.y_m += s * dx + c * dy;
  pose_.yaw_rad = engine::WrapToPi(sip.yaw_rad - yaw0_rad_);
  return pose_;
}

}  // namespace ltnav::drivers::p2os
