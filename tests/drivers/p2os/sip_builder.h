#pragma once

// Builds standard SIP payloads as an ARCOS controller sends them, for the
// parser tests and the simulated peer.

#include <cstdint>

#include "drivers/p2os/packet.h"

namespace ltnav::drivers::p2os::test {

struct SipFields {
  bool moving = false;
  uint16_t x = 0;  // 15-bit raw units
  uint16_t y = 0;
  int16_t th = 0;  // angle units
  int16_t left_vel = 0;
  int16_t right_vel = 0;
  uint8_t battery_decivolts = 130;
  bool left_stall = false;
  bool right_stall = false;
  bool motors_enabled = true;
  uint8_t sonar_count = 0;
};

inline Bytes SipPayload(const SipFields& f) {
  Bytes p;
  auto u16 = [&p](int v) {
    p.push_back(static_cast<uint8_t>(v & 0xFF));
    p.push_back(static_cast<uint8_t>((v >> 8) & 0xFF));
  };
  p.push_back(f.moving ? 0x33 : 0x32);
  u16(f.x);
  u16(f.y);
  u16(f.th);
  u16(f.left_vel);
  u16(f.right_vel);
  p.push_back(f.battery_decivolts);
  p.push_back(f.left_stall ? 0x01 : 0x00);
  p.push_back(f.right_stall ? 0x01 : 0x00);
  u16(0);                         // control
  u16(f.motors_enabled ? 1 : 0);  // flags
  p.push_back(0);                 // compass
  p.push_back(f.sonar_count);
  for (int i = 0; i < f.sonar_count; ++i) {
    p.push_back(static_cast<uint8_t>(i));
    u16(1000);
  }
  u16(0);          // timer
  p.push_back(0);  // analog
  p.push_back(0);  // digin
  p.push_back(0);  // digout
  return p;
}

}  // namespace ltnav::drivers::p2os::test
