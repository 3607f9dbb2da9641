#include "engine/vision/ring_estimator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "engine/common/angles.h"
#include "engine/vision/internal/rim_circle.h"
#include "engine/vision/internal/texture_rim.h"

namespace ltnav::engine {
namespace {

using internal::Circle;
using internal::FindTextureRim;
using internal::FitCircle;
using internal::FitCircleTrimmed;
using internal::kBorderPx;
using internal::kDistinctFraction;
using internal::kMaxRadiusFraction;
using internal::kMinRadiusFraction;
using internal::kMinRefineFraction;
using internal::kMinRimTolPx;
using internal::kRefitRounds;
using internal::kWorkingHeightPx;
using internal::Median;
using internal::TextureResult;

// Edge points within this fraction of the radius (at least kMinRimTolPx) of
// a circle support it.
constexpr double kRimInlierFraction = 0.01;
// The rim's polarity is read this far inside and outside the edge.
constexpr double kPolarityStepPx = 3.0;
constexpr size_t kMaxEdgePoints = 3000;
constexpr int kRansacIterations = 500;
// Where the mask threshold lies between Otsu's (0) and the dark mean (1).
constexpr double kDarkToOtsu = 0.5;
// Rays cast from the centre to find the dark centre's edge.
constexpr int kCentreRays = 180;
// The dark centre ends where this many consecutive samples are bright.
constexpr int kBrightRunPx = 3;
// The dark centre is sought inside this fraction of the outer radius.
constexpr double kMaxCentreFraction = 0.6;

// RefineRim: rays, search windows (fractions of the radius), the smallest
// step that counts as the rim (grey levels over 2·kStepPx); the share of rays
// that must find one is kMinRefineFraction.
constexpr int kRefineRays = 360;
constexpr double kRefineWindows[] = {0.12, 0.06, 0.03};
constexpr double kMinRimStep = 20.0;
constexpr double kStepPx = 1.5;
// Rim hypotheses refined and compared by their support on the grey image;
// hypotheses closer than kDistinctFraction of the radius are one.
constexpr size_t kRimCandidates = 4;
// A rim is accepted when at least this share of the rays where it lies
// inside the image step on it. Measured on 54 images of 4 real mirrors:
// correct rims 0.72–1.0, the two wrong ones 0.50 and 0.53, the mini_omni
// mirror (no dark surround) 0.32–0.51.
constexpr double kMinRimSupport = 0.6;

// Edge points of the bright mask: pixels whose right or lower neighbour
// differs, away from the image border (where the image clips the disc).
std::vector<cv::Point2d> MaskEdges(const cv::Mat& bright) {
  std::vector<cv::Point2d> edges;
  for (int v = kBorderPx; v < bright.rows - kBorderPx; ++v) {
    const uint8_t* row = bright.ptr<uint8_t>(v);
    const uint8_t* below = bright.ptr<uint8_t>(v + 1);
    for (int u = kBorderPx; u < bright.cols - kBorderPx; ++u) {
      if (row[u] != row[u + 1] || row[u] != below[u]) {
        // Pixel (u, v) covers [u, u+1) x [v, v+1); its edge is at u + 1.
        edges.emplace_back(u + 1.0, v + 1.0);
      }
    }
  }
  return edges;
}

bool BrightAt(const cv::Mat& bright, const cv::Point2d& p) {
  const int u = static_cast<int>(std::floor(p.x));
  const int v = static_cast<int>(std::floor(p.y));
  if (u < 0 || v < 0 || u >= bright.cols || v >= bright.rows) return false;
  return bright.at<uint8_t>(v, u) != 0;
}

// An edge point on `circle` with the bright side inwards: the rim of a
// bright disc, not the outline of a dark ring around it.
bool OnRim(const cv::Mat& bright, const Circle& circle, const cv::Point2d& p,
           double tol) {
  const cv::Point2d d = p - circle.centre;
  const double r = std::sqrt(d.dot(d));
  if (!(std::abs(r - circle.radius) < tol) || r == 0.0) return false;
  const cv::Point2d step = d * (kPolarityStepPx / r);
  return BrightAt(bright, p - step) && !BrightAt(bright, p + step);
}

std::optional<Circle> CircleThrough(const cv::Point2d& a, const cv::Point2d& b,
                                    const cv::Point2d& c) {
  const double d =
      2.0 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
  if (std::abs(d) < 1e-9) return std::nullopt;
  const double a2 = a.dot(a), b2 = b.dot(b), c2 = c.dot(c);
  const cv::Point2d centre(
      (a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d,
      (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d);
  return Circle{centre, cv::norm(a - centre)};
}

// RANSAC over the mask's edge points (fixed seed: deterministic), then a
// least-squares refit on the inliers. The kRimCandidates best distinct
// hypotheses, best first: the most supported mask edge is not always the rim
// (a dark ring around the mirror has two circular edges).
std::vector<Circle> FindRims(const cv::Mat& bright) {
  std::vector<cv::Point2d> edges = MaskEdges(bright);
  if (edges.size() < 3) return {};
  if (edges.size() > kMaxEdgePoints) {
    std::vector<cv::Point2d> thinned;
    const double stride = static_cast<double>(edges.size()) / kMaxEdgePoints;
    for (size_t i = 0; i < kMaxEdgePoints; ++i) {
      thinned.push_back(edges[static_cast<size_t>(i * stride)]);
    }
    edges = std::move(thinned);
  }
  const double min_radius =
      kMinRadiusFraction * std::min(bright.cols, bright.rows);
  const double max_radius =
      kMaxRadiusFraction * std::max(bright.cols, bright.rows);
  const cv::Rect2d inside(0, 0, bright.cols, bright.rows);
  std::mt19937 random(/*seed=*/7);
  std::uniform_int_distribution<size_t> pick(0, edges.size() - 1);
  std::vector<std::pair<int, Circle>> ranked;  // inliers, circle
  for (int i = 0; i < kRansacIterations; ++i) {
    const std::optional<Circle> c = CircleThrough(
        edges[pick(random)], edges[pick(random)], edges[pick(random)]);
    if (!c || !(c->radius >= min_radius) || !(c->radius <= max_radius) ||
        !inside.contains(c->centre)) {
      continue;
    }
    const double tol = std::max(kMinRimTolPx, kRimInlierFraction * c->radius);
    int inliers = 0;
    for (const cv::Point2d& p : edges) inliers += OnRim(bright, *c, p, tol);
    ranked.push_back({inliers, *c});
  }
  std::stable_sort(
      ranked.begin(), ranked.end(),
      [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<Circle> out;
  for (const auto& [inliers, candidate] : ranked) {
    if (out.size() == kRimCandidates || inliers == 0) break;
    const bool distinct =
        std::none_of(out.begin(), out.end(), [&](const Circle& o) {
          return cv::norm(o.centre - candidate.centre) <
                     kDistinctFraction * o.radius &&
                 std::abs(o.radius - candidate.radius) <
                     kDistinctFraction * o.radius;
        });
    if (distinct) out.push_back(candidate);
  }
  for (Circle& candidate : out) {
    std::optional<Circle> best = candidate;
    for (int round = 0; round < kRefitRounds && best; ++round) {
      const double tol =
          std::max(kMinRimTolPx, kRimInlierFraction * best->radius);
      std::vector<cv::Point2d> inliers;
      for (const cv::Point2d& p : edges) {
        if (OnRim(bright, *best, p, tol)) inliers.push_back(p);
      }
      const std::optional<Circle> refit = FitCircle(inliers);
      if (!refit) break;
      best = refit;
    }
    candidate = *best;
  }
  return out;
}

// Bilinear grey level at (x, y), OpenCV pixel centres; nullopt outside.
std::optional<double> GreyAt(const cv::Mat& grey, double x, double y) {
  const int u = static_cast<int>(std::floor(x));
  const int v = static_cast<int>(std::floor(y));
  if (u < 0 || v < 0 || u + 1 >= grey.cols || v + 1 >= grey.rows)
    return std::nullopt;
  const double fx = x - u, fy = y - v;
  const uint8_t* r0 = grey.ptr<uint8_t>(v);
  const uint8_t* r1 = grey.ptr<uint8_t>(v + 1);
  return (1 - fy) * ((1 - fx) * r0[u] + fx * r0[u + 1]) +
         fy * ((1 - fx) * r1[u] + fx * r1[u + 1]);
}

// Refines the rim on the grey image: along rays from the centre, the
// strongest bright-to-dark step near the circle, then a least-squares circle
// through those points without the worst of them (the checkerboard or dark
// scene content at the rim), in shrinking windows. The mask's edge follows
// the threshold, which dark content next to the rim pulls inwards; the
// steepest step does not move with it.
Circle RefineRim(const cv::Mat& grey, Circle rim) {
  for (const double window : kRefineWindows) {
    std::vector<cv::Point2d> points;
    for (int k = 0; k < kRefineRays; ++k) {
      const double phi = 2.0 * kPi * k / kRefineRays;
      const cv::Point2d dir(std::cos(phi), std::sin(phi));
      double best_step = -kMinRimStep;
      std::optional<cv::Point2d> best;
      for (double r = rim.radius * (1.0 - window);
           r <= rim.radius * (1.0 + window); r += 0.5) {
        const cv::Point2d p = rim.centre + r * dir;
        if (p.x < kBorderPx || p.y < kBorderPx || p.x > grey.cols - kBorderPx ||
            p.y > grey.rows - kBorderPx) {
          break;  // where the image clips the disc
        }
        const std::optional<double> in =
            GreyAt(grey, p.x - kStepPx * dir.x, p.y - kStepPx * dir.y);
        const std::optional<double> out =
            GreyAt(grey, p.x + kStepPx * dir.x, p.y + kStepPx * dir.y);
        if (!in || !out) break;
        const double step = *out - *in;  // negative: bright inside
        if (step < best_step) {
          best_step = step;
          best = p;
        }
      }
      if (best) points.push_back(*best);
    }
    if (points.size() < static_cast<size_t>(kMinRefineFraction * kRefineRays))
      return rim;
    const std::optional<Circle> fit = FitCircleTrimmed(points);
    if (!fit || std::abs(fit->radius - rim.radius) > window * rim.radius)
      return rim;
    rim = *fit;
  }
  return rim;
}

// The share of the rays (of kRefineRays) on which `rim` lies inside the
// image along which the grey image steps from bright to dark by at least
// kMinRimStep within a pixel or two of it.
double RimSupport(const cv::Mat& grey, const Circle& rim) {
  int support = 0;
  int visible = 0;
  for (int k = 0; k < kRefineRays; ++k) {
    const double phi = 2.0 * kPi * k / kRefineRays;
    const cv::Point2d dir(std::cos(phi), std::sin(phi));
    const cv::Point2d on = rim.centre + rim.radius * dir;
    const double edge = kBorderPx + kStepPx + 2.0;
    if (on.x < edge || on.y < edge || on.x > grey.cols - edge ||
        on.y > grey.rows - edge) {
      continue;  // where the image clips the disc
    }
    ++visible;
    for (double dr = -2.0; dr <= 2.0; dr += 0.5) {
      const cv::Point2d p = rim.centre + (rim.radius + dr) * dir;
      const std::optional<double> in =
          GreyAt(grey, p.x - kStepPx * dir.x, p.y - kStepPx * dir.y);
      const std::optional<double> out =
          GreyAt(grey, p.x + kStepPx * dir.x, p.y + kStepPx * dir.y);
      if (in && out && *out - *in <= -kMinRimStep) {
        ++support;
        break;
      }
    }
  }
  return visible > 0 ? static_cast<double>(support) / visible : 0.0;
}

// The median radius, over rays from the centre, at which the dark centre
// gives way to the bright mirror.
double DarkCentreRadius(const cv::Mat& bright, const Circle& rim) {
  std::vector<double> radii;
  const double max_radius = rim.radius * kMaxCentreFraction;
  for (int k = 0; k < kCentreRays; ++k) {
    const double phi = 2.0 * kPi * k / kCentreRays;
    const double c = std::cos(phi), s = std::sin(phi);
    bool seen_dark = false;
    int run = 0;
    for (double r = 1.0; r < max_radius; r += 1.0) {
      const int u = static_cast<int>(std::floor(rim.centre.x + r * c));
      const int v = static_cast<int>(std::floor(rim.centre.y + r * s));
      if (u < 0 || v < 0 || u >= bright.cols || v >= bright.rows) break;
      if (bright.at<uint8_t>(v, u) == 0) {
        seen_dark = true;
        run = 0;
        continue;
      }
      if (seen_dark && ++run == kBrightRunPx) {
        radii.push_back(r - kBrightRunPx + 1);
        break;
      }
    }
  }
  if (radii.empty()) return 0.0;
  std::nth_element(radii.begin(), radii.begin() + radii.size() / 2,
                   radii.end());
  return radii[radii.size() / 2];
}

}  // namespace

Result<RingCalibration> EstimateRingCalibration(
    const cv::Mat& image, const RingEstimateOptions& options) {
  if (image.empty() || image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3)) {
    return InvalidArgument("image must be a non-empty 8-bit grey or BGR image");
  }
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  const double scale =
      std::min(1.0, static_cast<double>(kWorkingHeightPx) / grey.rows);
  cv::Mat small, smooth, bright;
  if (scale < 1.0) {
    cv::resize(grey, small, cv::Size(), scale, scale, cv::INTER_AREA);
  } else {
    small = grey;
  }
  cv::GaussianBlur(small, smooth, cv::Size(5, 5), 0.0);
  // Otsu's threshold splits the mirror's own contents when they are
  // brighter than the rim's surroundings by much (a parabolic mirror showing
  // ceiling lights); halfway between it and the dark class's mean keeps the
  // whole disc bright and the background dark.
  const double otsu = cv::threshold(smooth, bright, 0.0, 255.0,
                                    cv::THRESH_BINARY | cv::THRESH_OTSU);
  const double dark_mean = cv::mean(smooth, ~bright)[0];
  cv::threshold(smooth, bright,
                kDarkToOtsu * dark_mean + (1.0 - kDarkToOtsu) * otsu, 255.0,
                cv::THRESH_BINARY);
  cv::morphologyEx(bright, bright, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));

  // A bright disc on a dark surround: the mask's circular edge, refined on
  // the grey image, when it steps from bright to dark all round.
  std::vector<Circle> candidates = FindRims(bright);
  Circle rim;
  double rim_support = 0.0;
  for (size_t i = 0; i < candidates.size(); ++i) {
    const Circle refined = RefineRim(smooth, candidates[i]);
    const double support = RimSupport(smooth, refined);
    if (i == 0 || support > rim_support) {
      rim = refined;
      rim_support = support;
    }
  }
  if (!(rim_support >= kMinRimSupport)) {
    // No dark surround: the texture boundary, on a copy exactly
    // kWorkingHeightPx tall (its constants are in those pixels).
    const double texture_scale =
        static_cast<double>(kWorkingHeightPx) / grey.rows;
    cv::Mat work;
    cv::resize(grey, work, cv::Size(), texture_scale, texture_scale,
               texture_scale < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
    const TextureResult texture = FindTextureRim(work);
    if (!texture.rim) {
      const std::string dark =
          candidates.empty()
              ? "no circular edge with the bright side inwards"
              : "the best circle steps from bright to dark on " +
                    std::to_string(
                        static_cast<int>(std::lround(100.0 * rim_support))) +
                    "% of its visible length (rule >= " +
                    std::to_string(
                        static_cast<int>(std::lround(100.0 * kMinRimSupport))) +
                    "%)";
      return FailedPrecondition(
          "no mirror rim found: as a bright disc on a dark "
          "surround, " +
          dark + "; as a texture boundary, " + texture.why_not);
    }
    // Back to the mask's pixels, where the dark centre is sought.
    rim.centre = texture.rim->centre * (scale / texture_scale);
    rim.radius = texture.rim->radius * (scale / texture_scale);
  }
  const double margin = options.margin_fraction * rim.radius;

  RingCalibration c;
  c.image_width_px = grey.cols;
  c.image_height_px = grey.rows;
  c.centre_x_px = rim.centre.x / scale;
  c.centre_y_px = rim.centre.y / scale;
  c.outer_radius_px = (rim.radius - margin) / scale;
  c.inner_radius_px = std::min((DarkCentreRadius(bright, rim) + margin) / scale,
                               c.outer_radius_px / 2);
  c.elevation_at_inner_rad = options.elevation_at_inner_rad;
  c.elevation_at_outer_rad = options.elevation_at_outer_rad;
  if (Status s = c.Validate(); !s) {
    return FailedPrecondition("estimated ring is not valid: " +
                              s.error().message);
  }
  return c;
}

}  // namespace ltnav::engine
