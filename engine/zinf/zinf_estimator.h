#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "engine/common/result.h"
#include "engine/zinf/zinf_types.h"

namespace ltnav::engine {

// Estimates the rotation and the homing direction between a reference and a
// current view from matched bearings (Z∞, paper §IV, Eq. 2–6,
// engine/README.md):
//  1. rotation RANSAC on 2-match samples (closed-form rotation, MSAC score,
//     local refinement of each new best, adaptive termination); prior far
//     candidates are sampled first; a hypothesis whose inliers leave an
//     azimuth gap over max_azimuth_gap_rad is rejected, so translation cannot
//     pass for rotation (§IV); the winner is refined on its inliers (Kabsch);
//  2. translation: derotate, m_i = l'_i × l_i, RANSAC on 2-match samples
//     (t = m_a × m_b) scored by the epipolar-plane residual m_iᵀt normalised
//     by its predicted deviation, and the sign rule per landmark; t is the
//     eigenvector of the smallest eigenvalue of the 3×3 M = Σ w_i m_i m_iᵀ
//     (closed form), sign by Eq. 6; wrong matches with the leverage to pin t
//     to their own plane are removed by their deleted residual, and the
//     final fit bounds every match's leverage (max_translation_leverage)
//     and weights each by its flow towards t (fit_flow_ramp_sigmas);
//  3. (beyond the paper) a few Gauss-Newton steps refine R and t together on
//     all inliers: near landmarks then inform the rotation too, and far ones
//     with a little parallax stop biasing it.
// The status says what could not be determined (ZinfStatus); short-baseline
// flow that no single landmark makes significant counts by a sign test over
// all of them (min_flow_sign_sigmas).
//
// Every threshold derives from one sensor figure, bearing_noise_rad: the
// per-axis standard deviation of the angular error of one bearing.
//
// Deterministic: Estimate() reseeds from `seed` on every call, so the same
// input gives the same estimate. Thread-compatible: one instance per thread
// (it keeps scratch buffers so that steady-state calls do not allocate).
class ZinfEstimator {
 public:
  struct Options {
    // Per-axis standard deviation of one bearing's angular error; default
    // one 0.5° panorama pixel.
    double bearing_noise_rad = 0.00872664625997164788;
    // A far inlier's rotation residual is below this many noise sigmas of
    // the residual (√2 · bearing_noise_rad: both bearings are noisy).
    double rotation_threshold_sigmas = 2.5;
    // A near inlier's epipolar residual, normalised by its own predicted
    // standard deviation, is below this.
    double translation_threshold_sigmas = 3.0;
    // RANSAC stops once a better hypothesis is this unlikely to exist.
    double confidence = 0.999;
    int max_rotation_iterations = 1000;
    int max_translation_iterations = 500;
    // Of the rotation iterations, at most this many sample the prior far
    // candidates only.
    int max_prior_iterations = 20;
    // Reweighted refinements of each stage's winner.
    int refinement_iterations = 3;
    // Minimal samples closer than this (or closer to antipodal) are redrawn:
    // they leave the rotation about their axis badly conditioned.
    double min_sample_separation_rad = 0.1;
    // The §IV guard: the far set must not leave a larger azimuth gap. π as
    // in the paper; 2π switches the guard off.
    double max_azimuth_gap_rad = 3.14159265358979323846;
    int min_matches = 5;
    int min_far_inliers = 5;
    double min_far_spread_rad = 0.05;
    // A homing direction needs at least this many near inliers whose
    // parallax is over min_parallax_sigmas residual sigmas (√2 ·
    // bearing_noise_rad); fewer is what noise and the odd wrong match
    // produce on their own: the flow is within noise, "at the reference".
    int min_near_inliers = 6;
    double min_parallax_sigmas = 3.5;
    // With fewer such landmarks (short baselines: the flow of each one is
    // within noise), the homing direction is still reported when the flow
    // of the many agrees with it: among the matches within max_parallax_rad,
    // those moved by more than one residual sigma towards the homing
    // direction outnumber those moved as far away from it by at least this
    // many standard deviations of a sign test (√(count of both)). Noise and
    // wrong matches move either way alike; 0 switches the test off. Off by
    // default: on hard bearing sets (N = 100, 40 % wrong, 0.08–0.4 m) 3
    // cuts translation failures by a fifth, but in the simulated repeat it
    // hands the repeater weak homing directions close to a viewframe where
    // "at the reference" served it better (mean goal error 0.030 m → 0.064 m
    // on indoor-lab, 5 seeds).
    double min_flow_sign_sigmas = 0.0;
    // A homing direction of status kOk is strong (translation_weak false)
    // when more than min_near_inliers significant near inliers support it,
    // or the sign test above gives at least this many sigmas. At the
    // reference, the wrong matches that happen to share one epipolar plane
    // make kOk now and then, and almost always with just min_near_inliers
    // of them (measured on hard generated bearing sets, 40 standstill scenes
    // each of five settings: 2 kOk, both with 6, flow 1.1 and 3.2 sigmas;
    // of 1873 kOk while moving, 56 had 6, and 5 of those within 10° of the
    // truth had flow under 3.5 sigmas). 0 makes every kOk strong.
    double min_strong_flow_sign_sigmas = 3.5;
    // A smaller match set leaves fewer landmarks with a significant parallax
    // (short baselines), but also fewer wrong matches to share one epipolar
    // plane by chance: at the reference, on hard generated bearing sets with
    // N = 100–150 (35–40 % wrong), at most 4–5 wrong matches did (of 100
    // standstills each), where N = 250–300 reached 6–7. So a homing
    // direction with at least min_confirmed_near_inliers significant near
    // inliers is strong and kOk when the sign test above (towards against
    // away) confirms it by at least min_confirming_flow_sign_sigmas.
    // Measured on such sets (0.6° noise, baselines 0.08–0.4 m, 1000 moving
    // and 100 standstill scenes each; engine/zinf/README.md), 4 and 2.5:
    // translation failures of strong directions from 1.51–2.14 to 1.18–1.72
    // times the true-label limit's at N = 110–150 (tuning), held out
    // 1.23–1.99 → 1.11–1.64, 3 of 400 held-out standstills made strong.
    // Off (0) by default: in the simulated repeat (indoor-lab, 3 seeds,
    // trims 0 and 2) it stopped further from the goals, as the other flow
    // tests did. 0 switches the test off.
    int min_confirmed_near_inliers = 4;
    double min_confirming_flow_sign_sigmas = 0.0;
    // The flow test that sees short-baseline motion: each match within
    // max_parallax_rad gives its flow along its epipolar circle towards the
    // homing direction, in residual sigmas (√2 · bearing_noise_rad), clipped
    // to ±2 so that a wrong match counts no more than a real landmark moved
    // by two sigmas; z = Σ ψ / √(Σ ψ²), the self-normalised sum (noise and
    // wrong matches move either way alike and only widen the denominator).
    // Where the count of significant near inliers and the sign test above
    // miss it (every landmark's flow within noise, but the flow of the many
    // towards t), z at or above this makes the homing direction strong and
    // the status kOk. Unlike the sign test it weighs how far each match
    // moved, not only which way. On hard generated bearing sets (0.6° noise,
    // baselines 0.08–0.4 m, 35–40 % wrong, N = 100–300; engine/zinf/README.md)
    // z stayed below 3.7 at every one of 800 standstills, and 4 cut the
    // strong-direction failures from 1.23–1.99 to 1.08–1.92 times the
    // true-label limit's. Off (0) by default: in the simulated repeat it
    // hands the repeater strong directions near a viewframe where "at the
    // reference" served it better (tune-corridor, 3 seeds, trims 0 and 2:
    // median goal error 0.121 m → 0.153 m; indoor-lab 0.123 → 0.126 m, and
    // longer repeats), as the sign test did.
    double min_strong_flow_z = 0.0;
    // A landmark whose derotated bearing moved further than this is taken
    // for a wrong match and left out of the translation. Between views a
    // robot compares, a real landmark moves this far only when it is closer
    // than 1.4 baselines; a wrong match moves further than this about 80 %
    // of the time, and those are the ones with the leverage to drag t off
    // (m_i = l'_i × l_i grows with the parallax). π switches the gate off.
    double max_parallax_rad = 0.78539816339744831;  // 45°
    // Bounded influence in the final fit of the homing direction: no match
    // may carry more than this share of the information about it (its
    // leverage, out of 2 for the two degrees of freedom) in any direction;
    // a match above it is down-weighted until it is not. m_i grows with the
    // parallax, so one wrong match that happens to lie near its epipolar
    // plane with a large parallax outweighs all real landmarks with short-
    // baseline flow and drags t onto its own plane, where it fits; this
    // cap keeps t with the many. 1 switches it off.
    double max_translation_leverage = 0.3;
    // Flow weighting in the final fit of the homing direction: a match's
    // weight follows its flow along its epipolar circle, linearly over this
    // many residual sigmas (√2 · bearing_noise_rad) centred on no flow: half
    // at no flow, full from half of it towards t, zero from half of it away.
    // A far landmark informs t not at all, but adds the noise of its m_i; its
    // flow is as often away as towards, a near one's towards t. The fit takes
    // the far set in (short baselines leave near landmarks among it). Half,
    // not zero, at no flow: where all flow is within noise a weight from zero
    // follows the noise of the t it came from (the simulated repeat stopped
    // further from its goals). Measured on hard generated bearing sets (five
    // settings, N = 100–300, 35–40 % wrong, baselines 0.08–0.4 m; see
    // engine/zinf/README.md), tuning seeds: translation failures 1.35 → 1.23
    // times the true-label limit's (every direction reported), 1.73 → 1.66
    // (strong ones). 0 switches it off.
    double fit_flow_ramp_sigmas = 3.0;
    // true divides each term of M by the predicted variance of m_iᵀt
    // (Sampson weighting); false is the plain M of Eq. 3, which measured
    // better on every benchmark file tried (translation median / p90 on
    // zinf-default 1.50° / 4.54° against 1.76° / 4.68°; N = 100 2.48° /
    // 8.91° against 2.97° / 10.1°; 1° noise 3.55° / 13.1° against 4.43° /
    // 15.9°), presumably because the weights come from a noisy t.
    bool normalize_epipolar_residuals = false;
    // Gauss-Newton steps refining rotation and homing direction together on
    // all inliers, far and near (0: the two stages of the paper only). One
    // step from the two-stage estimate (a one-step estimator) measured best:
    // iterating on converges towards the fixed point of the one-sided
    // along-circle residual, which far landmarks bias (rotation median
    // 0.118° after one step, 0.135° after four, zinf-default.txt; the same
    // order on four other generated files).
    int joint_refinement_iterations = 1;

    // Names the field, the value and the rule.
    Status Validate() const;
  };

  // `options` must have passed Validate() (checked).
  ZinfEstimator(const Options& options, uint64_t seed);

  // Fails with kInvalidArgument when a bearing is not unit norm (to 1e-6) or
  // not finite, or a weight is negative or not finite; the pointer names the
  // match. Degenerate geometry is not an error: it is the returned status.
  Result<ZinfEstimate> Estimate(const std::vector<BearingMatch>& matches);

  const Options& options() const { return options_; }

 private:
  Eigen::Matrix3d EstimateRotation(int& iterations, bool& found);
  // Minimal samples from `pool` (samples_ or candidates_).
  bool EstimateTranslation(const std::vector<int>& pool, Eigen::Vector3d& t,
                           int& iterations, std::vector<int>& inliers);
  // fitted: t is already the bounded fit of `inliers`.
  void PruneByDeletedResiduals(Eigen::Vector3d& t, std::vector<int>& inliers,
                               bool fitted) const;
  double FitWeight(int i, const Eigen::Vector3d& t) const;
  int PreviewRotationInliers(const Eigen::Matrix3d& r) const;
  double ScoreRotation(const Eigen::Matrix3d& r,
                       std::vector<int>& inliers) const;
  double ScoreTranslation(const Eigen::Vector3d& t,
                          std::vector<int>& inliers) const;
  double RotationCost(const Eigen::Matrix3d& r, double bound) const;
  // |l_i − R l'_i|², from soa_.
  double RotationChord2(const Eigen::Matrix3d& r, int i) const {
    const double cx = soa_[3][i], cy = soa_[4][i], cz = soa_[5][i];
    const double dx = soa_[0][i] - (r(0, 0) * cx + r(0, 1) * cy + r(0, 2) * cz);
    const double dy = soa_[1][i] - (r(1, 0) * cx + r(1, 1) * cy + r(1, 2) * cz);
    const double dz = soa_[2][i] - (r(2, 0) * cx + r(2, 1) * cy + r(2, 2) * cz);
    return dx * dx + dy * dy + dz * dz;
  }
  int CollectRotationInliers(const Eigen::Matrix3d& r, std::vector<int>& out);
  Eigen::Matrix3d FitRotation(const std::vector<int>& inliers) const;
  void SortByAzimuth(const std::vector<int>& indices);
  bool AzimuthGapExceeds(const std::vector<int>& indices, double gap_rad);
  double MaxAzimuthGap(const std::vector<int>& indices);
  // cos θ and sin θ of the counter-clockwise angle from the k-th to the
  // next bearing of gap_order_; true when that gap is the whole circle.
  bool GapCosSin(std::size_t k, double& c, double& s) const;
  double FarSpread(const std::vector<int>& far) const;
  // products: also outer_, which only FitTranslation reads.
  void Derotate(const Eigen::Matrix3d& rotation, const std::vector<int>& far,
                bool products = true);
  void RefineJointly(Eigen::Matrix3d& rotation, Eigen::Vector3d& t,
                     const std::vector<int>& points) const;
  double NearResidual2(int i, const Eigen::Vector3d& t) const;
  double TranslationCost(const Eigen::Vector3d& t, double bound) const;
  int CollectNearInliers(const Eigen::Vector3d& t, const std::vector<int>& pool,
                         std::vector<int>& out) const;
  // bounded: with the leverage cap of Options::max_translation_leverage.
  bool FitTranslation(const std::vector<int>& inliers,
                      const Eigen::Vector3d& previous, Eigen::Vector3d& t,
                      bool bounded = false) const;
  // The sign test of min_flow_sign_sigmas over the matches within
  // max_parallax_rad: (towards − away) / √(towards + away) for the homing
  // direction t; 0 when none moved by a residual sigma.
  double FlowSignSigmas(const Eigen::Vector3d& t) const;
  // The flow test of min_strong_flow_z over the matches within
  // max_parallax_rad; 0 when none has a direction along its circle.
  double FlowZ(const Eigen::Vector3d& t) const;
  // 1-σ angular error of t along its worst-determined axis, from the
  // epipolar information of `inliers`; π when undetermined.
  double HomingUncertainty(const Eigen::Vector3d& t,
                           const std::vector<int>& inliers) const;
  uint64_t NextRandom();
  int RandomIndex(int n);

  Options options_;
  uint64_t seed_;
  uint64_t rng_state_ = 0;
  double rotation_threshold2_ = 0.0;     // squared chord
  double translation_threshold2_ = 0.0;  // squared normalised residual
  double noise2_ = 0.0;                  // bearing_noise_rad²
  double significant2_ = 0.0;  // squared chord of a significant parallax
  double sign_tol_ = 0.0;      // chord
  // Flow along the epipolar circle of full weight (fit_flow_ramp_sigmas);
  // 0: no flow weighting.
  double flow_ramp_ = 0.0;

  // Scratch, sized per call; reused so steady-state calls do not allocate.
  std::vector<Eigen::Vector3d> reference_;  // l_i
  std::vector<Eigen::Vector3d> current_;    // l'_i
  // l_i and l'_i by coordinate (x, y, z of l, then of l'), for the loops of
  // the rotation score.
  std::array<std::vector<double>, 6> soa_;
  std::vector<double> weight_;
  std::vector<int> prior_;
  std::vector<int> preview_;
  std::vector<char> is_prior_;
  std::vector<Eigen::Vector2d> horizontal_;  // of l_i, unit; zero at a pole
  std::vector<std::pair<double, int>> gap_order_;
  std::vector<int> inliers_;
  std::vector<int> best_inliers_;
  std::vector<int> scratch_;
  std::vector<Eigen::Vector3d> derotated_;  // R l'_i
  std::vector<Eigen::Vector3d> moment_;     // m_i = R l'_i × l_i
  std::vector<double> moment2_;             // |m_i|²
  // The six distinct products of m_i m_iᵀ (xx, xy, xz, yy, yz, zz), by
  // product, for the sums of FitTranslation.
  std::array<std::vector<double>, 6> outer_;
  std::vector<int> candidates_;  // outside the far set
  std::vector<int> samples_;     // candidates with a significant parallax
  std::vector<char> is_sample_;
  std::vector<int> all_;    // within max_parallax_rad
  std::vector<int> joint_;  // inliers of the joint fit
  std::vector<char> is_far_;
  // Per match: its weight in the bounded-influence fit (FitTranslation).
  mutable std::vector<double> influence_;
};

}  // namespace ltnav::engine
