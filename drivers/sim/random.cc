#include "drivers/sim/random.h"

#include <cmath>

#include "engine/common/check.h"

namespace ltnav::drivers::sim {

uint64_t Mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double HashUniform(uint64_t a, uint64_t b) {
  return static_cast<double>(Mix64(Mix64(a) ^ b) >> 11) * 0x1.0p-53;
}

Random::Random(uint64_t seed, uint64_t stream)
    : engine_(Mix64(seed ^ Mix64(stream))) {}

double Random::Uniform() {
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

uint64_t Random::Index(uint64_t n) {
  LTNAV_CHECK(n > 0) << "Index of an empty range";
  // Rejection sampling: no modulo bias.
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t x = engine_();
  while (x >= limit) x = engine_();
  return x % n;
}

engine::Descriptor RandomDescriptor(Random& random) {
  engine::Descriptor d;
  for (size_t i = 0; i < d.bytes.size(); i += 8) {
    const uint64_t bits = random.Bits();
    for (size_t b = 0; b < 8; ++b)
      d.bytes[i + b] = static_cast<uint8_t>(bits >> (8 * b));
  }
  return d;
}

double Random::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u = 0.0;
  double v = 0.0;
  double s = 0.0;
  do {
    u = 2.0 * Uniform() - 1.0;
    v = 2.0 * Uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double factor = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * factor;
  has_spare_ = true;
  return u * factor;
}

}  // namespace ltnav::drivers::sim
