#pragma once

// 2-D polygon helpers for the simulated world's footprints.

#include <Eigen/Core>
#include <vector>

namespace ltnav::drivers::sim {

// Positive for a counter-clockwise polygon.
double SignedArea(const std::vector<Eigen::Vector2d>& polygon);

// Even-odd rule; points on the boundary may fall either way.
bool Contains(const std::vector<Eigen::Vector2d>& polygon,
              const Eigen::Vector2d& point);

// The distance from `point` to the segment a–b (a point when a = b).
double DistanceToSegment(const Eigen::Vector2d& point, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b);

// The distance from `point` to the polygon's boundary, negative inside
// (Contains): the signed distance field of the footprint, 1-Lipschitz in
// `point`.
double SignedDistance(const std::vector<Eigen::Vector2d>& polygon,
                      const Eigen::Vector2d& point);

// Calls `on_crossing(s)` for every proper crossing of the segment a→b with
// an edge of `polygon`, s ∈ [0, 1] the fraction along a→b.
template <typename OnCrossing>
void ForEachCrossing(const std::vector<Eigen::Vector2d>& polygon,
                     const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                     OnCrossing&& on_crossing) {
  const Eigen::Vector2d d = b - a;
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& p = polygon[i];
    const Eigen::Vector2d e = polygon[(i + 1) % n] - p;
    const double denom = d.x() * e.y() - d.y() * e.x();
    if (denom == 0.0) continue;  // parallel: grazing, not a crossing
    const Eigen::Vector2d ap = p - a;
    const double s = (ap.x() * e.y() - ap.y() * e.x()) / denom;
    const double u = (ap.x() * d.y() - ap.y() * d.x()) / denom;
    if (s < 0.0 || s > 1.0 || u < 0.0 || u > 1.0) continue;
    on_crossing(s);
  }
}

}  // namespace ltnav::drivers::sim
