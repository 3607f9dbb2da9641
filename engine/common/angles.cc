#include "engine/common/angles.h"

#include <algorithm>
#include <cstddef>

#include "engine/common/check.h"

namespace ltnav::engine {

double CircularMean(const std::vector<double>& angles_rad) {
  LTNAV_CHECK(!angles_rad.empty()) << "circular mean of no angles";
  double sum_sin = 0.0;
  double sum_cos = 0.0;
  for (const double a : angles_rad) {
    sum_sin += std::sin(a);
    sum_cos += std::cos(a);
  }
  return WrapToPi(std::atan2(sum_sin, sum_cos));
}

double CircularMedian(std::vector<double> angles_rad) {
  LTNAV_CHECK(!angles_rad.empty()) << "circular median of no angles";
  const double centre = CircularMean(angles_rad);  // φ̄, Eq. 7
  // mod(φ − φ̄ + π, 2π) in [0, 2π): the cut sits opposite the centre.
  for (double& a : angles_rad) a = WrapToPi(a - centre) + kPi;
  const std::size_t n = angles_rad.size();
  const std::size_t mid = n / 2;
  std::nth_element(angles_rad.begin(), angles_rad.begin() + mid,
                   angles_rad.end());
  double median = angles_rad[mid];
  if (n % 2 == 0) {
    const double lower =
        *std::max_element(angles_rad.begin(), angles_rad.begin() + mid);
    median = 0.5 * (lower + median);
  }
  return WrapToPi(median + centre - kPi);
}

}  // namespace ltnav::engine
