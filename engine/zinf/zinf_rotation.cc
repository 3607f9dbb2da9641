#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "engine/common/angles.h"
#include "engine/geometry/rotation.h"
#include "engine/zinf/zinf_estimator.h"
#include "engine/zinf/zinf_estimator_internal.h"

// Stage 1 of ZinfEstimator: the rotation from the far landmarks (2-match
// RANSAC, MSAC score, preview, local refinement, the azimuth-gap guard).

namespace ltnav::engine {

using zinf_detail::kInf;
using zinf_detail::kTinyNorm;

namespace {

// Rotation hypotheses are previewed on about this many matches, and go on
// to the full score when they find at least this fraction of the inliers
// the best hypothesis would find there.
constexpr int kPreviewSize = 32;
constexpr double kPreviewPassFraction = 0.5;
// Redraws of a minimal sample that is too close to degenerate.
constexpr int kMaxSampleRedraws = 8;
// Matches per block of the rotation cost between checks of its bound.
constexpr int kCostBlock = 16;

// The rotation taking the current bearings a1, a2 onto the reference
// bearings b1, b2 in closed form: the frames built from the bisector and the
// half-difference of each pair are orthogonal for unit vectors and are
// mapped onto each other, which splits the residual evenly between the two
// matches. False for (near) coincident or antipodal pairs.
bool TwoPointRotation(const Eigen::Vector3d& a1, const Eigen::Vector3d& a2,
                      const Eigen::Vector3d& b1, const Eigen::Vector3d& b2,
                      Eigen::Matrix3d& reference_from_current) {
  Eigen::Vector3d ca = a1 + a2;
  Eigen::Vector3d da = a1 - a2;
  Eigen::Vector3d cb = b1 + b2;
  Eigen::Vector3d db = b1 - b2;
  const double n1 = ca.norm(), n2 = da.norm(), n3 = cb.norm(), n4 = db.norm();
  if (n1 < kTinyNorm || n2 < kTinyNorm || n3 < kTinyNorm || n4 < kTinyNorm) {
    return false;
  }
  ca /= n1;
  da /= n2;
  cb /= n3;
  db /= n4;
  Eigen::Matrix3d fa, fb;
  fa << ca, da, ca.cross(da);
  fb << cb, db, cb.cross(db);
  reference_from_current = fb * fa.transpose();
  return true;
}

// A pseudo-angle of (x, y) in [0, 4): monotone in atan2(y, x) taken in
// [0, 2π), without a transcendental call.
double PseudoAngle(double x, double y) {
  if (x == 0.0 && y == 0.0) return 0.0;
  if (y >= 0.0) return x >= 0.0 ? y / (x + y) : 1.0 - x / (y - x);
  return x < 0.0 ? 2.0 - y / (-x - y) : 3.0 + x / (x - y);
}

}  // namespace

double ZinfEstimator::RotationCost(const Eigen::Matrix3d& r,
                                   double bound) const {
  // MSAC: truncated squared chord between l_i and R l'_i, on the matches
  // laid out by coordinate (soa_) in blocks the compiler vectorises; the
  // bound is checked once per block.
  const int n = static_cast<int>(reference_.size());
  double cost = 0.0;
  for (int begin = 0; begin < n; begin += kCostBlock) {
    const int end = std::min(n, begin + kCostBlock);
    for (int i = begin; i < end; ++i) {
      cost += std::min(RotationChord2(r, i), rotation_threshold2_);
    }
    if (cost >= bound) return cost;
  }
  return cost;
}

int ZinfEstimator::PreviewRotationInliers(const Eigen::Matrix3d& r) const {
  int count = 0;
  for (const int i : preview_) {
    count += RotationChord2(r, i) < rotation_threshold2_ ? 1 : 0;
  }
  return count;
}

double ZinfEstimator::ScoreRotation(const Eigen::Matrix3d& r,
                                    std::vector<int>& inliers) const {
  // By blocks: the chords of a block in a loop the compiler vectorises, then
  // branch-free compaction (every index is written, the count advances on
  // inliers).
  const int n = static_cast<int>(reference_.size());
  inliers.resize(n);
  int count = 0;
  double cost = 0.0;
  double chord2[kCostBlock];
  for (int begin = 0; begin < n; begin += kCostBlock) {
    const int size = std::min(n - begin, kCostBlock);
    for (int k = 0; k < size; ++k) chord2[k] = RotationChord2(r, begin + k);
    for (int k = 0; k < size; ++k) {
      const double d2 = chord2[k];
      inliers[count] = begin + k;
      count += d2 < rotation_threshold2_ ? 1 : 0;
      cost += std::min(d2, rotation_threshold2_);
    }
  }
  inliers.resize(count);
  return cost;
}

int ZinfEstimator::CollectRotationInliers(const Eigen::Matrix3d& r,
                                          std::vector<int>& out) {
  ScoreRotation(r, out);
  return static_cast<int>(out.size());
}

Eigen::Matrix3d ZinfEstimator::FitRotation(
    const std::vector<int>& inliers) const {
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (const int i : inliers) {
    h += weight_[i] * reference_[i] * current_[i].transpose();
  }
  return RotationFromCrossCovariance(h);
}

void ZinfEstimator::SortByAzimuth(const std::vector<int>& indices) {
  gap_order_.clear();
  for (const int i : indices) {
    const Eigen::Vector2d& h = horizontal_[i];
    if (h.isZero()) continue;
    gap_order_.emplace_back(PseudoAngle(h.x(), h.y()), i);
  }
  std::sort(gap_order_.begin(), gap_order_.end());
}

bool ZinfEstimator::AzimuthGapExceeds(const std::vector<int>& indices,
                                      double gap_rad) {
  if (gap_rad >= 2.0 * kPi) return false;
  SortByAzimuth(indices);
  const std::size_t count = gap_order_.size();
  if (count < 2) return true;
  // The counter-clockwise angle θ from a to b exceeds the gap G, decided
  // from cos θ and sin θ: for G ≤ π when sin θ < 0 or cos θ < cos G, for
  // G > π when sin θ < 0 and cos θ > cos G.
  const double cos_gap = std::cos(gap_rad);
  for (std::size_t k = 0; k < count; ++k) {
    double c = 0.0, s = 0.0;
    if (GapCosSin(k, c, s)) return true;  // the whole circle
    const bool exceeds =
        gap_rad <= kPi ? (s < 0.0 || c < cos_gap) : (s < 0.0 && c > cos_gap);
    if (exceeds) return true;
  }
  return false;
}

bool ZinfEstimator::GapCosSin(std::size_t k, double& c, double& s) const {
  const std::size_t count = gap_order_.size();
  const std::size_t next = (k + 1) % count;
  const Eigen::Vector2d& a = horizontal_[gap_order_[k].second];
  const Eigen::Vector2d& b = horizontal_[gap_order_[next].second];
  c = a.dot(b);
  s = a.x() * b.y() - a.y() * b.x();
  // Neighbours at one azimuth to rounding (the columns of a panorama give
  // many): sin θ of either sign is rounding, and a negative one must not
  // pass for a gap of almost 2π. Between neighbours in azimuth order θ is
  // then 0, except from the last back to the first when all of them lie at
  // one azimuth: that gap is the whole circle.
  if (std::abs(s) < kTinyNorm && c > 0.0) {
    s = 0.0;
    c = 1.0;
    const bool closes = next == 0;
    const double span = gap_order_.back().first - gap_order_.front().first;
    return closes && span < 2.0;
  }
  return false;
}

double ZinfEstimator::MaxAzimuthGap(const std::vector<int>& indices) {
  SortByAzimuth(indices);
  const std::size_t count = gap_order_.size();
  if (count < 2) return 2.0 * kPi;
  // The widest gap by the pseudo-angle of (cos θ, sin θ), which orders the
  // gaps exactly as θ does; one atan2 for its value.
  double widest_key = -1.0, widest_c = 1.0, widest_s = 0.0;
  for (std::size_t k = 0; k < count; ++k) {
    double c = 0.0, s = 0.0;
    if (GapCosSin(k, c, s)) return 2.0 * kPi;
    const double key = PseudoAngle(c, s);
    if (key > widest_key) {
      widest_key = key;
      widest_c = c;
      widest_s = s;
    }
  }
  const double gap = std::atan2(widest_s, widest_c);
  return gap < 0.0 ? gap + 2.0 * kPi : gap;
}

Eigen::Matrix3d ZinfEstimator::EstimateRotation(int& iterations, bool& found) {
  const int n = static_cast<int>(reference_.size());
  const int max_iterations = options_.max_rotation_iterations;
  const double min_cos = std::cos(options_.min_sample_separation_rad);
  double best_cost = kInf;
  Eigen::Matrix3d best = Eigen::Matrix3d::Identity();
  found = false;
  // Adaptive termination over two pools: stop once the chance that every
  // sample so far held a wrong match, (1 − ε_p²)^k_p (1 − ε²)^k with the
  // best hypothesis' inlier fractions ε_p among the priors and ε among all,
  // is below 1 − confidence.
  const double log_miss_allowed = std::log(1.0 - options_.confidence);
  double log_fail_prior = 0.0, log_fail_all = 0.0;
  int prior_iterations = 0, all_iterations = 0;
  const int prior_count = static_cast<int>(prior_.size());
  const auto log_fail = [](double inlier_fraction) {
    const double p_good = inlier_fraction * inlier_fraction;
    return p_good >= 1.0 ? -kInf : std::log1p(-p_good);
  };

  int preview_needed = 0;
  preview_.clear();
  const int stride = std::max(1, n / kPreviewSize);
  for (int i = 0; i < n; i += stride) preview_.push_back(i);

  // Scores a hypothesis that beat the best cost: local refinement on its
  // inliers, then the §IV azimuth-gap guard, then adoption.
  const auto consider = [&](Eigen::Matrix3d r) {
    double cost = ScoreRotation(r, inliers_);
    for (int k = 0; k < options_.refinement_iterations && inliers_.size() >= 2;
         ++k) {
      const Eigen::Matrix3d refined = FitRotation(inliers_);
      const double refined_cost = ScoreRotation(refined, scratch_);
      if (!(refined_cost < cost)) break;
      r = refined;
      cost = refined_cost;
      inliers_.swap(scratch_);
    }
    const int count = static_cast<int>(inliers_.size());
    if (count < 2 || !(cost < best_cost)) return;
    if (AzimuthGapExceeds(inliers_, options_.max_azimuth_gap_rad)) return;
    best = r;
    best_cost = cost;
    found = true;
    best_inliers_ = inliers_;
    log_fail_all = log_fail(static_cast<double>(count) / n);
    preview_needed = static_cast<int>(kPreviewPassFraction * count *
                                      static_cast<double>(preview_.size()) / n);
    if (prior_count > 0) {
      const auto in_prior = std::count_if(inliers_.begin(), inliers_.end(),
                                          [&](int i) { return is_prior_[i]; });
      log_fail_prior = log_fail(static_cast<double>(in_prior) / prior_count);
    }
  };

  if (prior_count >= 2) consider(FitRotation(prior_));
  iterations = 0;
  while (iterations < max_iterations) {
    if (found &&
        prior_iterations * log_fail_prior + all_iterations * log_fail_all <=
            log_miss_allowed) {
      break;
    }
    ++iterations;
    const bool from_prior =
        prior_count >= 2 && iterations <= options_.max_prior_iterations;
    ++(from_prior ? prior_iterations : all_iterations);
    const int pool = from_prior ? prior_count : n;
    int a = -1, b = -1;
    for (int redraw = 0; redraw < kMaxSampleRedraws; ++redraw) {
      int i = RandomIndex(pool);
      int j = RandomIndex(pool - 1);
      if (j >= i) ++j;
      if (from_prior) {
        i = prior_[i];
        j = prior_[j];
      }
      const double c = current_[i].dot(current_[j]);
      if (std::abs(c) <= min_cos) {
        a = i;
        b = j;
        break;
      }
    }
    if (a < 0) continue;
    Eigen::Matrix3d r;
    if (!TwoPointRotation(current_[a], current_[b], reference_[a],
                          reference_[b], r)) {
      continue;
    }
    // Preview on a spread subset first: a hypothesis with a wrong match in
    // its sample finds few inliers there and is dropped after a tenth of
    // the work (a T(d,d) test); one that keeps pace with the best goes on.
    if (found && PreviewRotationInliers(r) < preview_needed) continue;
    if (RotationCost(r, best_cost) < best_cost) consider(r);
  }
  if (!found) return best;

  // Final refinement on the winner's inliers (kept when it won) until they
  // settle.
  for (int k = 0; k < options_.refinement_iterations; ++k) {
    best = FitRotation(best_inliers_);
    CollectRotationInliers(best, inliers_);
    if (inliers_ == best_inliers_) break;
    best_inliers_.swap(inliers_);
  }
  return best;
}
}  // namespace ltnav::engine
