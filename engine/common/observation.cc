#include "engine/common/observation.h"

#include <bit>
#include <cstring>

namespace ltnav::engine {

int HammingDistance(const Descriptor& a, const Descriptor& b) {
  int bits = 0;
  for (size_t i = 0; i < a.bytes.size(); i += 8) {
    uint64_t x = 0;
    uint64_t y = 0;
    std::memcpy(&x, a.bytes.data() + i, 8);
    std::memcpy(&y, b.bytes.data() + i, 8);
    bits += std::popcount(x ^ y);
  }
  return bits;
}

}  // namespace ltnav::engine
