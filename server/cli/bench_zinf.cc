#include "server/cli/bench_zinf.h"

#include <time.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "engine/common/angles.h"
#include "engine/common/result.h"
#include "engine/geometry/bearing.h"
#include "engine/geometry/rotation.h"
#include "engine/zinf/zinf_estimator.h"
#include "server/cli/flags.h"

namespace ltnav::server {
namespace {

using engine::BearingMatch;
using engine::ZinfEstimate;
using engine::ZinfEstimator;

// A translation error above this, or no homing direction, is a failure.
constexpr double kTranslationFailDeg = 10.0;
// Scenarios without an estimate enter the error statistics at the worst
// possible error instead of being dropped (dropping them would flatter).
constexpr double kNoEstimateErrorDeg = 180.0;

struct Scenario {
  int id = 0;
  Eigen::Matrix3d current_from_reference;  // R_gt: X_B = R_gt X_A + t
  Eigen::Vector3d homing_in_current;       // t_gt, in B, from B towards A
  // t_gt written as 0 0 0: B is at A (no translation). Scored apart: a
  // strong homing direction there is wrong whatever it points at.
  bool standstill = false;
  std::vector<BearingMatch> matches;
  // Ground truth labels, per match: for scoring and for the oracle only,
  // never passed to the estimator.
  std::vector<char> is_inlier;
  std::vector<char> is_far;
};

engine::Result<std::vector<Scenario>> ReadScenarios(const std::string& path) {
  std::ifstream in(path);
  if (!in) return engine::NotFound("cannot read " + path);
  std::vector<Scenario> scenarios;
  std::string line;
  int line_number = 0;
  const auto malformed = [&](const std::string& what) {
    return engine::InvalidArgument(path + ":" + std::to_string(line_number) +
                                   ": " + what);
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream head(line);
    Scenario s;
    int n = 0;
    head >> s.id;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) head >> s.current_from_reference(r, c);
    }
    head >> s.homing_in_current.x() >> s.homing_in_current.y() >>
        s.homing_in_current.z() >> n;
    if (!head || n < 0) {
      return malformed("expected 'id R(9) t(3) N'");
    }
    s.standstill = s.homing_in_current.isZero(0.0);
    s.matches.reserve(n);
    s.is_inlier.reserve(n);
    s.is_far.reserve(n);
    for (int k = 0; k < n; ++k) {
      if (!std::getline(in, line)) {
        return malformed("scenario " + std::to_string(s.id) + " ends after " +
                         std::to_string(k) + " of " + std::to_string(n) +
                         " points");
      }
      ++line_number;
      double v[6];
      int is_inlier = 0, is_far = 0;
      // Parsed with sscanf: the file holds 1.8 M numbers.
      if (std::sscanf(line.c_str(), "%lf %lf %lf %lf %lf %lf %d %d", &v[0],
                      &v[1], &v[2], &v[3], &v[4], &v[5], &is_inlier,
                      &is_far) != 8) {
        return malformed("expected 'lx ly lz l'x l'y l'z is_inlier is_far'");
      }
      // The labels are ground truth for scoring only: never passed on.
      BearingMatch m;
      m.bearing_in_reference = Eigen::Vector3d(v[0], v[1], v[2]).normalized();
      m.bearing_in_current = Eigen::Vector3d(v[3], v[4], v[5]).normalized();
      s.matches.push_back(m);
      s.is_inlier.push_back(is_inlier != 0 ? 1 : 0);
      s.is_far.push_back(is_far != 0 ? 1 : 0);
    }
    scenarios.push_back(std::move(s));
  }
  return scenarios;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Nearest-rank percentile.
double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * v.size()));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

nlohmann::ordered_json NumberOrNull(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v)
                          : nlohmann::ordered_json(nullptr);
}

// What one method made of one scenario.
struct Outcome {
  bool has_rotation = false;
  bool has_homing = false;       // a direction to act on (strong)
  bool has_weak_homing = false;  // a weak one instead
  Eigen::Matrix3d reference_from_current = Eigen::Matrix3d::Identity();
  Eigen::Vector3d homing_in_reference = Eigen::Vector3d::Zero();
};

// The accuracy limit: least squares on the TRUE labels, which no estimator
// has. The rotation is the Kabsch fit on the true far inliers; the homing
// direction the smallest eigenvector of M = Σ m_i m_iᵀ (m_i = R l'_i × l_i)
// over the true near inliers, signed by Σ (R l'_i − l_i)·t > 0.
Outcome Oracle(const Scenario& s) {
  Outcome out;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  int far = 0;
  for (std::size_t i = 0; i < s.matches.size(); ++i) {
    if (!s.is_inlier[i] || !s.is_far[i]) continue;
    h += s.matches[i].bearing_in_reference *
         s.matches[i].bearing_in_current.transpose();
    ++far;
  }
  if (far < 2) return out;
  out.has_rotation = true;
  out.reference_from_current = engine::RotationFromCrossCovariance(h);
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  int near = 0;
  for (std::size_t i = 0; i < s.matches.size(); ++i) {
    if (!s.is_inlier[i] || s.is_far[i]) continue;
    const Eigen::Vector3d d =
        out.reference_from_current * s.matches[i].bearing_in_current;
    const Eigen::Vector3d moment = d.cross(s.matches[i].bearing_in_reference);
    m += moment * moment.transpose();
    ++near;
  }
  if (near < 2) return out;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(m);
  Eigen::Vector3d t = eigen.eigenvectors().col(0).normalized();
  double sign = 0.0;
  for (std::size_t i = 0; i < s.matches.size(); ++i) {
    if (!s.is_inlier[i] || s.is_far[i]) continue;
    const Eigen::Vector3d d =
        out.reference_from_current * s.matches[i].bearing_in_current;
    sign += (d - s.matches[i].bearing_in_reference).dot(t);
  }
  out.has_homing = true;
  out.homing_in_reference = sign < 0.0 ? -t : t;
  return out;
}

// Errors of a method over the scenarios, and their summary. Moving
// scenarios enter the error statistics twice: with the strong directions
// only (a weak one counts as none), and with every direction reported.
// Standstill scenarios only count what was reported there.
struct Scores {
  std::vector<double> rotation_errors_deg;
  std::vector<double> translation_errors_deg;      // strong only
  std::vector<double> any_translation_errors_deg;  // strong or weak
  int failures = 0;
  int any_failures = 0;
  int weak = 0;  // moving scenarios with a weak direction
  int standstill = 0;
  int standstill_strong = 0;
  int standstill_weak = 0;

  // Returns the rotation error and the error of the direction reported
  // (strong or weak; kNoEstimateErrorDeg without one) of this scenario.
  std::pair<double, double> Add(const Scenario& s, const Outcome& o) {
    double rotation_error_deg = kNoEstimateErrorDeg;
    double translation_error_deg = kNoEstimateErrorDeg;
    if (o.has_rotation) {
      rotation_error_deg = engine::RadToDeg(engine::RotationDistance(
          o.reference_from_current.transpose(), s.current_from_reference));
    }
    if (s.standstill) {
      ++standstill;
      standstill_strong += o.has_homing;
      standstill_weak += o.has_weak_homing;
      rotation_errors_deg.push_back(rotation_error_deg);
      return {rotation_error_deg, std::nan("")};
    }
    if (o.has_homing || o.has_weak_homing) {
      const Eigen::Vector3d homing_in_current =
          o.reference_from_current.transpose() * o.homing_in_reference;
      translation_error_deg = engine::RadToDeg(
          engine::AngleBetween(homing_in_current, s.homing_in_current));
    }
    const bool wrong = translation_error_deg > kTranslationFailDeg;
    failures += !o.has_homing || wrong;
    any_failures += wrong;
    weak += o.has_weak_homing;
    rotation_errors_deg.push_back(rotation_error_deg);
    translation_errors_deg.push_back(o.has_homing ? translation_error_deg
                                                  : kNoEstimateErrorDeg);
    any_translation_errors_deg.push_back(translation_error_deg);
    return {rotation_error_deg, translation_error_deg};
  }

  double Rate(int count) const {
    return translation_errors_deg.empty()
               ? std::nan("")
               : static_cast<double>(count) / translation_errors_deg.size();
  }
  double fail_rate() const { return Rate(failures); }
  double any_fail_rate() const { return Rate(any_failures); }

  void Summarise(nlohmann::ordered_json& out) const {
    out["rot_err_deg_median"] = NumberOrNull(Median(rotation_errors_deg));
    out["rot_err_deg_p90"] = NumberOrNull(Percentile(rotation_errors_deg, 0.9));
    out["trans_err_deg_median"] = NumberOrNull(Median(translation_errors_deg));
    out["trans_err_deg_p90"] =
        NumberOrNull(Percentile(translation_errors_deg, 0.9));
    out["trans_fail_rate"] = NumberOrNull(fail_rate());
    out["trans_err_deg_p90_with_weak"] =
        NumberOrNull(Percentile(any_translation_errors_deg, 0.9));
    out["trans_fail_rate_with_weak"] = NumberOrNull(any_fail_rate());
    out["weak_rate"] = NumberOrNull(Rate(weak));
    out["standstill"] = {{"scenarios", standstill},
                         {"strong", standstill_strong},
                         {"weak", standstill_weak}};
  }
};

// Microseconds on this thread's CPU clock: what one estimate costs a core,
// whatever else runs on the machine (the wall clock counts the waits too).
double ThreadCpuMicros() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e6 +
         static_cast<double>(t.tv_nsec) * 1e-3;
}

double Ratio(double a, double b) { return b > 0.0 ? a / b : std::nan(""); }

}  // namespace

std::string BenchZinfUsage() {
  return "usage: ltnav bench zinf --input FILE [--json] [--oracle] [--seed S]\n"
         "                        [--bearing-noise-deg D] [--clock "
         "wall|cpu]\n"
         "                        [--min-strong-flow-z Z]\n\n"
         "Runs the Z-infinity estimator once per scenario of a bearing\n"
         "benchmark file (format: \"Benchmark input\" in server/README.md)\n"
         "with the data in memory, one thread, and prints one row per\n"
         "scenario and, last, a JSON summary line. A scenario whose t_gt is\n"
         "0 0 0 is a standstill: scored apart (\"standstill\": how many got a\n"
         "strong or a weak direction). Translation failures (no direction or\n"
         "> 10 deg) are counted for the strong directions only\n"
         "(trans_fail_rate) and for every direction reported, weak ones too\n"
         "(*_with_weak).\n\n"
         "  --input FILE            benchmark file (required)\n"
         "  --json                  rows as JSON objects, one per line, then "
         "the\n"
         "                          summary: stdout holds JSON lines only\n"
         "  --oracle                also score least squares on the file's "
         "TRUE\n"
         "                          far/near labels (the accuracy limit no\n"
         "                          estimator reaches) on the same scenarios:\n"
         "                          the summary gains \"oracle\" and the "
         "ratios\n"
         "                          of ours to it\n"
         "  --seed S                estimator seed (default 1)\n"
         "  --bearing-noise-deg D   the estimator's bearing noise figure\n"
         "                          (default: the estimator's, 0.5)\n"
         "  --min-strong-flow-z Z   the estimator's flow test for strong\n"
         "                          short-baseline directions (default: the\n"
         "                          estimator's, 0: off; "
         "engine/zinf/README.md)\n"
         "  --clock wall|cpu        time each estimate with the wall clock\n"
         "                          (default) or this thread's CPU clock (its\n"
         "                          cost to one core, whatever else runs)\n";
}

int RunBenchZinf(const std::vector<std::string>& args) {
  std::string input;
  bool json = false;
  bool oracle = false;
  bool cpu_clock = false;
  uint64_t seed = 1;
  ZinfEstimator::Options options;
  double bearing_noise_deg = 0.0;   // not given: the estimator's default
  double min_strong_flow_z = -1.0;  // not given: the estimator's default
  Flags flags("ltnav bench zinf", BenchZinfUsage());
  flags.Text("--input", input).Required();
  flags.Switch("--json", json);
  flags.Switch("--oracle", oracle);
  flags.Choice<bool>("--clock", cpu_clock, {{"wall", false}, {"cpu", true}});
  flags.Integer("--seed", seed, 0, std::numeric_limits<int64_t>::max());
  flags.Number("--bearing-noise-deg", bearing_noise_deg, 0.0, 90.0,
               /*above=*/true);
  flags.Number("--min-strong-flow-z", min_strong_flow_z, 0.0, 1000.0);
  if (const std::optional<int> code = flags.Parse(args)) return *code;
  if (min_strong_flow_z >= 0.0) options.min_strong_flow_z = min_strong_flow_z;
  if (bearing_noise_deg > 0.0)
    options.bearing_noise_rad = engine::DegToRad(bearing_noise_deg);
  if (engine::Status valid = options.Validate(); !valid) {
    return flags.Fail(valid.error().message);
  }
  engine::Result<std::vector<Scenario>> scenarios = ReadScenarios(input);
  if (!scenarios) {
    // A file that is not there is bad usage; one that is malformed, a failure.
    if (scenarios.error().code == engine::ErrorCode::kNotFound) {
      return flags.Fail("--input: " + scenarios.error().message);
    }
    std::cerr << "ltnav bench zinf: --input: " << scenarios.error().message
              << "\n";
    return 1;
  }

  ZinfEstimator estimator(options, seed);
  std::vector<double> times_us;
  Scores ours, limit;
  for (const Scenario& s : *scenarios) {
    const double cpu_start = cpu_clock ? ThreadCpuMicros() : 0.0;
    const auto start = std::chrono::steady_clock::now();
    const engine::Result<ZinfEstimate> estimate = estimator.Estimate(s.matches);
    const auto stop = std::chrono::steady_clock::now();
    const double time_us =
        cpu_clock
            ? ThreadCpuMicros() - cpu_start
            : std::chrono::duration<double, std::micro>(stop - start).count();
    if (!estimate) {
      std::cerr << "ltnav bench zinf: scenario " << s.id << ": "
                << estimate.error().message << "\n";
      return 1;
    }
    Outcome outcome;
    outcome.has_rotation = estimate->has_rotation();
    outcome.has_homing = estimate->has_strong_homing_direction();
    outcome.has_weak_homing =
        estimate->has_any_homing_direction() && estimate->translation_weak;
    outcome.reference_from_current = estimate->reference_from_current;
    outcome.homing_in_reference = estimate->homing_direction_in_reference;
    const auto [rotation_error_deg, translation_error_deg] =
        ours.Add(s, outcome);
    times_us.push_back(time_us);
    double oracle_translation_deg = std::nan("");
    // At a standstill the limit has nothing to measure.
    if (oracle && !s.standstill) {
      oracle_translation_deg = limit.Add(s, Oracle(s)).second;
    }

    const std::string status(engine::ZinfStatusName(estimate->status));
    if (json) {
      nlohmann::ordered_json row = {
          {"scenario", s.id},
          {"time_us", time_us},
          {"status", status},
          {"rot_err_deg", estimate->has_rotation()
                              ? NumberOrNull(rotation_error_deg)
                              : nlohmann::ordered_json(nullptr)},
          {"trans_err_deg", estimate->has_any_homing_direction()
                                ? NumberOrNull(translation_error_deg)
                                : nlohmann::ordered_json(nullptr)},
          {"translation_weak", estimate->translation_weak},
          {"homing_uncertainty_deg",
           engine::RadToDeg(estimate->homing_uncertainty_rad)},
          {"standstill", s.standstill},
          {"far_inliers", estimate->far_inliers.size()},
          {"near_inliers", estimate->near_inliers.size()},
          {"rotation_iterations", estimate->rotation_iterations},
          {"translation_iterations", estimate->translation_iterations},
      };
      if (oracle)
        row["oracle_trans_err_deg"] = NumberOrNull(oracle_translation_deg);
      std::cout << row.dump() << "\n";
    } else {
      char buffer[200];
      std::snprintf(buffer, sizeof buffer,
                    "scenario %4d  %8.1f us  rot %7.3f deg  trans %7.3f deg  "
                    "far %3zu  near %3zu  %s%s%s",
                    s.id, time_us, rotation_error_deg, translation_error_deg,
                    estimate->far_inliers.size(), estimate->near_inliers.size(),
                    status.c_str(), estimate->translation_weak ? " weak" : "",
                    s.standstill ? " (standstill)" : "");
      std::cout << buffer;
      if (oracle) {
        std::snprintf(buffer, sizeof buffer, "  (oracle trans %7.3f deg)",
                      oracle_translation_deg);
        std::cout << buffer;
      }
      std::cout << "\n";
    }
  }

  nlohmann::ordered_json summary = {
      {"scenarios", scenarios->size()},
      {"median_us", NumberOrNull(Median(times_us))},
      {"p90_us", NumberOrNull(Percentile(times_us, 0.9))},
  };
  ours.Summarise(summary);
  if (oracle) {
    nlohmann::ordered_json o;
    limit.Summarise(o);
    summary["oracle"] = o;
    // Ours over the limit's, the same scenarios in the same run.
    summary["ratio_trans_fail_rate"] =
        NumberOrNull(Ratio(ours.fail_rate(), limit.fail_rate()));
    summary["ratio_trans_fail_rate_with_weak"] =
        NumberOrNull(Ratio(ours.any_fail_rate(), limit.fail_rate()));
    summary["ratio_rot_err_median"] = NumberOrNull(Ratio(
        Median(ours.rotation_errors_deg), Median(limit.rotation_errors_deg)));
    summary["ratio_trans_err_p90"] =
        NumberOrNull(Ratio(Percentile(ours.translation_errors_deg, 0.9),
                           Percentile(limit.translation_errors_deg, 0.9)));
  }
  std::cout << summary.dump() << "\n";
  return 0;
}

}  // namespace ltnav::server
