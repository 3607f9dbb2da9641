#include "engine/vision/internal/rim_circle.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace ltnav::engine::internal {

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Least-squares circle (Kåsa): x² + y² + D x + E y + F = 0.
std::optional<Circle> FitCircle(const std::vector<cv::Point2d>& points) {
  if (points.size() < 3) return std::nullopt;
  cv::Mat a(static_cast<int>(points.size()), 3, CV_64F);
  cv::Mat b(static_cast<int>(points.size()), 1, CV_64F);
  for (int i = 0; i < a.rows; ++i) {
    const cv::Point2d& p = points[i];
    a.at<double>(i, 0) = p.x;
    a.at<double>(i, 1) = p.y;
    a.at<double>(i, 2) = 1.0;
    b.at<double>(i, 0) = -(p.x * p.x + p.y * p.y);
  }
  cv::Mat x;
  if (!cv::solve(a, b, x, cv::DECOMP_SVD)) return std::nullopt;
  const double d = x.at<double>(0), e = x.at<double>(1), f = x.at<double>(2);
  const double r2 = (d * d + e * e) / 4.0 - f;
  if (!(r2 > 0.0)) return std::nullopt;
  return Circle{{-d / 2.0, -e / 2.0}, std::sqrt(r2)};
}

std::optional<Circle> FitCircleTrimmed(const std::vector<cv::Point2d>& points,
                                       std::vector<cv::Point2d>* inliers) {
  std::optional<Circle> fit = FitCircle(points);
  std::vector<cv::Point2d> kept;
  for (int round = 0; round < kRefitRounds && fit; ++round) {
    std::vector<double> residuals;
    for (const cv::Point2d& p : points) {
      residuals.push_back(std::abs(cv::norm(p - fit->centre) - fit->radius));
    }
    std::vector<double> sorted = residuals;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2,
                     sorted.end());
    const double keep = std::max(kMinRimTolPx, 2.0 * sorted[sorted.size() / 2]);
    kept.clear();
    for (size_t i = 0; i < points.size(); ++i) {
      if (residuals[i] <= keep) kept.push_back(points[i]);
    }
    fit = FitCircle(kept);
  }
  if (inliers) *inliers = std::move(kept);
  return fit;
}

}  // namespace ltnav::engine::internal
