#include "engine/zinf/zinf_estimator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "engine/common/angles.h"
#include "engine/geometry/bearing.h"
#include "engine/geometry/panorama.h"
#include "engine/geometry/rotation.h"
#include "tests/engine/zinf/synthetic_scene.h"
#include "tests/support/source_dir.h"

namespace ltnav::engine {
namespace {

using testing::MakeScene;
using testing::Scene;
using testing::SceneRng;
using testing::SceneSpec;

// Bounds for one scene with 0.5° noise per bearing and ~240 matches; the
// accuracy limit there is about 0.13° and 1.6° (median, ../shared/bench).
constexpr double kRotationTolRad = DegToRad(0.5);
constexpr double kHomingTolRad = DegToRad(6.0);
// Noise-free data must come out exact up to rounding.
constexpr double kExactTolRad = 1e-9;
constexpr double kNoiseRad = DegToRad(0.5);
// A solver fooled by the wall of ForwardMotion... is off by about 8°.
constexpr double kFooledRotationRad = DegToRad(3.0);

double RotationError(const ZinfEstimate& e, const Scene& s) {
  return RotationDistance(e.reference_from_current, s.reference_from_current);
}
double HomingError(const ZinfEstimate& e, const Scene& s) {
  return AngleBetween(e.homing_direction_in_reference,
                      s.homing_direction_in_reference);
}

ZinfEstimate EstimateOrDie(const Scene& scene,
                           const ZinfEstimator::Options& options = {},
                           uint64_t seed = 1) {
  ZinfEstimator estimator(options, seed);
  Result<ZinfEstimate> estimate = estimator.Estimate(scene.matches);
  EXPECT_TRUE(estimate.has_value()) << estimate.error().message;
  return estimate.has_value() ? *estimate : ZinfEstimate{};
}

SceneSpec TypicalSpec(uint64_t seed) {
  SceneSpec spec;
  spec.reference_from_current = RotationFromRollPitchYaw(0.05, -0.07, 2.5);
  spec.current_position_in_reference = Eigen::Vector3d(0.25, -0.2, 0.03);
  spec.outlier_ratio = 0.2;
  spec.noise_rad = kNoiseRad;
  spec.seed = seed;
  return spec;
}

TEST(ZinfEstimator, RecoversExactMotionFromNoiseFreeMatches) {
  // Noise-free: the far landmarks must be truly at infinity (at 50 m a
  // 0.3 m baseline is a 0.3° parallax), and the sensor model says so.
  SceneSpec spec = TypicalSpec(/*seed=*/3);
  spec.outlier_ratio = 0.0;
  spec.noise_rad = 0.0;
  spec.far_min_m = spec.far_max_m = 1e9;
  const Scene scene = MakeScene(spec);
  ZinfEstimator::Options exact;
  exact.bearing_noise_rad = 1e-7;

  const ZinfEstimate e = EstimateOrDie(scene, exact);

  ASSERT_EQ(e.status, ZinfStatus::kOk);
  EXPECT_LT(RotationError(e, scene), kExactTolRad);
  EXPECT_LT(HomingError(e, scene), kExactTolRad);
}

TEST(ZinfEstimator, RecoversMotionOverTheFullSphereWithNoiseAndOutliers) {
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    SceneSpec spec = TypicalSpec(seed);
    spec.elevation_min_rad = -kPi / 2;
    spec.elevation_max_rad = kPi / 2;
    const Scene scene = MakeScene(spec);

    const ZinfEstimate e = EstimateOrDie(scene);

    ASSERT_EQ(e.status, ZinfStatus::kOk) << "seed " << seed;
    EXPECT_LT(RotationError(e, scene), kRotationTolRad) << "seed " << seed;
    EXPECT_LT(HomingError(e, scene), kHomingTolRad) << "seed " << seed;
  }
}

TEST(ZinfEstimator, SeparatesFarNearAndWrongMatches) {
  const Scene scene = MakeScene(TypicalSpec(/*seed=*/4));

  const ZinfEstimate e = EstimateOrDie(scene);

  ASSERT_EQ(e.status, ZinfStatus::kOk);
  int wrong_in_far = 0, far_found = 0, wrong_in_near = 0;
  for (int i : e.far_inliers) {
    wrong_in_far += scene.is_outlier[i] ? 1 : 0;
    far_found += scene.is_far[i] && !scene.is_outlier[i] ? 1 : 0;
  }
  for (int i : e.near_inliers) wrong_in_near += scene.is_outlier[i] ? 1 : 0;
  EXPECT_EQ(wrong_in_far, 0);
  EXPECT_LE(wrong_in_near, 2);
  EXPECT_GT(far_found, 80);  // of ~96 far landmarks that are not wrong
  EXPECT_GT(e.near_inliers.size(), 30u);
  EXPECT_GT(e.far_spread_rad, DegToRad(30));
  EXPECT_LE(e.far_max_azimuth_gap_rad, kPi);
  ASSERT_EQ(e.rotation_residuals_rad.size(), scene.matches.size());
  EXPECT_LT(e.far_rms_residual_rad, 4 * kNoiseRad);
}

TEST(ZinfEstimator, IgnoresAMovingObject) {
  SceneSpec spec = TypicalSpec(/*seed=*/5);
  spec.outlier_ratio = 0.1;
  Scene scene = MakeScene(spec);
  // A car 4 m away that drives 0.6 m sideways between the views: 40
  // landmarks whose flow fits neither the rotation nor the translation.
  SceneRng rng(/*seed=*/11);
  const Eigen::Vector3d car(0.0, 4.0, 0.0), drive(0.6, 0.0, 0.0);
  const std::size_t first_car = scene.matches.size();
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector3d p =
        car + Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-0.3, 0.3),
                              rng.Uniform(-0.5, 0.8));
    testing::AddLandmark(p, p + drive, spec.reference_from_current,
                         spec.current_position_in_reference, kNoiseRad, rng,
                         scene);
  }

  const ZinfEstimate e = EstimateOrDie(scene);

  ASSERT_EQ(e.status, ZinfStatus::kOk);
  EXPECT_LT(RotationError(e, scene), kRotationTolRad);
  EXPECT_LT(HomingError(e, scene), kHomingTolRad);
  const auto on_car = [&](int i) { return i >= static_cast<int>(first_car); };
  EXPECT_EQ(std::count_if(e.far_inliers.begin(), e.far_inliers.end(), on_car),
            0);
  EXPECT_LE(std::count_if(e.near_inliers.begin(), e.near_inliers.end(), on_car),
            4);
}

TEST(ZinfEstimator, PureRotationHasRotationButNoTranslation) {
  SceneSpec spec = TypicalSpec(/*seed=*/6);
  spec.current_position_in_reference = Eigen::Vector3d::Zero();
  spec.reference_from_current = RotationFromRollPitchYaw(0.1, 0.05, -3.0);
  const Scene scene = MakeScene(spec);

  const ZinfEstimate e = EstimateOrDie(scene);

  EXPECT_EQ(e.status, ZinfStatus::kNoTranslation);
  EXPECT_TRUE(e.has_rotation());
  EXPECT_FALSE(e.has_homing_direction());
  EXPECT_LT(RotationError(e, scene), kRotationTolRad);
  // Whatever direction the noise gives is reported as weak, never strong.
  EXPECT_FALSE(e.has_strong_homing_direction());
  EXPECT_EQ(e.translation_weak, e.has_any_homing_direction());
}

TEST(ZinfEstimator, ZeroMotionIsAtTheReference) {
  SceneSpec spec = TypicalSpec(/*seed=*/7);
  spec.current_position_in_reference = Eigen::Vector3d::Zero();
  spec.reference_from_current = Eigen::Matrix3d::Identity();
  const Scene scene = MakeScene(spec);

  const ZinfEstimate e = EstimateOrDie(scene);

  EXPECT_EQ(e.status, ZinfStatus::kNoTranslation);
  EXPECT_LT(RotationAngle(e.reference_from_current), kRotationTolRad);
}

// A panorama's keypoints share columns: many bearings at one azimuth, whose
// horizontal directions differ by rounding only. Neighbours at one azimuth
// must not pass for a gap of almost 360° (a rounding-negative sine did, so
// an image against itself had no far set).
TEST(ZinfEstimator, BearingsSharingAzimuthsAreNoAzimuthGap) {
  const Panorama panorama = *Panorama::Create({});
  for (const double yaw_deg : {0.0, 10.0, -93.0}) {
    const Eigen::Matrix3d reference_from_current =
        RotationFromRollPitchYaw(0.0, 0.0, DegToRad(yaw_deg));
    std::vector<BearingMatch> matches;
    for (int column = 16; column < 736; column += 9) {
      for (const int row : {5, 31, 60, 97, 120, 151, 170}) {
        BearingMatch m;
        m.bearing_in_reference =
            panorama.BearingFromPixel({column + 0.5, row + 0.5});
        m.bearing_in_current =
            (reference_from_current.transpose() * m.bearing_in_reference)
                .normalized();
        matches.push_back(m);
      }
    }
    ZinfEstimator zinf(ZinfEstimator::Options{}, /*seed=*/1);
    const ZinfEstimate e = *zinf.Estimate(matches);
    ASSERT_TRUE(e.has_rotation())
        << "yaw " << yaw_deg << ": " << ZinfStatusName(e.status);
    EXPECT_EQ(e.far_inliers.size(), matches.size());
    EXPECT_LT(
        RotationDistance(e.reference_from_current, reference_from_current),
        kExactTolRad);
    EXPECT_LT(e.far_max_azimuth_gap_rad, DegToRad(5.0));
  }
}

TEST(ZinfEstimator, PureTranslationHasIdentityRotation) {
  SceneSpec spec = TypicalSpec(/*seed=*/8);
  spec.reference_from_current = Eigen::Matrix3d::Identity();
  const Scene scene = MakeScene(spec);

  const ZinfEstimate e = EstimateOrDie(scene);

  ASSERT_EQ(e.status, ZinfStatus::kOk);
  EXPECT_LT(RotationAngle(e.reference_from_current), kRotationTolRad);
  EXPECT_LT(HomingError(e, scene), kHomingTolRad);
}

// Forward motion past a wall on the left: the wall's landmarks all flow
// backwards by about the same angle, as a yaw would move them, and they
// outnumber the far landmarks five to one. A solver that takes the largest
// consensus for rotation turns the translation into a yaw; the §IV guard
// rejects that hypothesis because its inliers cover only 60° of azimuth.
Scene ForwardPastAWall() {
  SceneSpec spec;
  spec.current_position_in_reference = Eigen::Vector3d(0.3, 0.0, 0.0);
  spec.far_count = 30;
  spec.near_count = 0;
  spec.noise_rad = DegToRad(0.2);
  spec.seed = 9;
  Scene scene = MakeScene(spec);
  SceneRng rng(/*seed=*/12);
  for (int k = 0; k < 150; ++k) {
    // On a vertical cylinder of radius 2 m: the same horizontal flow at
    // every height.
    const double azimuth = rng.Uniform(DegToRad(60), DegToRad(120));
    const Eigen::Vector3d p(2.0 * std::cos(azimuth), 2.0 * std::sin(azimuth),
                            rng.Uniform(-1.0, 1.5));
    testing::AddLandmark(p, p, spec.reference_from_current,
                         spec.current_position_in_reference, spec.noise_rad,
                         rng, scene);
    scene.is_far.push_back(false);
    scene.is_outlier.push_back(false);
  }
  return scene;
}

TEST(ZinfEstimator, ForwardMotionPastAWallIsNotTakenForRotation) {
  const Scene scene = ForwardPastAWall();
  ZinfEstimator::Options naive;
  naive.max_azimuth_gap_rad = 2 * kPi;  // the guard off

  const ZinfEstimate guarded = EstimateOrDie(scene);
  const ZinfEstimate fooled = EstimateOrDie(scene, naive);

  ASSERT_EQ(guarded.status, ZinfStatus::kOk);
  EXPECT_LT(RotationAngle(guarded.reference_from_current), kRotationTolRad);
  EXPECT_LT(HomingError(guarded, scene), kHomingTolRad);
  EXPECT_GT(RotationAngle(fooled.reference_from_current), kFooledRotationRad);
}

TEST(ZinfEstimator, PriorFarCandidatesCutRotationIterations) {
  SceneSpec spec = TypicalSpec(/*seed=*/10);
  spec.far_count = 40;
  spec.near_count = 160;
  spec.outlier_ratio = 0.4;
  Scene with_prior = MakeScene(spec);
  for (std::size_t i = 0; i < with_prior.matches.size(); ++i) {
    with_prior.matches[i].prior_far = with_prior.is_far[i];  // some are wrong
  }

  const ZinfEstimate blind = EstimateOrDie(MakeScene(spec));
  const ZinfEstimate hinted = EstimateOrDie(with_prior);

  ASSERT_TRUE(hinted.has_rotation());
  EXPECT_LT(RotationError(hinted, with_prior), kRotationTolRad);
  EXPECT_LT(hinted.rotation_iterations, blind.rotation_iterations / 2);
}

TEST(ZinfEstimator, IsDeterministicForASeed) {
  const Scene scene = MakeScene(TypicalSpec(/*seed=*/13));
  ZinfEstimator estimator(ZinfEstimator::Options{}, /*seed=*/42);

  const Result<ZinfEstimate> first = estimator.Estimate(scene.matches);
  const Result<ZinfEstimate> again = estimator.Estimate(scene.matches);
  const ZinfEstimate fresh = EstimateOrDie(scene, {}, /*seed=*/42);

  ASSERT_TRUE(first.has_value() && again.has_value());
  EXPECT_EQ(first->reference_from_current, again->reference_from_current);
  EXPECT_EQ(first->homing_direction_in_reference,
            again->homing_direction_in_reference);
  EXPECT_EQ(first->far_inliers, fresh.far_inliers);
  EXPECT_EQ(first->near_inliers, fresh.near_inliers);
  EXPECT_EQ(first->homing_direction_in_reference,
            fresh.homing_direction_in_reference);
}

TEST(ZinfEstimator, UniformWeightsDoNotChangeTheEstimate) {
  const Scene scene = MakeScene(TypicalSpec(/*seed=*/14));
  Scene heavy = scene;
  for (BearingMatch& m : heavy.matches) m.weight = 4.0;

  const ZinfEstimate plain = EstimateOrDie(scene);
  const ZinfEstimate weighted = EstimateOrDie(heavy);

  EXPECT_LT(RotationDistance(plain.reference_from_current,
                             weighted.reference_from_current),
            kExactTolRad);
  EXPECT_LT(AngleBetween(plain.homing_direction_in_reference,
                         weighted.homing_direction_in_reference),
            kExactTolRad);
}

TEST(ZinfEstimator, ZeroWeightsSilenceBiasedLandmarks) {
  // 30 near landmarks whose current bearings were all tracked 1.5° too far
  // up: consistent enough to join the near set, wrong enough to tilt t.
  SceneSpec spec = TypicalSpec(/*seed=*/15);
  spec.outlier_ratio = 0.0;
  Scene biased = MakeScene(spec);
  const Eigen::Matrix3d tilt =
      RotationFromAxisAngle(Eigen::Vector3d::UnitY(), DegToRad(-1.5));
  int tilted = 0;
  for (std::size_t i = 0; i < biased.matches.size() && tilted < 30; ++i) {
    if (biased.is_far[i]) continue;
    biased.matches[i].bearing_in_current =
        tilt * biased.matches[i].bearing_in_current;
    ++tilted;
  }
  Scene silenced = biased;
  tilted = 0;
  for (std::size_t i = 0; i < silenced.matches.size() && tilted < 30; ++i) {
    if (silenced.is_far[i]) continue;
    silenced.matches[i].weight = 0.0;
    ++tilted;
  }

  const ZinfEstimate e = EstimateOrDie(silenced);

  ASSERT_EQ(e.status, ZinfStatus::kOk);
  EXPECT_LT(RotationError(e, silenced), kRotationTolRad);
  EXPECT_LT(HomingError(e, silenced), kHomingTolRad);
}

TEST(ZinfEstimator, TooFewMatchesIsAStatusNotAGuess) {
  Scene scene = MakeScene(TypicalSpec(/*seed=*/16));
  scene.matches.resize(4);

  const ZinfEstimate e = EstimateOrDie(scene);

  EXPECT_EQ(e.status, ZinfStatus::kTooFewMatches);
  EXPECT_FALSE(e.has_rotation());
  EXPECT_EQ(e.reference_from_current, Eigen::Matrix3d::Identity());
}

TEST(ZinfEstimator, OnlyWrongMatchesLeaveNoFarSet) {
  SceneSpec spec = TypicalSpec(/*seed=*/17);
  spec.outlier_ratio = 1.0;
  const Scene scene = MakeScene(spec);

  const ZinfEstimate e = EstimateOrDie(scene);

  EXPECT_EQ(e.status, ZinfStatus::kNoFarSet);
  EXPECT_FALSE(e.has_rotation());
}

TEST(ZinfEstimator, FarSetAlongOneAxisHasNoSpread) {
  // Far landmarks only straight ahead and straight behind: the rotation
  // about the x axis is not observable. (By default such samples are not
  // even drawn, min_sample_separation_rad, and the result is kNoFarSet.)
  SceneSpec spec = TypicalSpec(/*seed=*/18);
  spec.near_count = 0;
  spec.outlier_ratio = 0.0;
  spec.far_count = 60;
  spec.elevation_min_rad = DegToRad(-0.3);
  spec.elevation_max_rad = DegToRad(0.3);
  spec.azimuth_min_rad = DegToRad(-0.3);
  spec.azimuth_max_rad = DegToRad(0.3);
  Scene scene = MakeScene(spec);
  for (std::size_t i = 0; i < scene.matches.size(); i += 2) {
    scene.matches[i].bearing_in_reference *= -1.0;
    scene.matches[i].bearing_in_current *= -1.0;
  }

  ZinfEstimator::Options any_sample;
  any_sample.min_sample_separation_rad = 0.0;

  const ZinfEstimate e = EstimateOrDie(scene, any_sample);

  EXPECT_EQ(e.status, ZinfStatus::kNoSpread);
  EXPECT_LT(e.far_spread_rad, ZinfEstimator::Options{}.min_far_spread_rad);
}

TEST(ZinfEstimator, RejectsANonUnitBearingNamingTheMatch) {
  Scene scene = MakeScene(TypicalSpec(/*seed=*/19));
  scene.matches[3].bearing_in_current *= 2.0;
  ZinfEstimator estimator(ZinfEstimator::Options{}, /*seed=*/1);

  const Result<ZinfEstimate> e = estimator.Estimate(scene.matches);

  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(e.error().pointer, "/matches/3/bearing_in_current");
  EXPECT_NE(e.error().message.find("norm 2"), std::string::npos);
}

TEST(ZinfEstimator, RejectsANegativeWeight) {
  Scene scene = MakeScene(TypicalSpec(/*seed=*/20));
  scene.matches[7].weight = -1.0;
  ZinfEstimator estimator(ZinfEstimator::Options{}, /*seed=*/1);

  const Result<ZinfEstimate> e = estimator.Estimate(scene.matches);

  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().pointer, "/matches/7/weight");
}

// Hard data: short baselines (0.08–0.4 m), 40 % wrong matches, 35 % far,
// 0.6° noise per bearing, any heading; one scene per seed.
SceneSpec HardSpec(uint64_t seed, int matches, double far_fraction = 0.35) {
  SceneRng rng(seed * 7919 + 13);
  SceneSpec spec;
  spec.reference_from_current = RotationFromRollPitchYaw(
      rng.Uniform(-0.08, 0.08), rng.Uniform(-0.08, 0.08),
      rng.Uniform(-kPi, kPi));
  const double baseline = rng.Uniform(0.08, 0.4);
  const double azimuth = rng.Uniform(-kPi, kPi);
  spec.current_position_in_reference =
      baseline * Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth),
                                 rng.Uniform(-0.1, 0.1));
  spec.far_count = static_cast<int>(std::lround(far_fraction * matches));
  spec.near_count = matches - spec.far_count;
  spec.outlier_ratio = 0.4;
  spec.noise_rad = DegToRad(0.6);
  spec.seed = seed;
  return spec;
}

struct HardOutcome {
  int failures = 0;      // no homing direction, or one off by over 10°
  int at_reference = 0;  // kNoTranslation, although the robot moved
};

HardOutcome EstimateHardScenes(int scenes, int matches,
                               const ZinfEstimator::Options& options) {
  HardOutcome out;
  for (int seed = 1; seed <= scenes; ++seed) {
    const Scene scene = MakeScene(HardSpec(seed, matches));
    const ZinfEstimate e = EstimateOrDie(scene, options);
    out.failures +=
        !e.has_homing_direction() || HomingError(e, scene) > DegToRad(10.0);
    out.at_reference += e.status == ZinfStatus::kNoTranslation;
  }
  return out;
}

ZinfEstimator::Options HardOptions() {
  ZinfEstimator::Options options;
  options.bearing_noise_rad = DegToRad(0.6);
  return options;
}

TEST(ZinfEstimator, ShortBaselineFlowIsAHomingDirectionNotTheReference) {
  // With 100 matches few near landmarks move by a significant 3.5 sigmas;
  // the flow of all of them still points the way (measured: 3 of 60 scenes
  // at the reference, 12 of 60 without the sign test).
  ZinfEstimator::Options options = HardOptions();
  options.min_flow_sign_sigmas = 3.0;
  const HardOutcome hard = EstimateHardScenes(60, 100, options);

  EXPECT_LE(hard.at_reference, 6);
  EXPECT_LE(hard.failures, 17);
}

TEST(ZinfEstimator, NoSingleWrongMatchCarriesTheHomingDirection) {
  // 200 matches, 80 of them wrong: without the leverage cap a wrong match
  // with a large parallax that lies near a wrong epipolar plane drags t
  // there (measured: 8 of 150 failures with the cap, 14 without).
  const HardOutcome hard = EstimateHardScenes(150, 200, HardOptions());

  EXPECT_LE(hard.failures, 10);
}

TEST(ZinfEstimator, FlowWeightingKeepsTheFarNoiseOutOfTheHomingDirection) {
  // 300 matches, half of the landmarks far: the fit takes the far set in,
  // whose m_i are noise only; weighting each match by its flow towards t
  // keeps most of that noise out (measured: 12 of 300 directions off by
  // over 10° with the weighting, 23 without).
  const auto failures = [](double ramp_sigmas) {
    ZinfEstimator::Options options = HardOptions();
    options.fit_flow_ramp_sigmas = ramp_sigmas;
    int failed = 0;
    for (int seed = 1; seed <= 300; ++seed) {
      const Scene scene = MakeScene(HardSpec(seed, 300, /*far_fraction=*/0.5));
      const ZinfEstimate e = EstimateOrDie(scene, options);
      failed += !e.has_any_homing_direction() ||
                HomingError(e, scene) > DegToRad(10.0);
    }
    return failed;
  };

  EXPECT_LE(failures(3.0), 14);
  EXPECT_GE(failures(0.0), 19);
}

TEST(ZinfEstimator, ZeroMotionOnHardDataIsAtTheReference) {
  // The sign test must not take noise and wrong matches for flow. With 40 %
  // wrong matches the count of significant near inliers alone already takes
  // 3 of these 100 scenes for motion (six wrong matches that fit one plane);
  // the sign test adds none of them.
  int moved = 0;
  for (int seed = 1; seed <= 100; ++seed) {
    SceneSpec spec = HardSpec(seed, seed % 2 == 0 ? 100 : 300);
    spec.current_position_in_reference = Eigen::Vector3d::Zero();
    ZinfEstimator::Options options = HardOptions();
    options.min_flow_sign_sigmas = 3.0;
    const ZinfEstimate e = EstimateOrDie(MakeScene(spec), options);
    moved += e.status != ZinfStatus::kNoTranslation;
  }

  EXPECT_LE(moved, 4);
}

int StrongAtHardStandstill(const ZinfEstimator::Options& options) {
  int strong = 0;
  for (int seed = 1; seed <= 200; ++seed) {
    SceneSpec spec = HardSpec(seed, seed % 2 == 0 ? 100 : 300);
    spec.current_position_in_reference = Eigen::Vector3d::Zero();
    const ZinfEstimate e = EstimateOrDie(MakeScene(spec), options);
    EXPECT_TRUE(e.has_strong_homing_direction() ||
                e.translation_weak == e.has_any_homing_direction())
        << "seed " << seed;
    strong += e.has_strong_homing_direction();
  }
  return strong;
}

TEST(ZinfEstimator, StandstillOnHardDataIsAlmostNeverAStrongDirection) {
  // The few kOk at the reference (wrong matches that share one epipolar
  // plane) come out weak. Measured: 5 kOk of these 200, 4 of them with 9–15
  // near inliers of which just 6 significant, now weak; one (seed 151) has
  // more significant ones and flow to match and stays strong.
  EXPECT_LE(StrongAtHardStandstill(HardOptions()), 1);
  ZinfEstimator::Options every_ok_strong = HardOptions();
  every_ok_strong.min_strong_flow_sign_sigmas = 0.0;
  EXPECT_GE(StrongAtHardStandstill(every_ok_strong), 4);
}

TEST(ZinfEstimator,
     ShortBaselineWithoutSignificantFlowStillGivesAWeakDirection) {
  // N = 100 on hard data: where the flow is within noise (kNoTranslation)
  // while the robot moved, the weak direction is still mostly right.
  int at_reference = 0, weak_right = 0;
  for (int seed = 1; seed <= 150; ++seed) {
    const Scene scene = MakeScene(HardSpec(seed, 100));
    const ZinfEstimate e = EstimateOrDie(scene, HardOptions());
    if (e.status != ZinfStatus::kNoTranslation) continue;
    ++at_reference;
    ASSERT_TRUE(e.has_any_homing_direction()) << "seed " << seed;
    EXPECT_TRUE(e.translation_weak) << "seed " << seed;
    EXPECT_GT(e.homing_uncertainty_rad, 0.0) << "seed " << seed;
    weak_right += HomingError(e, scene) < DegToRad(10.0);
  }
  ASSERT_GE(at_reference, 10);
  EXPECT_GE(weak_right, at_reference / 2)
      << weak_right << " of " << at_reference;
}

struct StrongCount {
  int right = 0;  // strong and within 10° of the truth
  int wrong = 0;  // strong and further off
};

StrongCount StrongDirectionsOnHardData(int scenes, int matches,
                                       const ZinfEstimator::Options& options) {
  StrongCount out;
  for (int seed = 1; seed <= scenes; ++seed) {
    const Scene scene = MakeScene(HardSpec(seed, matches));
    const ZinfEstimate e = EstimateOrDie(scene, options);
    if (!e.has_strong_homing_direction()) continue;
    const bool right = HomingError(e, scene) <= DegToRad(10.0);
    out.right += right;
    out.wrong += !right;
  }
  return out;
}

TEST(ZinfEstimator, FlowOfTheManyMakesShortBaselineDirectionsStrong) {
  // N = 100 on hard data: where few landmarks move by a significant 3.5
  // sigmas, the flow of all of them, weighed by how far each moved, still
  // tells motion from a standstill. Measured: of 200 scenes 160 strong
  // directions within 10° and 18 further off with the test at 4, 154 and 15
  // without (off, the default); the standstills stay weak.
  ZinfEstimator::Options with = HardOptions();
  with.min_strong_flow_z = 4.0;
  const StrongCount with_z = StrongDirectionsOnHardData(200, 100, with);
  const StrongCount without_z =
      StrongDirectionsOnHardData(200, 100, HardOptions());

  EXPECT_GE(with_z.right, without_z.right + 4)
      << with_z.right << " against " << without_z.right;
  EXPECT_LE(with_z.wrong, without_z.wrong + 5)
      << with_z.wrong << " against " << without_z.wrong;
  EXPECT_LE(StrongAtHardStandstill(with), 1);
}

TEST(ZinfEstimator, FewSignificantLandmarksConfirmedBySignTestAreStrong) {
  // N = 100 with 40 % wrong matches: few landmarks move by a significant 3.5
  // sigmas, but few wrong matches share an epipolar plane by chance either.
  // Four significant near inliers and a sign test of 2.5 sigmas make the
  // direction strong. Measured: of 200 scenes 163 strong within 10° and 21
  // further off with the test, 154 and 15 without (off, the default); seed
  // 5, weak without, is strong and 2.6° off with it; the standstills stay
  // weak.
  ZinfEstimator::Options with = HardOptions();
  with.min_confirmed_near_inliers = 4;
  with.min_confirming_flow_sign_sigmas = 2.5;
  const ZinfEstimator::Options without = HardOptions();
  const StrongCount on = StrongDirectionsOnHardData(200, 100, with);
  const StrongCount off = StrongDirectionsOnHardData(200, 100, without);

  EXPECT_GE(on.right, off.right + 6) << on.right << " against " << off.right;
  EXPECT_LE(on.wrong, off.wrong + 8) << on.wrong << " against " << off.wrong;
  const Scene scene = MakeScene(HardSpec(5, 100));
  EXPECT_FALSE(EstimateOrDie(scene, without).has_strong_homing_direction());
  const ZinfEstimate confirmed = EstimateOrDie(scene, with);
  ASSERT_TRUE(confirmed.has_strong_homing_direction());
  EXPECT_LT(HomingError(confirmed, scene), DegToRad(10.0));
  EXPECT_LE(StrongAtHardStandstill(with), 1);
}

TEST(ZinfEstimatorOptions, ValidateNamesFieldValueAndRule) {
  ZinfEstimator::Options noise;
  noise.bearing_noise_rad = -0.01;
  ZinfEstimator::Options gap;
  gap.max_azimuth_gap_rad = 7.0;
  ZinfEstimator::Options confidence;
  confidence.confidence = 1.0;

  const Status s1 = noise.Validate();
  const Status s2 = gap.Validate();
  const Status s3 = confidence.Validate();

  ASSERT_FALSE(s1.has_value());
  EXPECT_EQ(s1.error().pointer, "/bearing_noise_rad");
  EXPECT_EQ(s1.error().message, "bearing_noise_rad must be > 0, got -0.01");
  ASSERT_FALSE(s2.has_value());
  EXPECT_EQ(s2.error().pointer, "/max_azimuth_gap_rad");
  ASSERT_FALSE(s3.has_value());
  EXPECT_EQ(s3.error().pointer, "/confidence");
  ZinfEstimator::Options leverage;
  leverage.max_translation_leverage = 0.0;
  ZinfEstimator::Options sign;
  sign.min_flow_sign_sigmas = -1.0;
  const Status s4 = leverage.Validate();
  const Status s5 = sign.Validate();
  ASSERT_FALSE(s4.has_value());
  EXPECT_EQ(s4.error().pointer, "/max_translation_leverage");
  EXPECT_EQ(s4.error().message,
            "max_translation_leverage must be in (0, 1], got 0");
  ASSERT_FALSE(s5.has_value());
  EXPECT_EQ(s5.error().pointer, "/min_flow_sign_sigmas");
  ZinfEstimator::Options ramp;
  ramp.fit_flow_ramp_sigmas = -0.5;
  const Status s6 = ramp.Validate();
  ASSERT_FALSE(s6.has_value());
  EXPECT_EQ(s6.error().pointer, "/fit_flow_ramp_sigmas");
  EXPECT_EQ(s6.error().message, "fit_flow_ramp_sigmas must be >= 0, got -0.5");
  ZinfEstimator::Options flow_z;
  flow_z.min_strong_flow_z = -1.0;
  const Status s7 = flow_z.Validate();
  ASSERT_FALSE(s7.has_value());
  EXPECT_EQ(s7.error().pointer, "/min_strong_flow_z");
  EXPECT_TRUE(ZinfEstimator::Options{}.Validate().has_value());
}

TEST(ZinfEstimatorDeathTest, InvalidOptionsAreABug) {
  ZinfEstimator::Options bad;
  bad.min_matches = 1;

  EXPECT_DEATH(ZinfEstimator(bad, 1), "min_matches must be >= 4, got 1");
}

// The shared benchmark file, when this checkout sits next to ../shared.
std::filesystem::path SharedBenchFile() {
  return std::filesystem::path(ltnav::test::SourceDir()) / ".." / "shared" /
         "bench" / "zinf-default.txt";
}

TEST(ZinfEstimator, MeetsTheIssueTargetsOnTheSharedBenchmarkPrefix) {
  const std::filesystem::path path = SharedBenchFile();
  if (!std::filesystem::exists(path)) {
    GTEST_SKIP() << path << " not found: the shared benchmark data sits "
                 << "outside the repository; this test needs a checkout "
                 << "next to ../shared";
  }
  // The first 40 scenarios, medians against the issue's targets (0.15°,
  // 1.9°) with the slack a 40-sample median needs.
  constexpr int kScenarios = 40;
  constexpr double kRotationMedianTolDeg = 0.2;
  constexpr double kHomingMedianTolDeg = 2.5;
  std::ifstream in(path);
  std::string line;
  ZinfEstimator estimator(ZinfEstimator::Options{}, /*seed=*/1);
  std::vector<double> rotation_deg, homing_deg;
  while (static_cast<int>(rotation_deg.size()) < kScenarios &&
         std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream head(line);
    int id = 0, n = 0;
    Eigen::Matrix3d current_from_reference;
    Eigen::Vector3d homing_in_current;
    head >> id;
    for (int k = 0; k < 9; ++k) head >> current_from_reference(k / 3, k % 3);
    head >> homing_in_current.x() >> homing_in_current.y() >>
        homing_in_current.z() >> n;
    ASSERT_TRUE(head) << "scenario line " << line;
    std::vector<BearingMatch> matches(n);
    for (BearingMatch& m : matches) {
      ASSERT_TRUE(std::getline(in, line));
      double v[6];
      ASSERT_EQ(std::sscanf(line.c_str(), "%lf %lf %lf %lf %lf %lf", &v[0],
                            &v[1], &v[2], &v[3], &v[4], &v[5]),
                6);
      m.bearing_in_reference = Eigen::Vector3d(v[0], v[1], v[2]).normalized();
      m.bearing_in_current = Eigen::Vector3d(v[3], v[4], v[5]).normalized();
    }
    const Result<ZinfEstimate> e = estimator.Estimate(matches);
    ASSERT_TRUE(e.has_value()) << e.error().message;
    rotation_deg.push_back(RadToDeg(RotationDistance(
        e->reference_from_current.transpose(), current_from_reference)));
    homing_deg.push_back(
        e->has_homing_direction()
            ? RadToDeg(AngleBetween(e->reference_from_current.transpose() *
                                        e->homing_direction_in_reference,
                                    homing_in_current))
            : 180.0);
  }
  ASSERT_EQ(static_cast<int>(rotation_deg.size()), kScenarios);
  std::nth_element(rotation_deg.begin(), rotation_deg.begin() + kScenarios / 2,
                   rotation_deg.end());
  std::nth_element(homing_deg.begin(), homing_deg.begin() + kScenarios / 2,
                   homing_deg.end());

  EXPECT_LT(rotation_deg[kScenarios / 2], kRotationMedianTolDeg);
  EXPECT_LT(homing_deg[kScenarios / 2], kHomingMedianTolDeg);
}

}  // namespace
}  // namespace ltnav::engine
