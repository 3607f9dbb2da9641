#include "engine/vision/internal/texture_rim.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "engine/common/angles.h"

namespace ltnav::engine::internal {
namespace {

// --- Rims without a dark surround -----------------------------------------
//
// A mirror in a bright housing (or a glass tube) has no dark ring around it:
// the rim shows as a thin line of either polarity, and outside it the
// housing is out of focus and smooth while the mirror shows the scene
// sharply. The rim is then the circle on which most rays meet a radial edge
// and beyond which few do: the texture boundary. All lengths below are in
// pixels of a working copy exactly kWorkingHeightPx tall, so they hold at
// any image size.

// Gradient magnitude (grey levels per pixel, after a σ = kTextureBlurPx
// blur) above which a pixel is an edge, and the share of it that must point
// along the ray for the edge to lie on a circle about the centre.
constexpr double kTextureBlurPx = 1.0;
constexpr double kEdgeGradient = 4.0;
constexpr double kRadialShare = 0.9;
// An edge within this distance of the circle, along the ray, supports it.
constexpr double kEdgeReachPx = 1.0;
constexpr int kTextureRays = 360;
// The support profile's radial step; the per-ray refinement does the rest.
constexpr double kProfileStepPx = 1.0;
// Centre votes: at most this many edge pixels, each voting along its
// gradient line (strong edges only), and the distinct centre peaks tried.
constexpr double kVoteGradient = 8.0;
constexpr size_t kMaxVoters = 20000;
constexpr int kCentreHypotheses = 3;
constexpr int kTextureRounds = 3;
// Beyond the rim, the band [1 + kOutsideNear, 1 + kOutsideFar] · r is the
// housing; its support must stay low.
constexpr double kOutsideNear = 0.04;
constexpr double kOutsideFar = 0.15;
// Per-ray refinement window (± px) around the texture boundary.
constexpr double kTextureRefinePx = 3.0;
// The camera's reflection: sought within this share of the rim's radius of
// the rim's centre, from kMinReflectionPx to kMaxReflectionFraction of the
// rim's radius, with radial edges on kMinReflectionSupport of its rays.
// The rim's own centre must agree with it within kMaxCentreDisagreement of
// the radius.
constexpr double kReflectionSearchFraction = 0.05;
constexpr double kMinReflectionPx = 4.0;
constexpr double kMaxReflectionFraction = 0.12;
constexpr double kMinReflectionSupport = 0.8;
constexpr int kReflectionRays = 90;
constexpr double kMaxCentreDisagreement = 0.04;
constexpr double kPeakShare = 0.6;
// The radius is sought from kRadiusWindowInPx inside to kRadiusWindowOutPx
// outside the texture boundary.
constexpr double kRadiusWindowInPx = 6.0;
constexpr double kRadiusWindowOutPx = 8.0;
// Acceptance: support on the rim, the highest support in the housing band,
// and the share of the rim's rays that lie inside the image.
constexpr double kMinTextureSupport = 0.55;
constexpr double kMaxOutsideSupport = 0.3;
constexpr double kMinVisibleShare = 0.6;

struct Gradients {
  cv::Mat gx, gy;  // CV_32F
};

Gradients ComputeGradients(const cv::Mat& grey) {
  cv::Mat f;
  grey.convertTo(f, CV_32F);
  cv::GaussianBlur(f, f, cv::Size(0, 0), kTextureBlurPx);
  Gradients g;
  // Sobel 3x3 sums 8 differences of 1 px: /8 gives grey levels per pixel.
  cv::Sobel(f, g.gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(f, g.gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  return g;
}

// Whether the pixel nearest to (x, y) (continuous coordinates) is an edge
// pointing along `dir`; false outside the image.
bool RadialEdgeAt(const Gradients& g, double x, double y,
                  const cv::Point2d& dir) {
  const int u = static_cast<int>(std::floor(x));
  const int v = static_cast<int>(std::floor(y));
  if (u < 1 || v < 1 || u + 1 >= g.gx.cols || v + 1 >= g.gx.rows) return false;
  const float a = g.gx.at<float>(v, u), b = g.gy.at<float>(v, u);
  const double m = std::hypot(a, b);
  return m > kEdgeGradient &&
         std::abs(a * dir.x + b * dir.y) > kRadialShare * m;
}

struct TextureScore {
  double support = 0.0;  // share of the visible rays with an edge on the circle
  double visible = 0.0;  // share of the rays whose circle point is inside
};

TextureScore TextureSupport(const Gradients& g, const Circle& c,
                            int rays = kTextureRays) {
  int visible = 0, support = 0;
  for (int k = 0; k < rays; ++k) {
    const double phi = 2.0 * kPi * k / rays;
    const cv::Point2d dir(std::cos(phi), std::sin(phi));
    const cv::Point2d on = c.centre + c.radius * dir;
    const double edge = kBorderPx + kEdgeReachPx;
    if (on.x < edge || on.y < edge || on.x > g.gx.cols - edge ||
        on.y > g.gx.rows - edge) {
      continue;
    }
    ++visible;
    for (double dr = -kEdgeReachPx; dr <= kEdgeReachPx + 1e-9; dr += 0.5) {
      const cv::Point2d p = on + dr * dir;
      if (RadialEdgeAt(g, p.x, p.y, dir)) {
        ++support;
        break;
      }
    }
  }
  TextureScore s;
  s.visible = static_cast<double>(visible) / rays;
  s.support = visible > 0 ? static_cast<double>(support) / visible : 0.0;
  return s;
}

// Support over radii [min_r, max_r] in kProfileStepPx steps about `centre`.
std::vector<double> SupportProfile(const Gradients& g,
                                   const cv::Point2d& centre, double min_r,
                                   double max_r) {
  std::vector<double> profile;
  for (double r = min_r; r <= max_r; r += kProfileStepPx) {
    const TextureScore s = TextureSupport(g, {centre, r});
    profile.push_back(
        s.visible * kTextureRays >= 0.25 * kTextureRays ? s.support : 0.0);
  }
  return profile;
}

struct TextureRim {
  Circle circle;
  double support = 0.0;
  double outside = 0.0;  // highest support in the housing band
};

// The texture boundary about `centre`: the radius whose support most
// exceeds the highest support in the band outside it.
TextureRim BoundaryAbout(const Gradients& g, const cv::Point2d& centre,
                         double min_r, double max_r) {
  const double far_r = max_r * (1.0 + kOutsideFar);
  const std::vector<double> profile = SupportProfile(g, centre, min_r, far_r);
  TextureRim best;
  double best_contrast = -1.0;
  for (size_t i = 0; i < profile.size(); ++i) {
    const double r = min_r + kProfileStepPx * i;
    if (r > max_r) break;
    double outside = 0.0;
    for (size_t j = i; j < profile.size(); ++j) {
      const double rj = min_r + kProfileStepPx * j;
      if (rj < r * (1.0 + kOutsideNear)) continue;
      if (rj > r * (1.0 + kOutsideFar)) break;
      outside = std::max(outside, profile[j]);
    }
    if (profile[i] - outside > best_contrast) {
      best_contrast = profile[i] - outside;
      best = {{centre, r}, profile[i], outside};
    }
  }
  return best;
}

// Centres of concentric structure: every strong edge votes along its
// gradient line, on both sides, at the distances a rim may have.
std::vector<cv::Point2d> VoteCentres(const Gradients& g, double min_r,
                                     double max_r) {
  std::vector<cv::Point> voters;
  for (int v = kBorderPx; v < g.gx.rows - kBorderPx; ++v) {
    for (int u = kBorderPx; u < g.gx.cols - kBorderPx; ++u) {
      if (std::hypot(g.gx.at<float>(v, u), g.gy.at<float>(v, u)) >
          kVoteGradient) {
        voters.emplace_back(u, v);
      }
    }
  }
  const size_t stride = std::max<size_t>(1, voters.size() / kMaxVoters + 1);
  cv::Mat votes = cv::Mat::zeros(g.gx.size(), CV_32F);
  for (size_t i = 0; i < voters.size(); i += stride) {
    const cv::Point q = voters[i];
    const double a = g.gx.at<float>(q), b = g.gy.at<float>(q);
    const double m = std::hypot(a, b);
    for (const double side : {-1.0, 1.0}) {
      for (double t = min_r; t <= max_r; t += 1.0) {
        const int u =
            static_cast<int>(std::lround(q.x + 0.5 + side * t * a / m - 0.5));
        const int v =
            static_cast<int>(std::lround(q.y + 0.5 + side * t * b / m - 0.5));
        if (u < 0 || v < 0 || u >= votes.cols || v >= votes.rows) break;
        votes.at<float>(v, u) += 1.0f;
      }
    }
  }
  cv::GaussianBlur(votes, votes, cv::Size(0, 0), 2.0);
  std::vector<cv::Point2d> centres;
  for (int h = 0; h < kCentreHypotheses; ++h) {
    double peak = 0.0;
    cv::Point at;
    cv::minMaxLoc(votes, nullptr, &peak, nullptr, &at);
    if (!(peak > 0.0)) break;
    centres.emplace_back(at.x + 0.5, at.y + 0.5);
    cv::circle(votes, at, static_cast<int>(kDistinctFraction * min_r * 4),
               cv::Scalar(0), -1);
  }
  return centres;
}

// Per ray, the strongest radial edge within ±kTextureRefinePx of the circle
// (nearer ones preferred), then a trimmed least-squares circle through
// them, in rounds. `kept` receives the points of the last fit.
Circle RefineTextureRim(const Gradients& g, Circle rim,
                        std::vector<cv::Point2d>* kept,
                        bool fixed_centre = false) {
  for (int round = 0; round < kRefitRounds; ++round) {
    std::vector<cv::Point2d> points;
    for (int k = 0; k < kTextureRays; ++k) {
      const double phi = 2.0 * kPi * k / kTextureRays;
      const cv::Point2d dir(std::cos(phi), std::sin(phi));
      double best = 0.0;
      std::optional<cv::Point2d> at;
      for (double dr = -kTextureRefinePx; dr <= kTextureRefinePx + 1e-9;
           dr += 0.25) {
        const cv::Point2d p = rim.centre + (rim.radius + dr) * dir;
        const int u = static_cast<int>(std::floor(p.x));
        const int v = static_cast<int>(std::floor(p.y));
        if (u < kBorderPx || v < kBorderPx || u >= g.gx.cols - kBorderPx ||
            v >= g.gx.rows - kBorderPx) {
          break;
        }
        const double radial = std::abs(g.gx.at<float>(v, u) * dir.x +
                                       g.gy.at<float>(v, u) * dir.y);
        const double weight = radial / (1.0 + std::abs(dr));
        if (RadialEdgeAt(g, p.x, p.y, dir) && weight > best) {
          best = weight;
          at = p;
        }
      }
      if (at) points.push_back(*at);
    }
    if (points.size() < static_cast<size_t>(kMinRefineFraction * kTextureRays))
      return rim;
    if (fixed_centre) {
      // Only the radius: the points within the median's tolerance.
      std::vector<double> radii;
      for (const cv::Point2d& p : points)
        radii.push_back(cv::norm(p - rim.centre));
      const double median = Median(radii);
      if (kept) kept->clear();
      for (const cv::Point2d& p : points) {
        if (kept &&
            std::abs(cv::norm(p - rim.centre) - median) <= kTextureRefinePx) {
          kept->push_back(p);
        }
      }
      return {rim.centre, median};
    }
    std::vector<cv::Point2d> inliers;
    const std::optional<Circle> fit = FitCircleTrimmed(points, &inliers);
    if (!fit || cv::norm(fit->centre - rim.centre) > kTextureRefinePx ||
        std::abs(fit->radius - rim.radius) > kTextureRefinePx) {
      return rim;
    }
    rim = *fit;
    if (kept) *kept = inliers;
  }
  return rim;
}

// The mean, over the rays where `c` lies inside the image, of the radial
// gradient's magnitude on it (bilinear).
double MeanRadialGradient(const Gradients& g, const Circle& c) {
  double sum = 0.0;
  int n = 0;
  for (int k = 0; k < 2 * kTextureRays; ++k) {
    const double phi = kPi * k / kTextureRays;
    const cv::Point2d dir(std::cos(phi), std::sin(phi));
    const cv::Point2d p = c.centre + c.radius * dir - cv::Point2d(0.5, 0.5);
    const int u = static_cast<int>(std::floor(p.x));
    const int v = static_cast<int>(std::floor(p.y));
    if (u < kBorderPx || v < kBorderPx || u + 1 >= g.gx.cols - kBorderPx ||
        v + 1 >= g.gx.rows - kBorderPx) {
      continue;
    }
    const double fx = p.x - u, fy = p.y - v;
    const auto at = [&](const cv::Mat& m) {
      return (1 - fy) *
                 ((1 - fx) * m.at<float>(v, u) + fx * m.at<float>(v, u + 1)) +
             fy * ((1 - fx) * m.at<float>(v + 1, u) +
                   fx * m.at<float>(v + 1, u + 1));
    };
    sum += std::abs(at(g.gx) * dir.x + at(g.gy) * dir.y);
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

// The camera's own reflection at the mirror's centre: the smallest circle
// of radial edges (lens, bezel) seen all round within
// kReflectionSearchFraction of the rim's radius from `near`. It is small
// and sharp, so it fixes the centre far better than the rim's arcs, which
// the image often clips. Coarse grid, then a fine one.
std::optional<Circle> CameraReflection(const Gradients& g,
                                       const cv::Point2d& near,
                                       double rim_radius) {
  const double reach = kReflectionSearchFraction * rim_radius;
  const double max_r = kMaxReflectionFraction * rim_radius;
  std::optional<Circle> best;
  double best_support = 0.0;
  const auto search = [&](const cv::Point2d& around, double half, double step,
                          int rays) {
    const std::optional<Circle> start = best;
    for (double dy = -half; dy <= half + 1e-9; dy += step) {
      for (double dx = -half; dx <= half + 1e-9; dx += step) {
        const cv::Point2d c = around + cv::Point2d(dx, dy);
        const double r0 = start ? start->radius - 1.0 : kMinReflectionPx;
        const double r1 = start ? start->radius + 1.0 : max_r;
        for (double r = r0; r <= r1 + 1e-9; r += start ? 0.25 : 1.0) {
          const TextureScore t = TextureSupport(g, {c, r}, rays);
          if (t.visible == 1.0 && t.support > best_support) {
            best_support = t.support;
            best = Circle{c, r};
          }
        }
      }
    }
  };
  search(near, reach, 1.0, kReflectionRays);
  if (!best || best_support < kMinReflectionSupport) return std::nullopt;
  best_support = 0.0;
  search(best->centre, 1.0, 0.25, kTextureRays);
  if (!best || best_support < kMinReflectionSupport) return std::nullopt;
  return best;
}

}  // namespace

TextureResult FindTextureRim(const cv::Mat& grey_work) {
  const Gradients g = ComputeGradients(grey_work);
  const double min_r =
      kMinRadiusFraction * std::min(grey_work.cols, grey_work.rows);
  const double max_r =
      kMaxRadiusFraction * std::max(grey_work.cols, grey_work.rows);
  std::optional<TextureRim> best;
  std::vector<cv::Point2d> best_points;
  for (const cv::Point2d& voted : VoteCentres(g, min_r, max_r)) {
    // The vote peak is within a few pixels: the boundary about it, then
    // alternately the rays' edges and the boundary about the new centre.
    TextureRim local = BoundaryAbout(g, voted, min_r, max_r);
    for (int round = 0; round < kTextureRounds; ++round) {
      const Circle refined = RefineTextureRim(g, local.circle, nullptr);
      local = BoundaryAbout(g, refined.centre, min_r, max_r);
      if (std::abs(local.circle.radius - refined.radius) <= kTextureRefinePx) {
        local.circle = refined;
      }
    }
    std::vector<cv::Point2d> points;
    local.circle = RefineTextureRim(g, local.circle, &points);
    local.support = TextureSupport(g, local.circle).support;
    if (!best ||
        local.support - local.outside > best->support - best->outside) {
      best = local;
      best_points = std::move(points);
    }
  }
  if (!best) return {std::nullopt, "no circular structure found"};
  const auto percent = [](double v) {
    return std::to_string(static_cast<int>(std::lround(100.0 * v)));
  };
  const std::optional<Circle> reflection =
      CameraReflection(g, best->circle.centre, best->circle.radius);
  if (!reflection) {
    return {std::nullopt, "no circle of the camera's reflection within " +
                              percent(kReflectionSearchFraction) +
                              "% of the radius of the texture boundary's "
                              "centre, to fix the centre by"};
  }
  const double disagreement =
      cv::norm(reflection->centre - best->circle.centre) / best->circle.radius;
  if (!(disagreement <= kMaxCentreDisagreement)) {
    return {std::nullopt,
            "the texture boundary's centre and the camera reflection's lie " +
                percent(disagreement) + "% of the radius apart (rule <= " +
                percent(kMaxCentreDisagreement) + "%)"};
  }
  // The centre from the reflection; the radius, the outermost peak of the
  // mean radial gradient near the texture boundary (at least kPeakShare of
  // the window's highest): with the centre fixed the rim is one thin line
  // at one radius, and the smooth housing lies beyond it.
  const TextureRim about = BoundaryAbout(g, reflection->centre, min_r, max_r);
  const double peak = TextureSupport(g, about.circle).support;
  std::vector<std::pair<double, double>>
      profile;  // radius, mean |radial gradient|
  double highest = 0.0;
  for (double r = about.circle.radius - kRadiusWindowInPx;
       r <= about.circle.radius + kRadiusWindowOutPx + 1e-9; r += 0.5) {
    profile.emplace_back(r, MeanRadialGradient(g, {reflection->centre, r}));
    highest = std::max(highest, profile.back().second);
  }
  double outer = 0.0;
  for (size_t i = 1; i + 1 < profile.size(); ++i) {
    const double m = profile[i].second;
    if (m >= kPeakShare * highest && m >= profile[i - 1].second &&
        m > profile[i + 1].second) {
      // Parabola through the three samples for the sub-sample peak.
      const double a = profile[i - 1].second, c = profile[i + 1].second;
      const double denom = a - 2.0 * m + c;
      const double offset = denom < 0.0 ? 0.5 * 0.5 * (a - c) / denom : 0.0;
      outer = profile[i].first + offset;
    }
  }
  if (!(outer > 0.0)) {
    return {std::nullopt,
            "no peak of the radial gradient within the rim's window"};
  }
  const TextureScore on = TextureSupport(g, {reflection->centre, outer});
  if (!(peak >= kMinTextureSupport) || !(about.outside <= kMaxOutsideSupport) ||
      !(on.visible >= kMinVisibleShare)) {
    return {std::nullopt,
            "the best texture boundary has a radial edge on at most " +
                percent(peak) +
                "% of its rays (rule >= " + percent(kMinTextureSupport) +
                "%), on " + percent(about.outside) +
                "% just outside it (rule <= " + percent(kMaxOutsideSupport) +
                "%), " + percent(on.visible) +
                "% of it inside the image (rule >= " +
                percent(kMinVisibleShare) + "%)"};
  }
  const Circle rim{reflection->centre, outer};
  return {rim, ""};
}

}  // namespace ltnav::engine::internal
