#pragma once

// Which robot base to drive, as configuration names it (no code changes to
// switch robots): "sim", "p2os:/dev/ttyS0" (a Pioneer on a serial line) or
// "udp:HOST:PORT" (the generic cmd_vel base, drivers/udp/udp_base.h).

#include <string>

#include "engine/common/result.h"

namespace ltnav::drivers {

struct BaseSpec {
  enum class Kind { kSim, kP2os, kUdp };
  Kind kind = Kind::kSim;
  std::string device;  // kP2os: serial device path
  std::string host;    // kUdp: IP literal
  int port = 0;        // kUdp

  std::string ToString() const;
};

// Parses a base name; the error names the rule and the value.
engine::Result<BaseSpec> ParseBaseSpec(const std::string& text);

}  // namespace ltnav::drivers
