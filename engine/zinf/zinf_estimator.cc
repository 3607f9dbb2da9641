#include "engine/zinf/zinf_estimator.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>

#include "engine/common/angles.h"
#include "engine/common/check.h"
#include "engine/common/validate.h"
#include "engine/geometry/rotation.h"

namespace ltnav::engine {
namespace {

// Input bearings must be unit vectors to this much.
constexpr double kUnitNormTol = 1e-6;
// Rotation hypotheses are previewed on about this many matches, and go on
// to the full score when they find at least this fraction of the inliers
// the best hypothesis would find there.
constexpr int kPreviewSize = 32;
constexpr double kPreviewPassFraction = 0.5;
// Redraws of a minimal sample that is too close to degenerate.
constexpr int kMaxSampleRedraws = 8;
// Below this a cross product or a norm is treated as zero.
constexpr double kTinyNorm = 1e-12;
// Gauss-Newton stops when a step is below this fraction of the noise.
constexpr double kConvergedFraction = 1e-3;
// Matches per block of the rotation cost between checks of its bound.
constexpr int kCostBlock = 16;
// Passes of the bounded-influence reweighting in FitTranslation.
constexpr int kInfluencePasses = 4;
constexpr double kInf = std::numeric_limits<double>::infinity();

// RANSAC iterations needed so that a better hypothesis is left unfound with
// probability 1 − confidence, given the best inlier fraction so far.
int IterationsNeeded(double inlier_fraction, double confidence, int max) {
  const double p_good = inlier_fraction * inlier_fraction;
  if (p_good >= 1.0) return 1;
  if (p_good <= 0.0) return max;
  const double n = std::log(1.0 - confidence) / std::log(1.0 - p_good);
  if (!(n < max)) return max;
  return std::max(1, static_cast<int>(std::ceil(n)));
}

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

std::string_view ZinfStatusName(ZinfStatus status) {
  switch (status) {
    case ZinfStatus::kOk:
      return "ok";
    case ZinfStatus::kTooFewMatches:
      return "too_few_matches";
    case ZinfStatus::kNoFarSet:
      return "no_far_set";
    case ZinfStatus::kNoSpread:
      return "no_spread";
    case ZinfStatus::kNoTranslation:
      return "no_translation";
  }
  return "unknown";
}

Status ZinfEstimator::Options::Validate() const {
  return FirstError({
      RequirePositive("bearing_noise_rad", bearing_noise_rad),
      RequirePositive("rotation_threshold_sigmas", rotation_threshold_sigmas),
      RequirePositive("translation_threshold_sigmas",
                      translation_threshold_sigmas),
      RequireInRange("confidence", confidence, Open(0.0, 1.0)),
      RequireAtLeast("max_rotation_iterations", max_rotation_iterations, 1),
      RequireAtLeast("max_translation_iterations", max_translation_iterations,
                     1),
      RequireAtLeast("max_prior_iterations", max_prior_iterations, 0),
      RequireAtLeast("refinement_iterations", refinement_iterations, 0),
      RequireInRange("min_sample_separation_rad", min_sample_separation_rad,
                     ClosedOpen(0.0, kPi / 2).Shown("0", "π/2")),
      RequireInRange("max_azimuth_gap_rad", max_azimuth_gap_rad,
                     OpenClosed(0.0, 2.0 * kPi).Shown("0", "2π")),
      RequireAtLeast("min_matches", min_matches, 4),
      RequireAtLeast("min_far_inliers", min_far_inliers, 2),
      RequireInRange("min_far_spread_rad", min_far_spread_rad,
                     ClosedOpen(0.0, kPi / 2).Shown("0", "π/2")),
      RequireAtLeast("min_near_inliers", min_near_inliers, 2),
      RequireInRange("max_parallax_rad", max_parallax_rad,
                     OpenClosed(0.0, kPi).Shown("0", "π")),
      RequirePositive("min_parallax_sigmas", min_parallax_sigmas),
      RequireNonNegative("min_flow_sign_sigmas", min_flow_sign_sigmas),
      RequireInRange("max_translation_leverage", max_translation_leverage,
                     OpenClosed(0.0, 1.0)),
  });
}

ZinfEstimator::ZinfEstimator(const Options& options, uint64_t seed)
    : options_(options), seed_(seed) {
  const Status valid = options.Validate();
  LTNAV_CHECK(valid.has_value())
      << "invalid options: " << valid.error().message;
  // Chord ≈ angle at these sizes; the residual's per-axis sigma is √2·σ.
  const double rotation_threshold = options.rotation_threshold_sigmas *
                                    std::sqrt(2.0) * options.bearing_noise_rad;
  rotation_threshold2_ = rotation_threshold * rotation_threshold;
  translation_threshold2_ = options.translation_threshold_sigmas *
                            options.translation_threshold_sigmas;
  noise2_ = options.bearing_noise_rad * options.bearing_noise_rad;
  sign_tol_ = rotation_threshold;
  significant2_ =
      options.min_parallax_sigmas * options.min_parallax_sigmas * 2.0 * noise2_;
}

uint64_t ZinfEstimator::NextRandom() {
  // SplitMix64: fully specified, so estimates match across platforms.
  uint64_t z = (rng_state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

int ZinfEstimator::RandomIndex(int n) {
  return static_cast<int>(((NextRandom() >> 32) * static_cast<uint64_t>(n)) >>
                          32);
}

Result<ZinfEstimate> ZinfEstimator::Estimate(
    const std::vector<BearingMatch>& matches) {
  const int n = static_cast<int>(matches.size());
  reference_.resize(n);
  current_.resize(n);
  weight_.resize(n);
  prior_.clear();
  is_prior_.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    const BearingMatch& match = matches[i];
    for (const auto& [bearing, name] :
         {std::pair{&match.bearing_in_reference, "bearing_in_reference"},
          std::pair{&match.bearing_in_current, "bearing_in_current"}}) {
      const double norm = bearing->norm();
      if (!(std::abs(norm - 1.0) <= kUnitNormTol)) {
        return Violation("matches." + std::to_string(i) + "." + name,
                         "a unit vector", "norm " + FormatNumber(norm));
      }
    }
    if (!(match.weight >= 0.0) || !std::isfinite(match.weight)) {
      return Nested("matches." + std::to_string(i),
                    RequireNonNegative("weight", match.weight))
          .error();
    }
    reference_[i] = match.bearing_in_reference;
    current_[i] = match.bearing_in_current;
    weight_[i] = match.weight;
    if (match.prior_far) {
      prior_.push_back(i);
      is_prior_[i] = 1;
    }
  }
  rng_state_ = seed_;
  for (auto& column : soa_) column.resize(n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      soa_[k][i] = reference_[i](k);
      soa_[3 + k][i] = current_[i](k);
    }
  }
  horizontal_.resize(n);
  for (int i = 0; i < n; ++i) {
    // A bearing at a pole has no azimuth: it neither opens nor closes a gap.
    const Eigen::Vector2d h = reference_[i].head<2>();
    const double norm = h.norm();
    horizontal_[i] = norm < kUnitNormTol ? Eigen::Vector2d::Zero()
                                         : Eigen::Vector2d(h / norm);
  }

  ZinfEstimate out;
  if (n < options_.min_matches) {
    out.status = ZinfStatus::kTooFewMatches;
    return out;
  }

  // 1. Rotation from the far, translation-invariant landmarks (§IV).
  bool found = false;
  Eigen::Matrix3d rotation = EstimateRotation(out.rotation_iterations, found);
  if (!found) {
    out.status = ZinfStatus::kNoFarSet;
    return out;
  }
  out.far_inliers = best_inliers_;  // of `rotation`
  if (static_cast<int>(out.far_inliers.size()) < options_.min_far_inliers) {
    out.status = ZinfStatus::kNoFarSet;
    return out;
  }
  out.far_spread_rad = FarSpread(out.far_inliers);
  if (out.far_spread_rad < options_.min_far_spread_rad) {
    out.status = ZinfStatus::kNoSpread;
    return out;
  }

  // 2. Homing direction from the rest (Eq. 2–6), on derotated bearings.
  Derotate(rotation, out.far_inliers);
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  bool have_t = EstimateTranslation(t, out.translation_iterations, joint_);

  // 3. Both together on all inliers, then the sets once more.
  if (have_t && options_.joint_refinement_iterations > 0) {
    RefineJointly(rotation, t, joint_);
    CollectRotationInliers(rotation, out.far_inliers);
    Derotate(rotation, out.far_inliers);
    out.far_spread_rad = FarSpread(out.far_inliers);
  }
  out.far_max_azimuth_gap_rad = MaxAzimuthGap(out.far_inliers);
  out.reference_from_current = rotation;
  out.rotation_residuals_rad.resize(n);
  for (int i = 0; i < n; ++i) {
    const double chord = (reference_[i] - derotated_[i]).norm();
    out.rotation_residuals_rad[i] = 2.0 * std::asin(std::min(1.0, 0.5 * chord));
  }
  double far_sum2 = 0.0;
  for (const int i : out.far_inliers) {
    far_sum2 += out.rotation_residuals_rad[i] * out.rotation_residuals_rad[i];
  }
  out.far_rms_residual_rad =
      std::sqrt(far_sum2 / std::max<std::size_t>(1, out.far_inliers.size()));

  if (have_t) CollectNearInliers(t, candidates_, out.near_inliers);
  const auto significant =
      std::count_if(out.near_inliers.begin(), out.near_inliers.end(),
                    [&](int i) { return is_sample_[i]; });
  const bool enough =
      significant >= options_.min_near_inliers || (have_t && FlowAgreesWith(t));
  if (!have_t || !enough) {
    out.near_inliers.clear();
    out.status = ZinfStatus::kNoTranslation;
    return out;
  }
  out.homing_direction_in_reference = t;
  out.epipolar_residuals_rad.resize(n);
  for (int i = 0; i < n; ++i) {
    const double across = reference_[i].cross(t).norm();
    out.epipolar_residuals_rad[i] =
        across < kTinyNorm
            ? 0.0
            : std::asin(std::min(1.0, std::abs(moment_[i].dot(t)) / across));
  }
  double near_sum2 = 0.0;
  for (const int i : out.near_inliers) {
    near_sum2 += out.epipolar_residuals_rad[i] * out.epipolar_residuals_rad[i];
  }
  out.near_rms_residual_rad =
      std::sqrt(near_sum2 / static_cast<double>(out.near_inliers.size()));
  out.status = ZinfStatus::kOk;
  return out;
}

double ZinfEstimator::FarSpread(const std::vector<int>& far) const {
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const int i : far) scatter += reference_[i] * reference_[i].transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(scatter / static_cast<double>(far.size()),
                      Eigen::EigenvaluesOnly);
  return std::asin(
      std::sqrt(std::clamp(1.0 - eigen.eigenvalues()(2), 0.0, 1.0)));
}

void ZinfEstimator::Derotate(const Eigen::Matrix3d& rotation,
                             const std::vector<int>& far) {
  const int n = static_cast<int>(reference_.size());
  derotated_.resize(n);
  moment_.resize(n);
  moment2_.resize(n);
  is_far_.assign(n, 0);
  for (const int i : far) is_far_[i] = 1;
  is_sample_.resize(n);
  const double min_cos = std::cos(options_.max_parallax_rad);
  candidates_.resize(n);
  all_.resize(n);
  samples_.resize(n);
  int all_count = 0, candidate_count = 0, sample_count = 0;
  for (int i = 0; i < n; ++i) {
    derotated_[i] = rotation * current_[i];
    moment_[i] = derotated_[i].cross(reference_[i]);  // m_i = l'_i × l_i
    moment2_[i] = moment_[i].squaredNorm();
    const bool kept = derotated_[i].dot(reference_[i]) >= min_cos;
    const bool candidate = kept && !is_far_[i];
    const bool sample =
        candidate &&
        (derotated_[i] - reference_[i]).squaredNorm() > significant2_;
    all_[all_count] = i;
    all_count += kept ? 1 : 0;
    candidates_[candidate_count] = i;
    candidate_count += candidate ? 1 : 0;
    samples_[sample_count] = i;
    sample_count += sample ? 1 : 0;
    is_sample_[i] = sample ? 1 : 0;
  }
  all_.resize(all_count);
  candidates_.resize(candidate_count);
  samples_.resize(sample_count);
}

void ZinfEstimator::RefineJointly(Eigen::Matrix3d& rotation, Eigen::Vector3d& t,
                                  const std::vector<int>& points) const {
  // Gauss-Newton on R (left increment ω) and t (2-D increment in its
  // tangent plane). Every landmark lies, within noise, on the arc of its
  // epipolar circle from l towards t (parallax p ≥ 0 of unknown size). The
  // residual across the circle is the Sampson-normalised m_iᵀt; along the
  // circle a landmark that moved away from t is off by that much (p would
  // have to be negative), one that moved towards t is explained by p.
  // Cauchy weights keep a stray wrong match from dragging the fit.
  const double c2 = options_.translation_threshold_sigmas *
                    options_.translation_threshold_sigmas;
  for (int iteration = 0; iteration < options_.joint_refinement_iterations;
       ++iteration) {
    const Eigen::Vector3d b1 = t.unitOrthogonal();
    const Eigen::Vector3d b2 = t.cross(b1);
    // Normal equations, accumulated by hand: the Jacobian row across the
    // circle is [ω: d × (l × t), t: b1ᵀm, b2ᵀm], along it [d × towards, 0, 0];
    // only the upper triangle of the 5×5 is summed. This loop is the
    // estimator's hottest.
    double h[5][5] = {};
    double g[5] = {};
    for (const int i : points) {
      const Eigen::Vector3d& l = reference_[i];
      const Eigen::Vector3d d = rotation * current_[i];
      const Eigen::Vector3d l_x_t = l.cross(t);
      const double across2 = l_x_t.squaredNorm();
      if (across2 < kTinyNorm) continue;  // at the epipole: no direction
      const double dt = d.dot(t);
      const double s2 = std::max(across2 + 1.0 - dt * dt, kTinyNorm);
      const double e = d.dot(l_x_t);  // = m_iᵀt
      const double info = 1.0 / (noise2_ * s2);
      const double w = weight_[i] * info / (1.0 + e * e * info / c2);
      const Eigen::Vector3d m = d.cross(l);
      const Eigen::Vector3d jw = d.cross(l_x_t);
      const double j[5] = {jw.x(), jw.y(), jw.z(), b1.dot(m), b2.dot(m)};
      for (int r = 0; r < 5; ++r) {
        const double wj = w * j[r];
        g[r] += wj * e;
        for (int c = r; c < 5; ++c) h[r][c] += wj * j[c];
      }
      // Along the circle, towards t: the unit tangent at l.
      const double lt = l.dot(t);
      const Eigen::Vector3d towards = (t - lt * l) / std::sqrt(across2);
      const double along = (d - l).dot(towards);
      if (along < 0.0) {
        const double info_along = 1.0 / (2.0 * noise2_);
        const double wa =
            weight_[i] * info_along / (1.0 + along * along * info_along / c2);
        const Eigen::Vector3d ja = d.cross(towards);
        for (int r = 0; r < 3; ++r) {
          const double wj = wa * ja(r);
          g[r] += wj * along;
          for (int c = r; c < 3; ++c) h[r][c] += wj * ja(c);
        }
      }
    }
    Eigen::Matrix<double, 5, 5> normal;
    Eigen::Matrix<double, 5, 1> gradient;
    for (int r = 0; r < 5; ++r) {
      gradient(r) = g[r];
      for (int c = r; c < 5; ++c) normal(r, c) = normal(c, r) = h[r][c];
    }
    const Eigen::Matrix<double, 5, 1> step = normal.ldlt().solve(-gradient);
    if (!step.allFinite()) return;
    const Eigen::Vector3d omega = step.head<3>();
    const double angle = omega.norm();
    if (angle > 0.0) {
      rotation =
          Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix() * rotation;
    }
    t = (t + step(3) * b1 + step(4) * b2).normalized();
    const double converged = kConvergedFraction * options_.bearing_noise_rad;
    if (angle < converged && std::hypot(step(3), step(4)) < converged) {
      return;
    }
  }
}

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
  // Branch-free: every index is written, the count advances on inliers.
  const int n = static_cast<int>(reference_.size());
  inliers.resize(n);
  int count = 0;
  double cost = 0.0;
  for (int i = 0; i < n; ++i) {
    const double d2 = RotationChord2(r, i);
    inliers[count] = i;
    count += d2 < rotation_threshold2_ ? 1 : 0;
    cost += std::min(d2, rotation_threshold2_);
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

  // Final refinement on the winner's inliers until they settle.
  CollectRotationInliers(best, best_inliers_);
  for (int k = 0; k < options_.refinement_iterations; ++k) {
    best = FitRotation(best_inliers_);
    CollectRotationInliers(best, inliers_);
    if (inliers_ == best_inliers_) break;
    best_inliers_.swap(inliers_);
  }
  return best;
}

double ZinfEstimator::NearResidual2(int i, const Eigen::Vector3d& t) const {
  const Eigen::Vector3d& l = reference_[i];
  const Eigen::Vector3d& d = derotated_[i];
  const double lt = l.dot(t), dt = d.dot(t);
  const double e = moment_[i].dot(t);
  const double s2 = std::max(2.0 - lt * lt - dt * dt, kTinyNorm);
  // Sign rule per landmark (Eq. 6): it moves along its epipolar circle
  // towards t, within noise, and never past t. Evaluated without branches:
  // which landmarks pass is data no branch predictor learns.
  const bool towards = dt - lt >= -sign_tol_;
  const bool not_past = d.dot(l) - lt * dt >=
                        -sign_tol_ * std::sqrt(std::max(0.0, 1.0 - lt * lt));
  const double z2 = e * e / (noise2_ * s2);
  return towards && not_past ? z2 : kInf;
}

double ZinfEstimator::TranslationCost(const Eigen::Vector3d& t,
                                      double bound) const {
  // MSAC on the normalised epipolar residual.
  double cost = 0.0;
  for (const int i : candidates_) {
    cost += std::min(NearResidual2(i, t), translation_threshold2_);
    if (cost >= bound) return cost;
  }
  return cost;
}

double ZinfEstimator::ScoreTranslation(const Eigen::Vector3d& t,
                                       std::vector<int>& inliers) const {
  inliers.resize(candidates_.size());
  int count = 0;
  double cost = 0.0;
  for (const int i : candidates_) {
    const double z2 = NearResidual2(i, t);
    inliers[count] = i;
    count += z2 < translation_threshold2_ ? 1 : 0;
    cost += std::min(z2, translation_threshold2_);
  }
  inliers.resize(count);
  return cost;
}

int ZinfEstimator::CollectNearInliers(const Eigen::Vector3d& t,
                                      const std::vector<int>& pool,
                                      std::vector<int>& out) const {
  out.resize(pool.size());
  int count = 0;
  for (const int i : pool) {
    out[count] = i;
    count += NearResidual2(i, t) < translation_threshold2_ ? 1 : 0;
  }
  out.resize(count);
  return count;
}

bool ZinfEstimator::FitTranslation(const std::vector<int>& inliers,
                                   const Eigen::Vector3d& previous,
                                   Eigen::Vector3d& t, bool bounded) const {
  // M = Σ w_i m_i m_iᵀ (Eq. 3), each term optionally divided by the
  // predicted variance of m_iᵀt at the previous t (Sampson weighting).
  influence_.resize(reference_.size());
  for (const int i : inliers) influence_[i] = FitWeight(i, previous);
  const double cap = options_.max_translation_leverage;
  for (int pass = 0;; ++pass) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
    for (const int i : inliers) {
      m += influence_[i] * moment_[i] * moment_[i].transpose();
    }
    if (!(m.trace() > 0.0)) return false;
    // Smallest eigenvector of the symmetric 3×3 M in closed form (Eq. 4–5).
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
    eigen.computeDirect(m);
    const Eigen::Vector3d candidate = eigen.eigenvectors().col(0).normalized();
    // Sign by Eq. 6: the landmarks move towards the homing direction.
    double sign = 0.0;
    for (const int i : inliers) {
      sign += weight_[i] * (derotated_[i] - reference_[i]).dot(candidate);
    }
    t = sign < 0.0 ? -candidate : candidate;
    if (!bounded || cap >= 1.0 || pass == kInfluencePasses) return true;
    // Leverage h_i = w_i g_iᵀ Λ⁻¹ g_i (g_i: m_i in the tangent plane of t,
    // Λ = Σ w_j g_j g_jᵀ); the h_i sum to 2. M's other two eigenvectors
    // span that plane and diagonalise Λ, with M's other eigenvalues.
    // Whoever is over the cap is scaled down to it, which raises the
    // others' share: a few passes.
    const double l1 = eigen.eigenvalues()(1), l2 = eigen.eigenvalues()(2);
    if (!(l1 > 0.0)) return true;
    const Eigen::Vector3d e1 = eigen.eigenvectors().col(1) / std::sqrt(l1);
    const Eigen::Vector3d e2 = eigen.eigenvectors().col(2) / std::sqrt(l2);
    bool capped = false;
    for (const int i : inliers) {
      const double g1 = e1.dot(moment_[i]), g2 = e2.dot(moment_[i]);
      const double leverage = influence_[i] * (g1 * g1 + g2 * g2);
      if (leverage > cap) {
        influence_[i] *= cap / leverage;
        capped = true;
      }
    }
    if (!capped) return true;
  }
}

bool ZinfEstimator::FlowAgreesWith(const Eigen::Vector3d& t) const {
  if (!(options_.min_flow_sign_sigmas > 0.0)) return false;
  // The flow of each match along its epipolar circle, towards t positive.
  // Without translation, noise and wrong matches move either way alike.
  const double sigma = std::sqrt(2.0 * noise2_);
  int towards = 0, away = 0;
  for (const int i : all_) {
    const Eigen::Vector3d& l = reference_[i];
    const double across2 = l.cross(t).squaredNorm();
    if (across2 < kTinyNorm) continue;  // at the epipole: no direction
    const double along =
        (derotated_[i] - l).dot(t - l.dot(t) * l) / std::sqrt(across2);
    towards += along > sigma ? 1 : 0;
    away += along < -sigma ? 1 : 0;
  }
  return towards - away > options_.min_flow_sign_sigmas *
                              std::sqrt(static_cast<double>(towards + away));
}

bool ZinfEstimator::EstimateTranslation(Eigen::Vector3d& t, int& iterations,
                                        std::vector<int>& inliers) {
  // Minimal samples come from the landmarks with a significant parallax:
  // with less, the epipolar plane of one landmark is too uncertain to make
  // a useful hypothesis. All candidates score and fit.
  const int count = static_cast<int>(samples_.size());
  if (count < 2) return false;
  const int max_iterations = options_.max_translation_iterations;
  const double sign_tol = sign_tol_;
  const double min_sin = std::sin(options_.min_sample_separation_rad);
  const double min_sin2 = min_sin * min_sin;
  double best_cost = kInf;
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  bool found = false;
  int needed = max_iterations;
  iterations = 0;
  while (iterations < needed) {
    ++iterations;
    const int ia = RandomIndex(count);
    int ib = RandomIndex(count - 1);
    if (ib >= ia) ++ib;
    const int a = samples_[ia];
    const int b = samples_[ib];
    // Both epipolar planes contain t: t ∥ m_a × m_b. Planes that meet at a
    // shallow angle leave t badly conditioned along their common line.
    Eigen::Vector3d h = moment_[a].cross(moment_[b]);
    const double norm2 = h.squaredNorm();
    if (!(norm2 > min_sin2 * moment2_[a] * moment2_[b]) || norm2 < kTinyNorm) {
      continue;
    }
    h /= std::sqrt(norm2);
    double sa = (derotated_[a] - reference_[a]).dot(h);
    double sb = (derotated_[b] - reference_[b]).dot(h);
    if (sa + sb < 0.0) {
      h = -h;
      sa = -sa;
      sb = -sb;
    }
    if (sa < -sign_tol || sb < -sign_tol) continue;  // they disagree on sign
    if (!(TranslationCost(h, best_cost) < best_cost)) continue;
    // Local refinement of the new best on its inliers.
    double cost = ScoreTranslation(h, inliers_);
    for (int k = 0; k < options_.refinement_iterations && inliers_.size() >= 2;
         ++k) {
      Eigen::Vector3d refined;
      if (!FitTranslation(inliers_, h, refined)) break;
      const double refined_cost = ScoreTranslation(refined, scratch_);
      if (!(refined_cost < cost)) break;
      h = refined;
      cost = refined_cost;
      inliers_.swap(scratch_);
    }
    if (!(cost < best_cost)) continue;
    best = h;
    best_cost = cost;
    found = true;
    const auto sample_inliers = std::count_if(
        inliers_.begin(), inliers_.end(), [&](int i) { return is_sample_[i]; });
    needed = IterationsNeeded(static_cast<double>(sample_inliers) / count,
                              options_.confidence, max_iterations);
  }
  if (!found) return false;

  // Final fit on the winner's inliers until they settle. The far set joins
  // in: its landmarks fit every epipolar plane within noise, and those near
  // ones whose parallax hid them among the far still carry information.
  // From here on the fit bounds each match's influence, so that a wrong
  // match the consensus let in cannot carry t off to its own plane.
  CollectNearInliers(best, all_, best_inliers_);
  for (int k = 0; k < options_.refinement_iterations; ++k) {
    if (best_inliers_.size() < 2) break;
    Eigen::Vector3d refined;
    if (!FitTranslation(best_inliers_, best, refined, /*bounded=*/true)) break;
    best = refined;
    CollectNearInliers(best, all_, inliers_);
    if (inliers_ == best_inliers_) break;
    best_inliers_.swap(inliers_);
  }
  PruneByDeletedResiduals(best, best_inliers_);
  t = best;
  inliers = best_inliers_;
  return true;
}

void ZinfEstimator::PruneByDeletedResiduals(Eigen::Vector3d& t,
                                            std::vector<int>& inliers) const {
  // A wrong match whose l' happens to lie near its epipolar plane with a
  // large parallax has a large m_i: it pulls t onto its own plane and then
  // fits its own pull. Judge each landmark by its residual against the fit
  // of the others instead (the deleted residual of regression diagnostics):
  // with leverage h_i = w_i g_iᵀ Λ⁻¹ g_i (g_i: m_i in the tangent plane of
  // t, Λ = Σ w_j g_j g_jᵀ) it is e_i / (1 − h_i), of variance σ_i²/(1 − h_i).
  // The worst offender goes, t is refitted, until none is left.
  const std::size_t max_removals = inliers.size() / 2;
  for (std::size_t removed = 0; removed <= max_removals; ++removed) {
    if (inliers.size() < 3) return;
    Eigen::Vector3d refined;
    if (!FitTranslation(inliers, t, refined, /*bounded=*/true)) return;
    t = refined;
    const Eigen::Vector3d b1 = t.unitOrthogonal();
    const Eigen::Vector3d b2 = t.cross(b1);
    Eigen::Matrix2d information = Eigen::Matrix2d::Zero();
    for (const int i : inliers) {
      const Eigen::Vector2d g(b1.dot(moment_[i]), b2.dot(moment_[i]));
      information += FitWeight(i, t) * g * g.transpose();
    }
    const Eigen::Matrix2d covariance = information.inverse();
    if (!covariance.allFinite()) return;
    double worst = translation_threshold2_;
    std::size_t worst_at = inliers.size();
    for (std::size_t k = 0; k < inliers.size(); ++k) {
      const int i = inliers[k];
      const Eigen::Vector2d g(b1.dot(moment_[i]), b2.dot(moment_[i]));
      const double leverage = FitWeight(i, t) * g.dot(covariance * g);
      const double e = moment_[i].dot(t);
      const double lt = reference_[i].dot(t), dt = derotated_[i].dot(t);
      const double s2 = std::max(2.0 - lt * lt - dt * dt, kTinyNorm);
      const double z2 =
          e * e / (noise2_ * s2 * std::max(1.0 - leverage, kTinyNorm));
      if (z2 > worst) {
        worst = z2;
        worst_at = k;
      }
    }
    if (worst_at == inliers.size()) return;
    inliers.erase(inliers.begin() + static_cast<std::ptrdiff_t>(worst_at));
  }
}

double ZinfEstimator::FitWeight(int i, const Eigen::Vector3d& t) const {
  if (!options_.normalize_epipolar_residuals) return weight_[i] / noise2_;
  const double lt = reference_[i].dot(t);
  const double dt = derotated_[i].dot(t);
  return weight_[i] / (noise2_ * std::max(2.0 - lt * lt - dt * dt, kTinyNorm));
}

}  // namespace ltnav::engine
