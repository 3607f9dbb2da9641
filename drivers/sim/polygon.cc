#include "drivers/sim/polygon.h"

#include <algorithm>
#include <limits>

namespace ltnav::drivers::sim {

double SignedArea(const std::vector<Eigen::Vector2d>& polygon) {
  double twice = 0.0;
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[(i + 1) % n];
    twice += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * twice;
}

bool Contains(const std::vector<Eigen::Vector2d>& polygon,
              const Eigen::Vector2d& point) {
  bool inside = false;
  const size_t n = polygon.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > point.y()) != (b.y() > point.y()) &&
        point.x() <
            (b.x() - a.x()) * (point.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

double DistanceToSegment(const Eigen::Vector2d& point, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double u =
      len2 > 0.0 ? std::clamp((point - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (point - (a + u * ab)).norm();
}

double SignedDistance(const std::vector<Eigen::Vector2d>& polygon,
                      const Eigen::Vector2d& point) {
  double d = std::numeric_limits<double>::infinity();
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i)
    d = std::min(d, DistanceToSegment(point, polygon[i], polygon[(i + 1) % n]));
  return Contains(polygon, point) ? -d : d;
}

}  // namespace ltnav::drivers::sim
