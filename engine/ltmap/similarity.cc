#include "engine/ltmap/similarity.h"

#include <cmath>
#include <cstddef>
#include <string>

#include "engine/common/validate.h"

namespace ltnav::engine {

double PseudoHuber(double x, double b) {
  const double r = x / b;
  // √(1 + r²) − 1 written as r² / (√(1 + r²) + 1): no cancellation for the
  // tiny residuals of far landmarks (x ~ 1e-8).
  return 2.0 * b * b * (r * r / (std::sqrt(1.0 + r * r) + 1.0));
}

Result<double> DeltaT(std::span<const Bearing> reference,
                      std::span<const Bearing> current, double b) {
  if (Status s = RequirePositive("b", b); !s) return s.error();
  if (reference.size() != current.size()) {
    return InvalidArgument("reference has " + std::to_string(reference.size()) +
                           " bearings but current has " +
                           std::to_string(current.size()) +
                           "; they must correspond one to one");
  }
  if (reference.empty()) {
    return InvalidArgument("delta_t needs at least 1 correspondence, got 0");
  }
  double sum = 0.0;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    sum += PseudoHuber(1.0 - reference[i].dot(current[i]), b);
  }
  return sum / static_cast<double>(reference.size());
}

}  // namespace ltnav::engine
