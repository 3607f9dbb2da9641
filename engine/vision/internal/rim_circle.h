#pragma once

// What the two rim searches of the ring estimator share (the bright disc on
// a dark surround in ring_estimator.cc, the texture boundary in
// texture_rim.cc): the circle, its fit, and the constants both read.
// Private to engine/vision.

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

namespace ltnav::engine::internal {

// Points this close to the image border are where the image clips the
// disc, not its rim.
inline constexpr int kBorderPx = 3;
// An edge point within this many pixels of a circle always supports it.
inline constexpr double kMinRimTolPx = 1.0;
// The rim's radius lies between these fractions of the image's smaller and
// larger side.
inline constexpr double kMinRadiusFraction = 0.15;
inline constexpr double kMaxRadiusFraction = 0.75;
// Rounds of refitting a circle to the points that support it.
inline constexpr int kRefitRounds = 3;
// Work on a copy at most this tall: the rim is large, detail does not help.
// The texture boundary's lengths are in pixels of a copy exactly this tall.
inline constexpr int kWorkingHeightPx = 480;
// A refinement counts when at least this share of its rays find the rim.
inline constexpr double kMinRefineFraction = 0.3;
// Rim hypotheses closer than this fraction of the radius are one.
inline constexpr double kDistinctFraction = 0.05;

struct Circle {
  cv::Point2d centre;
  double radius = 0.0;
};

// The median of `v` (the upper one of an even count); `v` not empty.
double Median(std::vector<double> v);

// Least-squares circle (Kåsa) through `points`; nullopt for fewer than
// three or a degenerate fit.
std::optional<Circle> FitCircle(const std::vector<cv::Point2d>& points);

// FitCircle(points), then kRefitRounds times refit to the points within
// max(kMinRimTolPx, twice the median residual) of the last fit; nullopt as
// soon as a fit fails. `inliers`, when given, gets the points of the last
// refit.
std::optional<Circle> FitCircleTrimmed(
    const std::vector<cv::Point2d>& points,
    std::vector<cv::Point2d>* inliers = nullptr);

}  // namespace ltnav::engine::internal
