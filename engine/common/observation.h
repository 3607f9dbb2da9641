#pragma once

// What a camera frame gives the engine (engine/README.md): landmarks seen from
// the robot, each a bearing in the body frame plus a binary descriptor.
// Produced by the vision front-end from real images, or by the simulator.

#include <array>
#include <cstdint>
#include <vector>

#include "engine/common/time.h"
#include "engine/geometry/bearing.h"

namespace ltnav::engine {

// A 512-bit BRISK descriptor (64 bytes), compared by Hamming distance.
struct Descriptor {
  std::array<uint8_t, 64> bytes{};

  friend bool operator==(const Descriptor&, const Descriptor&) = default;
};

// The number of differing bits, 0..512.
int HammingDistance(const Descriptor& a, const Descriptor& b);

struct LandmarkObservation {
  Bearing bearing_in_body;  // unit vector, body frame (REP-103)
  Descriptor descriptor;
};

// One camera frame's landmarks. `stamp` is the capture time from the
// driver's clock; the engine reads time only from here.
struct Observation {
  Timestamp stamp;
  std::vector<LandmarkObservation> landmarks;
};

}  // namespace ltnav::engine
