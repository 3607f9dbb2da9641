#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <optional>
#include <vector>

#include "engine/common/angles.h"
#include "engine/zinf/zinf_estimator.h"
#include "engine/zinf/zinf_estimator_internal.h"

// Stage 2 of ZinfEstimator: the homing direction on derotated bearings
// (2-match RANSAC on epipolar planes, the bounded-influence fit of Eq. 3-6,
// pruning by deleted residuals, the flow sign test).

namespace ltnav::engine {

using zinf_detail::kInf;
using zinf_detail::kTinyNorm;

namespace {

// Passes of the bounded-influence reweighting in FitTranslation.
constexpr int kInfluencePasses = 4;

// Clip of each match's flow in FlowZ, in residual sigmas.
constexpr double kFlowZClip = 2.0;

// How far a match moved along its epipolar circle towards t (reference
// bearing `l`, derotated current bearing `derotated`), in radians; none at
// the epipole, where the circle has no direction. FlowSignSigmas and FlowZ
// weigh it.
std::optional<double> FlowTowards(const Eigen::Vector3d& l,
                                  const Eigen::Vector3d& derotated,
                                  const Eigen::Vector3d& t) {
  const double across2 = l.cross(t).squaredNorm();
  if (across2 < kTinyNorm) return std::nullopt;
  return (derotated - l).dot(t - l.dot(t) * l) / std::sqrt(across2);
}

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

}  // namespace

// Forced inline: the scoring loops call it once per match.
[[gnu::always_inline]] inline double ZinfEstimator::NearResidual2(
    int i, const Eigen::Vector3d& t) const {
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
  // predicted variance of m_iᵀt at the previous t (Sampson weighting). The
  // six distinct products of each m_i m_iᵀ come from Derotate (outer_), and
  // the sign of Eq. 6 is linear in t: one sum of the flow serves every pass.
  // The bounded fit also weights each match by its flow towards the
  // previous t (Options::fit_flow_ramp_sigmas).
  influence_.resize(reference_.size());
  Eigen::Vector3d flow = Eigen::Vector3d::Zero();
  const bool flow_weighted = bounded && flow_ramp_ > 0.0;
  for (const int i : inliers) {
    influence_[i] = FitWeight(i, previous);
    const Eigen::Vector3d moved = derotated_[i] - reference_[i];
    flow += weight_[i] * moved;
    if (flow_weighted) {
      const Eigen::Vector3d& l = reference_[i];
      const double across2 = l.cross(previous).squaredNorm();
      const double along =
          across2 < kTinyNorm
              ? 0.0
              : moved.dot(previous - l.dot(previous) * l) / std::sqrt(across2);
      influence_[i] *= std::clamp(0.5 + along / flow_ramp_, 0.0, 1.0);
    }
  }
  const double cap = options_.max_translation_leverage;
  for (int pass = 0;; ++pass) {
    double sum[6] = {};
    for (const int i : inliers) {
      const double w = influence_[i];
      for (int k = 0; k < 6; ++k) sum[k] += w * outer_[k][i];
    }
    Eigen::Matrix3d m;
    m << sum[0], sum[1], sum[2], sum[1], sum[3], sum[4], sum[2], sum[4], sum[5];
    if (!(m.trace() > 0.0)) return false;
    // Smallest eigenvector of the symmetric 3×3 M in closed form (Eq. 4–5).
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
    eigen.computeDirect(m);
    const Eigen::Vector3d candidate = eigen.eigenvectors().col(0).normalized();
    // Sign by Eq. 6: the landmarks move towards the homing direction.
    t = flow.dot(candidate) < 0.0 ? -candidate : candidate;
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

double ZinfEstimator::FlowSignSigmas(const Eigen::Vector3d& t) const {
  // The flow of each match along its epipolar circle, towards t positive.
  // Without translation, noise and wrong matches move either way alike.
  const double sigma = std::sqrt(2.0 * noise2_);
  int towards = 0, away = 0;
  for (const int i : all_) {
    const std::optional<double> along =
        FlowTowards(reference_[i], derotated_[i], t);
    if (!along) continue;
    towards += *along > sigma ? 1 : 0;
    away += *along < -sigma ? 1 : 0;
  }
  if (towards + away == 0) return 0.0;
  return (towards - away) / std::sqrt(static_cast<double>(towards + away));
}

double ZinfEstimator::FlowZ(const Eigen::Vector3d& t) const {
  // ψ_i: flow along the epipolar circle towards t in residual sigmas,
  // clipped to ±kFlowZClip.
  const double inverse_sigma = 1.0 / std::sqrt(2.0 * noise2_);
  double sum = 0.0, sum2 = 0.0;
  for (const int i : all_) {
    const std::optional<double> along =
        FlowTowards(reference_[i], derotated_[i], t);
    if (!along) continue;
    const double psi =
        std::clamp(*along * inverse_sigma, -kFlowZClip, kFlowZClip);
    sum += psi;
    sum2 += psi * psi;
  }
  return sum2 > 0.0 ? sum / std::sqrt(sum2) : 0.0;
}

double ZinfEstimator::HomingUncertainty(const Eigen::Vector3d& t,
                                        const std::vector<int>& inliers) const {
  // Information about t in its tangent plane, Σ g_i g_iᵀ / var(m_iᵀt), with
  // g_i = m_i in that plane; its weakest axis gives the 1-σ error.
  const Eigen::Vector3d b1 = t.unitOrthogonal();
  const Eigen::Vector3d b2 = t.cross(b1);
  Eigen::Matrix2d information = Eigen::Matrix2d::Zero();
  for (const int i : inliers) {
    const double lt = reference_[i].dot(t), dt = derotated_[i].dot(t);
    const double s2 = std::max(2.0 - lt * lt - dt * dt, kTinyNorm);
    const Eigen::Vector2d g(b1.dot(moment_[i]), b2.dot(moment_[i]));
    information += weight_[i] / (noise2_ * s2) * g * g.transpose();
  }
  const double weakest =
      0.5 *
      (information.trace() - std::hypot(information(0, 0) - information(1, 1),
                                        2.0 * information(0, 1)));
  return weakest > 0.0 ? std::min(kPi, 1.0 / std::sqrt(weakest)) : kPi;
}

bool ZinfEstimator::EstimateTranslation(const std::vector<int>& pool,
                                        Eigen::Vector3d& t, int& iterations,
                                        std::vector<int>& inliers) {
  // Minimal samples come from `pool`: normally samples_, the landmarks with
  // a significant parallax (with less, the epipolar plane of one landmark is
  // too uncertain to make a useful hypothesis); candidates_ for a weak
  // direction when fewer than two have one. All candidates score and fit.
  const int count = static_cast<int>(pool.size());
  const bool pool_is_candidates = &pool == &candidates_;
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
    const int a = pool[ia];
    const int b = pool[ib];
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
    // Every inlier is a candidate; not every one is a sample.
    const auto sample_inliers =
        pool_is_candidates
            ? static_cast<std::ptrdiff_t>(inliers_.size())
            : std::count_if(inliers_.begin(), inliers_.end(),
                            [&](int i) { return is_sample_[i]; });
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
  bool settled = false;
  for (int k = 0; k < options_.refinement_iterations; ++k) {
    if (best_inliers_.size() < 2) break;
    Eigen::Vector3d refined;
    if (!FitTranslation(best_inliers_, best, refined, /*bounded=*/true)) break;
    best = refined;
    CollectNearInliers(best, all_, inliers_);
    settled = inliers_ == best_inliers_;
    if (settled) break;
    best_inliers_.swap(inliers_);
  }
  // Settled, `best` is the bounded fit of best_inliers_ already; with the
  // plain M the fit does not depend on the t it starts from, so fitting them
  // again would give it once more.
  PruneByDeletedResiduals(best, best_inliers_,
                          settled && !options_.normalize_epipolar_residuals);
  t = best;
  inliers = best_inliers_;
  return true;
}

void ZinfEstimator::PruneByDeletedResiduals(Eigen::Vector3d& t,
                                            std::vector<int>& inliers,
                                            bool fitted) const {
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
    if (removed > 0 || !fitted) {
      Eigen::Vector3d refined;
      if (!FitTranslation(inliers, t, refined, /*bounded=*/true)) return;
      t = refined;
    }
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
