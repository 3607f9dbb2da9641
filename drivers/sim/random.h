#pragma once

// Seeded randomness for the simulator. std::mt19937_64 is specified to the
// bit by the standard, but the std:: distributions are not; the draws below
// are written out so that the same seed gives the same run bit for bit on
// any standard library.

#include <cstdint>
#include <random>

#include "engine/common/observation.h"

namespace ltnav::drivers::sim {

// Thread-compatible. Each simulator part owns its own stream, derived from
// the run seed and a stream name, so adding draws to one part never shifts
// the numbers another part sees.
class Random {
 public:
  explicit Random(uint64_t seed) : engine_(seed) {}
  // A stream for `stream` (a fixed constant per part) under `seed`.
  Random(uint64_t seed, uint64_t stream);

  uint64_t Bits() { return engine_(); }
  // Uniform in [0, 1).
  double Uniform();
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform in [0, n); n > 0.
  uint64_t Index(uint64_t n);
  bool Bernoulli(double p) { return Uniform() < p; }
  // Standard normal (Marsaglia polar method).
  double Normal();
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

// 512 uniformly random bits.
engine::Descriptor RandomDescriptor(Random& random);

// SplitMix64 finaliser: a fixed, well-mixed hash of 64 bits.
uint64_t Mix64(uint64_t x);

// A uniform number in [0, 1) that depends only on (a, b): stateless, for
// properties drawn on demand (e.g. per-bit thresholds of a descriptor).
double HashUniform(uint64_t a, uint64_t b);

}  // namespace ltnav::drivers::sim
