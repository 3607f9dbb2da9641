#include "engine/zinf/zinf_estimator.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>

#include "engine/common/angles.h"
#include "engine/common/check.h"
#include "engine/common/validate.h"
#include "engine/zinf/zinf_estimator_internal.h"

// The steps of Estimate() and their shared inputs; the stages live in
// zinf_rotation.cc, zinf_translation.cc and zinf_refinement.cc.

namespace ltnav::engine {

using zinf_detail::kTinyNorm;

namespace {

// Input bearings must be unit vectors to this much.
constexpr double kUnitNormTol = 1e-6;

// asin, by its odd series below 1/8 (to x⁹; the first term left out is under
// 3e-12 there), where every inlier's residual lies: the per-match residuals
// of the result are a fair share of an estimate's time otherwise.
double Asin(double x) {
  if (!(std::abs(x) < 0.125)) return std::asin(x);
  const double x2 = x * x;
  return x * (1.0 + x2 * (1.0 / 6.0 +
                          x2 * (3.0 / 40.0 +
                                x2 * (15.0 / 336.0 + x2 * (105.0 / 3456.0)))));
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
      RequireNonNegative("min_strong_flow_sign_sigmas",
                         min_strong_flow_sign_sigmas),
      RequireNonNegative("min_strong_flow_z", min_strong_flow_z),
      RequireAtLeast("min_confirmed_near_inliers", min_confirmed_near_inliers,
                     2),
      RequireNonNegative("min_confirming_flow_sign_sigmas",
                         min_confirming_flow_sign_sigmas),
      RequireInRange("max_translation_leverage", max_translation_leverage,
                     OpenClosed(0.0, 1.0)),
      RequireNonNegative("fit_flow_ramp_sigmas", fit_flow_ramp_sigmas),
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
  flow_ramp_ = options.fit_flow_ramp_sigmas * std::sqrt(2.0 * noise2_);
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
  bool have_t =
      EstimateTranslation(samples_, t, out.translation_iterations, joint_);

  // 3. Both together on all inliers, then the sets once more.
  if (have_t && options_.joint_refinement_iterations > 0) {
    RefineJointly(rotation, t, joint_);
    CollectRotationInliers(rotation, out.far_inliers);
    // No translation fit follows (have_t): no m_i m_iᵀ needed.
    Derotate(rotation, out.far_inliers, /*products=*/false);
    out.far_spread_rad = FarSpread(out.far_inliers);
  }
  out.far_max_azimuth_gap_rad = MaxAzimuthGap(out.far_inliers);
  out.reference_from_current = rotation;
  out.rotation_residuals_rad.resize(n);
  for (int i = 0; i < n; ++i) {
    const double chord = (reference_[i] - derotated_[i]).norm();
    out.rotation_residuals_rad[i] = 2.0 * Asin(std::min(1.0, 0.5 * chord));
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
  const double flow_sigmas = have_t ? FlowSignSigmas(t) : 0.0;
  const bool flow_agrees = options_.min_flow_sign_sigmas > 0.0 &&
                           flow_sigmas > options_.min_flow_sign_sigmas;
  // Fewer significant near inliers, confirmed by the sign test: a small
  // match set has few wrong matches to share an epipolar plane by chance.
  const bool confirmed =
      have_t && options_.min_confirming_flow_sign_sigmas > 0.0 &&
      significant >= options_.min_confirmed_near_inliers &&
      flow_sigmas >= options_.min_confirming_flow_sign_sigmas;
  bool enough = significant >= options_.min_near_inliers ||
                (have_t && flow_agrees) || confirmed;
  const bool fitted = have_t;
  if (!have_t) {
    // Too little parallax for the RANSAC's samples: still the best direction
    // the candidates give, for a caller that wants a weak one. The rotation
    // and every other field stay as they are.
    int weak_iterations = 0;
    have_t = EstimateTranslation(candidates_, t, weak_iterations, joint_);
  }
  if (have_t) {
    // The weak (or strong) direction and how well it is determined.
    out.homing_direction_in_reference = t;
    out.homing_uncertainty_rad = HomingUncertainty(t, joint_);
  }
  // The flow of the many, weighed by how far each moved: short-baseline
  // motion that neither test above sees makes the direction strong.
  const bool flow_moved =
      have_t && options_.min_strong_flow_z > 0.0 &&
      !(enough && significant > options_.min_near_inliers) &&
      FlowZ(t) >= options_.min_strong_flow_z;
  if (flow_moved && !enough) {
    enough = true;
    if (!fitted) CollectNearInliers(t, candidates_, out.near_inliers);
  }
  // Strong: status kOk with more significant near inliers than the least
  // that makes kOk, or flow one of the flow tests confirms. At the
  // reference, the wrong matches that happen to share an epipolar plane are
  // almost always just that least number.
  const bool strong =
      enough && (significant > options_.min_near_inliers ||
                 flow_sigmas >= options_.min_strong_flow_sign_sigmas ||
                 flow_moved || confirmed);
  out.translation_weak = have_t && !strong;
  if (!have_t || !enough) {
    out.near_inliers.clear();
    out.status = ZinfStatus::kNoTranslation;
    return out;
  }
  out.epipolar_residuals_rad.resize(n);
  for (int i = 0; i < n; ++i) {
    const double across = reference_[i].cross(t).norm();
    out.epipolar_residuals_rad[i] =
        across < kTinyNorm
            ? 0.0
            : Asin(std::min(1.0, std::abs(moment_[i].dot(t)) / across));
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
                             const std::vector<int>& far, bool products) {
  const int n = static_cast<int>(reference_.size());
  derotated_.resize(n);
  moment_.resize(n);
  moment2_.resize(n);
  for (auto& product : outer_) product.resize(n);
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
  if (products) {
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& m = moment_[i];
      outer_[0][i] = m.x() * m.x();
      outer_[1][i] = m.x() * m.y();
      outer_[2][i] = m.x() * m.z();
      outer_[3][i] = m.y() * m.y();
      outer_[4][i] = m.y() * m.z();
      outer_[5][i] = m.z() * m.z();
    }
  }
  all_.resize(all_count);
  candidates_.resize(candidate_count);
  samples_.resize(sample_count);
}
}  // namespace ltnav::engine
