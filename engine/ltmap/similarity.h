#pragma once

// The similarity measure δ_t of paper Eq. 1 (engine/README.md): the
// Pseudo-Huber mean of 1 − lᵢᵀl'ᵢ over corresponding, rotation-compensated
// bearings. Used to trigger viewframes while teaching (δ_t above a threshold)
// and to detect arrival while repeating (δ_t below a threshold). Pure
// functions, thread-safe.

#include <span>

#include "engine/common/result.h"
#include "engine/geometry/bearing.h"

namespace ltnav::engine {

// 2b²(√(1 + (x/b)²) − 1): quadratic (≈ x²) for |x| ≪ b, linear with slope 2b
// for |x| ≫ b. `b` must be > 0 (the caller validated it).
double PseudoHuber(double x, double b);

// δ_t, Eq. 1: (1/N) Σ PseudoHuber(1 − referenceᵢᵀ currentᵢ, b). Entry i of
// both spans is the same landmark, both unit bearings in the route frame.
// Fails with kInvalidArgument when the sizes differ, the sets are empty or
// b is not > 0.
Result<double> DeltaT(std::span<const Bearing> reference,
                      std::span<const Bearing> current, double b);

}  // namespace ltnav::engine
