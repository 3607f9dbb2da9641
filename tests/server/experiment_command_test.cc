#include "server/cli/experiment_command.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "drivers/sim/experiment.h"
#include "engine/ltmap/lt_map_value.h"
#include "tests/drivers/sim/test_world.h"
#include "tests/support/temp_dir.h"

namespace ltnav::server {
namespace {

struct Output {
  int code = 0;
  std::string out;
  std::string err;
};

Output RunCaptured(const std::vector<std::string>& args) {
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  Output o;
  o.code = RunExperiment(args);
  o.out = ::testing::internal::GetCapturedStdout();
  o.err = ::testing::internal::GetCapturedStderr();
  return o;
}

std::string LastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::string last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last;
}

// The small simulator test world (a 5.5 m L in a 6 x 4 m room) as a file.
class ExperimentCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    world_ = dir_.File("test-room.json");
    std::ofstream(world_) << drivers::sim::TestWorldJson();
  }
  test::TempDir dir_;
  std::string world_;
};

TEST_F(ExperimentCommandTest, BadFlagsExitTwoNamingFlagValueAndRule) {
  struct Case {
    std::vector<std::string> args;
    std::vector<std::string> message_parts;
  };
  const std::vector<Case> cases = {
      {{}, {"--world is required"}},
      {{"--world"}, {"--world needs a value"}},
      {{"--world", world_, "--trims", "0,x"},
       {"--trims", "'0,x'", "comma-separated list of integers"}},
      {{"--world", world_, "--trims", "0,"}, {"--trims", "'0,'"}},
      {{"--world", world_, "--trims", "99"}, {"--trims", "'99'", "[-64, 64]"}},
      {{"--world", world_, "--direction", "sideways"},
       {"--direction", "'sideways'", "forward or reverse"}},
      {{"--world", world_, "--seeds", "0"},
       {"--seeds", "'0'", "integer in [1, 1000]"}},
      {{"--world", world_, "--seeds", "2x"}, {"--seeds", "'2x'"}},
      {{"--world", world_, "--plot", "out.jpg"},
       {"--plot", "'out.jpg'", ".png"}},
      {{"--world", world_, "--frobnicate", "1"},
       {"unknown flag '--frobnicate'"}},
      {{"--world=" + world_, "--seeds=x"},
       {"--seeds", "'x'", "integer in [1, 1000]"}},
      {{"--world", world_, "--seed-base", "-1"},
       {"--seed-base", "'-1'", "integer in [0,"}},
      {{"--world", world_, "--camera", "fisheye"},
       {"--camera", "'fisheye'", "bearing or render"}},
      {{"--world", world_, "--start-offset-m", "-0.1"},
       {"--start-offset-m", "'-0.1'", "number in [0, 10]"}},
      {{"--world", world_, "--start-yaw-deg", "x"},
       {"--start-yaw-deg", "'x'", "number in [0, 180]"}},
      {{"--world", world_, "--change", "wild"},
       {"--change", "'wild'", "none, mild or strong"}},
      {{"--world", world_, "--without", "tilt,gravity"},
       {"--without", "'tilt,gravity'", "latency"}},
      {{"--world", world_, "--stall-timeout-s", "0"},
       {"--stall-timeout-s", "'0'", "number in (0, 60]"}},
      {{"--world", world_, "--stall-retries", "-1"},
       {"--stall-retries", "'-1'", "integer in [0, 10]"}},
      {{"--world", world_, "--stall-yield-s", "-1"},
       {"--stall-yield-s", "'-1'", "number in [0, 60]"}},
      {{"--world", world_, "--budget-pct", "40", "--homing-value-floor", "-1"},
       {"--homing-value-floor", "'-1'", "number in [0, 1000]"}},
      {{"--world", world_, "--budget-pct", "40", "--branch-floor", "2.5"},
       {"--branch-floor", "'2.5'", "integer in [0, 100000]"}},
      {{"--world", world_, "--branch-floor", "60"},
       {"--branch-floor", "--budget-pct with --prune value only"}},
      {{"--world", world_, "--budget-pct", "40", "--prune", "levels",
        "--homing-value-floor", "4"},
       {"--homing-value-floor", "--prune value only"}},
      {{"--world", world_, "--budget-pct", "40", "--floor-share", "1.5"},
       {"--floor-share", "'1.5'", "number in [0, 1]"}},
      {{"--world", world_, "--trims", "0", "--floor-share", "0.5"},
       {"--floor-share", "--budget-pct with --prune value only"}},
      {{"--world", world_, "--budget-pct", "40", "--max-level-cuts", "x"},
       {"--max-level-cuts", "'x'", "integer in [0, 64]"}},
      {{"--world", world_, "--trims", "0", "--max-level-cuts", "1"},
       {"--max-level-cuts", "--budget-pct with --prune value only"}},
      {{"--world", "no-such-world"}, {"--world", "no-such-world"}},
  };
  for (const Case& c : cases) {
    const Output o = RunCaptured(c.args);

    EXPECT_EQ(o.code, 2) << o.err;
    for (const std::string& part : c.message_parts)
      EXPECT_NE(o.err.find(part), std::string::npos)
          << "'" << part << "' not in: " << o.err;
  }
}

TEST_F(ExperimentCommandTest, HelpExitsZero) {
  const Output o = RunCaptured({"--help"});

  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("usage: ltnav experiment"), std::string::npos);
}

TEST_F(ExperimentCommandTest, JsonAloneOnStdoutHoldsTheTable) {
  const Output o =
      RunCaptured({"--world", world_, "--trims", "0,-1", "--json"});

  ASSERT_EQ(o.code, 0) << o.err;
  // The text table goes to stderr; stdout is the JSON object and nothing else.
  EXPECT_NE(o.err.find("height (trim)"), std::string::npos);
  EXPECT_EQ(o.out.find("height (trim)"), std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(o.out, nullptr,
                                                 /*allow_exceptions=*/false);
  ASSERT_TRUE(j.is_object()) << o.out;
  EXPECT_EQ(j["world"], "test-room");
  EXPECT_EQ(j["direction"], "forward");
  ASSERT_TRUE(j["rows"].is_array());
  ASSERT_EQ(j["rows"].size(), 2u);
  for (const char* key :
       {"trim", "height", "viewframes", "landmarks", "memory_pct",
        "viewframe_error_m", "path_error_m", "success_rate", "teach_drift_deg",
        "teach_end_drift_deg", "viewframes_per_m", "repeat_time_ratio",
        "collisions", "teach_collisions", "blocked", "time_limit"}) {
    EXPECT_TRUE(j["rows"][0].contains(key)) << key;
    EXPECT_TRUE(j["rows"][1].contains(key)) << key;
  }
  const nlohmann::json& full = j["rows"][0];
  EXPECT_EQ(full["trim"], 0);
  EXPECT_EQ(full["memory_pct"], 100);
  EXPECT_EQ(full["success_rate"], 1.0);
  EXPECT_LT(full["path_error_m"].get<double>(), 0.3);
  EXPECT_EQ(j["rows"][1]["trim"], 1);
  // Each run says how it ended: the goal reached here.
  ASSERT_EQ(full["seed_runs"].size(), 1u);
  EXPECT_EQ(full["seed_runs"][0]["outcome"], "goal_reached");
  EXPECT_EQ(full["time_limit"], 0);
  EXPECT_EQ(j["stall_timeout_s"], 1.0);
  EXPECT_EQ(j["stall_retries"], 1);
  EXPECT_EQ(j["stall_yield_s"], 4.0);
  EXPECT_EQ(j["stall_slide_m"], 0.05);
  EXPECT_EQ(j["people_patience_s"], 4.0);
  // Nothing held this repeat up.
  EXPECT_EQ(full["seed_runs"][0]["stall_yields"], 0);
  EXPECT_EQ(full["seed_runs"][0]["stall_back_offs"], 0);
  // Faster than real time by the CPU time it used: the wall clock of a
  // loaded machine also counts other processes (0.98x by the wall under
  // ASan with six builds beside it).
  EXPECT_GT(j["cpu_speedup"].get<double>(), 1.0) << j.dump();
  EXPECT_GT(j["speedup"].get<double>(), 0.0);
}

TEST_F(ExperimentCommandTest, PrintsTheHonestColumnsAndTheSeedsUsed) {
  const Output o = RunCaptured({"--world", world_, "--trims", "0", "--seeds",
                                "2", "--seed-base", "41", "--json"});

  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.err.find("2 seeds 41..42"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("goal error [m]"), std::string::npos);
  EXPECT_NE(o.err.find("progress [%]"), std::string::npos);
  EXPECT_NE(o.err.find("lost frames"), std::string::npos);
  EXPECT_NE(o.err.find("(0.25 m)"), std::string::npos);
  EXPECT_NE(o.err.find("start offset 0.30 m, yaw ±15°"), std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(LastLine(o.out));
  EXPECT_EQ(j["seed_base"], 41);
  EXPECT_EQ(j["change"], "none");
  EXPECT_EQ(j["camera"], "bearing");
  const nlohmann::json& row = j["rows"][0];
  for (const char* key : {"goal_error_m", "success_rate_25cm", "progress",
                          "lost_frames", "viewframe_error_runs"}) {
    EXPECT_TRUE(row.contains(key)) << key;
  }
  EXPECT_LE(row["success_rate_25cm"].get<double>(),
            row["success_rate"].get<double>());
  EXPECT_GT(row["progress"].get<double>(), 0.5);
  // The seed base changes the runs: 1..2 is not 41..42.
  const Output base1 = RunCaptured(
      {"--world", world_, "--trims", "0", "--seeds", "2", "--json"});
  ASSERT_EQ(base1.code, 0) << base1.err;
  EXPECT_NE(
      nlohmann::json::parse(LastLine(base1.out))["rows"][0]["path_error_m"],
      row["path_error_m"]);
}

TEST_F(ExperimentCommandTest, NegativeAndPositiveTrimsMeanLevelsCut) {
  const Output negative = RunCaptured(
      {"--world", world_, "--trims", "-1", "--direction", "reverse", "--json"});
  const Output positive = RunCaptured(
      {"--world", world_, "--trims", "1", "--direction", "reverse", "--json"});

  ASSERT_EQ(negative.code, 0) << negative.err;
  ASSERT_EQ(positive.code, 0) << positive.err;
  const nlohmann::json a = nlohmann::json::parse(LastLine(negative.out));
  const nlohmann::json b = nlohmann::json::parse(LastLine(positive.out));
  EXPECT_EQ(a["direction"], "reverse");
  EXPECT_EQ(a["rows"][0]["trim"], 1);
  EXPECT_EQ(b["rows"][0]["trim"], 1);
  EXPECT_EQ(a["rows"][0]["landmarks"], b["rows"][0]["landmarks"]);
  EXPECT_EQ(a["rows"][0]["path_error_m"], b["rows"][0]["path_error_m"]);
}

// --predict-only teaches and cuts as a run does, says what the prediction
// says of each map (the same as the full run's) and what the teach was (its
// drift, viewframes per metre), and repeats nothing.
TEST_F(ExperimentCommandTest, PredictOnlyGivesTheRunsPredictionWithoutRepeats) {
  const Output full = RunCaptured(
      {"--world", world_, "--budget-pct", "100,40", "--seeds", "2", "--json"});
  const Output predicted =
      RunCaptured({"--world", world_, "--budget-pct", "100,40", "--seeds", "2",
                   "--predict-only", "--json"});

  ASSERT_EQ(full.code, 0) << full.err;
  ASSERT_EQ(predicted.code, 0) << predicted.err;
  const nlohmann::json f = nlohmann::json::parse(LastLine(full.out));
  const nlohmann::json p = nlohmann::json::parse(LastLine(predicted.out));
  EXPECT_FALSE(f["predict_only"].get<bool>());
  EXPECT_TRUE(p["predict_only"].get<bool>());
  ASSERT_EQ(p["rows"].size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const nlohmann::json& pr = p["rows"][i];
    const nlohmann::json& fr = f["rows"][i];
    EXPECT_TRUE(pr["success_rate"].is_null());
    EXPECT_TRUE(pr["success_rate_25cm"].is_null());
    EXPECT_FALSE(fr["success_rate"].is_null());
    EXPECT_EQ(pr["predicted_success"], fr["predicted_success"]) << i;
    EXPECT_EQ(pr["memory_pct"], fr["memory_pct"]) << i;
    // What the teach was is reported without repeats too.
    EXPECT_EQ(pr["teach_drift_deg"], fr["teach_drift_deg"]) << i;
    EXPECT_GT(pr["teach_drift_deg"].get<double>(), 0.0) << i;
    EXPECT_EQ(pr["viewframes_per_m"], fr["viewframes_per_m"]) << i;
    EXPECT_EQ(pr["repeat_sim_time_s"], 0) << i;
    EXPECT_GT(fr["repeat_sim_time_s"].get<double>(), 1.0) << i;
    // One entry per seed, with the prediction per viewframe.
    ASSERT_EQ(pr["seed_runs"].size(), 2u);
    ASSERT_EQ(fr["seed_runs"].size(), 2u);
    for (const nlohmann::json& run : fr["seed_runs"]) {
      EXPECT_EQ(run["effective_landmarks"].size(),
                run["viewframes"].get<std::size_t>());
      EXPECT_EQ(run["branch_unseen"].size(),
                run["viewframes"].get<std::size_t>());
      EXPECT_EQ(run["effective_measured"].size(),
                run["viewframes"].get<std::size_t>());
      // Every leg driven, in travel order: a run that arrived took each
      // target it drove to as reached, the goal (the last) included.
      const nlohmann::json& legs = run["legs"];
      ASSERT_FALSE(legs.empty());
      EXPECT_EQ(legs[0]["viewframe"], 0);
      if (run["goal_reached"].get<bool>()) {
        EXPECT_EQ(legs.back()["viewframe"].get<int>() + 1,
                  run["viewframes"].get<int>());
        for (const nlohmann::json& leg : legs) {
          EXPECT_TRUE(leg["reached"].get<bool>()) << leg;
          EXPECT_GT(leg["frames"].get<int>(), 0) << leg;
        }
        EXPECT_LE(legs.back()["error_m"].get<double>(), 0.5);
      }
    }
    for (const nlohmann::json& run : pr["seed_runs"])
      EXPECT_TRUE(run["legs"].empty());
    EXPECT_EQ(pr["seed_runs"][0]["effective_landmarks"],
              fr["seed_runs"][0]["effective_landmarks"]);
  }
  EXPECT_EQ(predicted.err.find("% goal "), std::string::npos) << predicted.err;
}

TEST_F(ExperimentCommandTest, ValueFloorsReachThePrunerAndTheJson) {
  const std::vector<std::string> base = {
      "--world", world_, "--budget-pct",   "40",
      "--seeds", "1",    "--predict-only", "--json"};
  const Output plain = RunCaptured(base);
  ASSERT_EQ(plain.code, 0) << plain.err;
  const nlohmann::json p = nlohmann::json::parse(LastLine(plain.out));
  // A branch floor at the median of what the viewframes keep without it:
  // the pruner must then spare the landmarks of the thinner half, so what
  // goes is chosen differently. (A floor above every viewframe adds the
  // same loss to every landmark and changes nothing; at 25 % this small
  // room's map is first merged to fewer viewframes, after which the floors
  // choose nothing either.)
  std::vector<int64_t> kept = p["rows"][0]["seed_runs"][0]["branch_landmarks"]
                                  .get<std::vector<int64_t>>();
  ASSERT_FALSE(kept.empty());
  std::nth_element(kept.begin(), kept.begin() + kept.size() / 2, kept.end());
  const int64_t median = kept[kept.size() / 2];
  std::vector<std::string> floored = base;
  for (const std::string& a :
       {std::string("--branch-floor"), std::to_string(median),
        std::string("--homing-value-floor"), std::string("1000"),
        std::string("--floor-share"), std::string("0.5")})
    floored.push_back(a);
  const Output held = RunCaptured(floored);
  ASSERT_EQ(held.code, 0) << held.err;
  const nlohmann::json h = nlohmann::json::parse(LastLine(held.out));
  EXPECT_EQ(p["branch_floor"], engine::ValueOptions{}.branch_floor);
  EXPECT_EQ(p["homing_value_floor"], engine::ValueOptions{}.homing_value_floor);
  EXPECT_EQ(h["branch_floor"], median);
  EXPECT_EQ(p["max_level_cuts"],
            drivers::sim::ExperimentOptions{}.max_level_cuts);
  EXPECT_EQ(h["homing_value_floor"], 1000.0);
  EXPECT_EQ(p["floor_share"], engine::ValueOptions{}.floor_share);
  EXPECT_EQ(h["floor_share"], 0.5);
  EXPECT_NE(held.err.find("floors per viewframe: homing value 1e+03, "
                          "branch " +
                          std::to_string(median) + ", floor share 0.5"),
            std::string::npos)
      << held.err;
  EXPECT_NE(p["rows"][0]["seed_runs"][0]["branch_landmarks"],
            h["rows"][0]["seed_runs"][0]["branch_landmarks"]);
}

TEST_F(ExperimentCommandTest, PredictOnlyRefusesAPlot) {
  const Output o = RunCaptured(
      {"--world", world_, "--predict-only", "--plot", dir_.File("x.png")});
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("--plot"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("--predict-only"), std::string::npos) << o.err;
}

// Width and height from a PNG's IHDR chunk (big-endian, bytes 16..23).
TEST_F(ExperimentCommandTest, PlotWritesAPngOfTheRightSize) {
  const std::string plot = dir_.File("route.png");

  const Output o =
      RunCaptured({"--world", world_, "--trims", "0", "--plot", plot});

  ASSERT_EQ(o.code, 0) << o.err;
  std::ifstream in(plot, std::ios::binary);
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                         std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 24u);
  const std::vector<unsigned char> signature = {0x89, 'P',  'N',  'G',
                                                '\r', '\n', 0x1a, '\n'};
  EXPECT_TRUE(std::equal(signature.begin(), signature.end(), bytes.begin()));
  const auto be32 = [&](size_t at) {
    return (uint32_t{bytes[at]} << 24) | (uint32_t{bytes[at + 1]} << 16) |
           (uint32_t{bytes[at + 2]} << 8) | uint32_t{bytes[at + 3]};
  };
  EXPECT_EQ(be32(16), 1200u);
  EXPECT_EQ(be32(20), 900u);
}

}  // namespace
}  // namespace ltnav::server
