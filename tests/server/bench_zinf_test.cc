#include "server/cli/bench_zinf.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "engine/geometry/rotation.h"
#include "tests/engine/zinf/synthetic_scene.h"
#include "tests/support/temp_dir.h"

namespace ltnav::server {
namespace {

using engine::testing::MakeScene;
using engine::testing::Scene;
using engine::testing::SceneSpec;

// Writes scenes in the format of ../shared/bench/README.md: R_gt maps the
// reference frame A into the current frame B; t_gt is the homing direction
// expressed in B.
// The last `standstill` scenes stay at the reference and are written with
// t_gt = 0 0 0.
void WriteBenchFile(const std::string& path, int scenarios,
                    int standstill = 0) {
  std::ofstream out(path);
  out << "# test file\n";
  for (int s = 0; s < scenarios; ++s) {
    const bool still = s >= scenarios - standstill;
    SceneSpec spec;
    spec.reference_from_current =
        engine::RotationFromRollPitchYaw(0.02, -0.03, 0.5 + s);
    spec.current_position_in_reference =
        still ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.3, 0.1 * s, 0.0);
    spec.noise_rad = engine::DegToRad(0.5);
    spec.outlier_ratio = 0.2;
    spec.seed = 100 + s;
    const Scene scene = MakeScene(spec);
    const Eigen::Matrix3d r_gt = scene.reference_from_current.transpose();
    const Eigen::Vector3d t_gt =
        still ? Eigen::Vector3d::Zero()
              : Eigen::Vector3d(r_gt * scene.homing_direction_in_reference);
    out << s;
    for (int k = 0; k < 9; ++k) out << " " << r_gt(k / 3, k % 3);
    out << " " << t_gt.x() << " " << t_gt.y() << " " << t_gt.z() << " "
        << scene.matches.size() << "\n";
    out.precision(12);
    for (std::size_t i = 0; i < scene.matches.size(); ++i) {
      const auto& m = scene.matches[i];
      out << m.bearing_in_reference.transpose() << " "
          << m.bearing_in_current.transpose() << " "
          << (scene.is_outlier[i] ? 0 : 1) << " " << (scene.is_far[i] ? 1 : 0)
          << "\n";
    }
  }
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(BenchZinf, PrintsOneJsonRowPerScenarioAndTheSummaryLast) {
  test::TempDir dir;
  const std::string path = dir.File("bench.txt");
  WriteBenchFile(path, /*scenarios=*/3);

  ::testing::internal::CaptureStdout();
  const int code = RunBenchZinf({"--input", path, "--json"});
  const std::vector<std::string> lines =
      Lines(::testing::internal::GetCapturedStdout());

  ASSERT_EQ(code, 0);
  ASSERT_EQ(lines.size(), 4u);
  for (int s = 0; s < 3; ++s) {
    const auto row = nlohmann::json::parse(lines[s]);
    EXPECT_EQ(row["scenario"], s);
    EXPECT_EQ(row["status"], "ok");
    EXPECT_LT(row["trans_err_deg"].get<double>(), 10.0);
  }
  const auto summary = nlohmann::ordered_json::parse(lines[3]);
  std::vector<std::string> keys;
  for (const auto& [key, value] : summary.items()) keys.push_back(key);
  EXPECT_EQ(keys,
            (std::vector<std::string>{
                "scenarios", "median_us", "p90_us", "rot_err_deg_median",
                "rot_err_deg_p90", "trans_err_deg_median", "trans_err_deg_p90",
                "trans_fail_rate", "trans_err_deg_p90_with_weak",
                "trans_fail_rate_with_weak", "weak_rate", "standstill"}));
  EXPECT_EQ(summary["scenarios"], 3);
  EXPECT_EQ(summary["trans_fail_rate"], 0.0);
  EXPECT_LT(summary["rot_err_deg_median"].get<double>(), 0.5);
}

TEST(BenchZinf, OracleScoresTheTrueLabelsOnTheSameScenarios) {
  test::TempDir dir;
  const std::string path = dir.File("bench.txt");
  WriteBenchFile(path, /*scenarios=*/3);

  ::testing::internal::CaptureStdout();
  const int code = RunBenchZinf({"--input", path, "--json", "--oracle"});
  const std::vector<std::string> lines =
      Lines(::testing::internal::GetCapturedStdout());

  ASSERT_EQ(code, 0);
  ASSERT_EQ(lines.size(), 4u);
  for (int s = 0; s < 3; ++s) {
    const auto row = nlohmann::json::parse(lines[s]);
    // The true labels give the limit: within a few degrees of the truth.
    EXPECT_LT(row["oracle_trans_err_deg"].get<double>(), 5.0) << lines[s];
  }
  const auto summary = nlohmann::json::parse(lines[3]);
  ASSERT_TRUE(summary.contains("oracle")) << lines[3];
  EXPECT_EQ(summary["oracle"]["trans_fail_rate"], 0.0);
  EXPECT_LT(summary["oracle"]["rot_err_deg_median"].get<double>(), 0.5);
  // The ratio is ours over the oracle's, measured here.
  EXPECT_NEAR(summary["ratio_rot_err_median"].get<double>(),
              summary["rot_err_deg_median"].get<double>() /
                  summary["oracle"]["rot_err_deg_median"].get<double>(),
              1e-12);
}

TEST(BenchZinf, StandstillScenesAreScoredApartAndNeverStrong) {
  test::TempDir dir;
  const std::string path = dir.File("bench.txt");
  WriteBenchFile(path, /*scenarios=*/4, /*standstill=*/2);

  ::testing::internal::CaptureStdout();
  const int code = RunBenchZinf({"--input", path, "--json", "--oracle"});
  const std::vector<std::string> lines =
      Lines(::testing::internal::GetCapturedStdout());

  ASSERT_EQ(code, 0);
  ASSERT_EQ(lines.size(), 5u);
  for (int s = 0; s < 4; ++s) {
    const auto row = nlohmann::json::parse(lines[s]);
    EXPECT_EQ(row["standstill"], s >= 2) << lines[s];
    if (s >= 2) {
      EXPECT_EQ(row["status"], "no_translation") << lines[s];
      EXPECT_TRUE(row["oracle_trans_err_deg"].is_null()) << lines[s];
    }
  }
  const auto summary = nlohmann::json::parse(lines[4]);
  EXPECT_EQ(summary["scenarios"], 4);
  EXPECT_EQ(summary["standstill"]["scenarios"], 2);
  EXPECT_EQ(summary["standstill"]["strong"], 0);
  // The two moving scenes alone make the rates: both right.
  EXPECT_EQ(summary["trans_fail_rate"], 0.0);
  EXPECT_EQ(summary["trans_fail_rate_with_weak"], 0.0);
  EXPECT_EQ(summary["oracle"]["trans_fail_rate"], 0.0);
}

TEST(BenchZinf, MissingInputIsAUsageError) {
  ::testing::internal::CaptureStderr();
  const int code = RunBenchZinf({});
  const std::string err = ::testing::internal::GetCapturedStderr();

  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("--input is required"), std::string::npos);
}

TEST(BenchZinf, NegativeFlowThresholdIsAUsageErrorNamingTheFlag) {
  test::TempDir dir;
  const std::string path = dir.File("bench.txt");
  WriteBenchFile(path, /*scenarios=*/1);

  ::testing::internal::CaptureStderr();
  const int code = RunBenchZinf({"--input", path, "--min-strong-flow-z", "-1"});
  const std::string err = ::testing::internal::GetCapturedStderr();

  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("--min-strong-flow-z"), std::string::npos) << err;
}

TEST(BenchZinf, TruncatedFileNamesTheLine) {
  test::TempDir dir;
  const std::string path = dir.File("short.txt");
  std::ofstream(path) << "# header\n0 1 0 0 0 1 0 0 0 1 1 0 0 5\n"
                      << "1 0 0 1 0 0 1 1\n";

  ::testing::internal::CaptureStderr();
  const int code = RunBenchZinf({"--input", path});
  const std::string err = ::testing::internal::GetCapturedStderr();

  EXPECT_EQ(code, 1);
  EXPECT_NE(err.find("ends after 1 of 5 points"), std::string::npos) << err;
}

}  // namespace
}  // namespace ltnav::server
