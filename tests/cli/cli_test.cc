// The `ltnav` command line as a user meets it: the real binary run as a
// child process, every subcommand. Bad input exits 2 with a message on
// stderr that names the flag and nothing on stdout; `--x=y` and `--x y` read
// the same; `--help` works per command; with `--json`, stdout is JSON and
// nothing else.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "engine/geometry/rotation.h"
#include "tests/drivers/sim/test_world.h"
#include "tests/engine/zinf/synthetic_scene.h"
#include "tests/support/process.h"
#include "tests/support/temp_dir.h"

namespace ltnav::test {
namespace {

using std::chrono::seconds;

struct Outcome {
  int code = -1;
  std::string out;
  std::string err;
};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class CliFlagsTest : public ::testing::Test {
 protected:
  // Runs ltnav with `args`: its exit code, stdout and stderr.
  Outcome Ltnav(const std::vector<std::string>& args,
                seconds timeout = seconds(60)) {
    Outcome r;
    ChildProcess p(LtnavBinary(), args, dir_.File("stderr.log"));
    while (std::optional<std::string> line = p.ReadLine(timeout))
      r.out += *line + "\n";
    const std::optional<int> status = p.Wait(timeout);
    r.err = ReadAll(dir_.File("stderr.log"));
    r.code = status && WIFEXITED(*status) ? WEXITSTATUS(*status) : -1;
    return r;
  }

  // A bearing benchmark file of `scenarios` synthetic scenes (the format of
  // `ltnav bench zinf --help`).
  std::string BenchFile(int scenarios) {
    const std::string path = dir_.File("bench.txt");
    std::ofstream out(path);
    for (int s = 0; s < scenarios; ++s) {
      engine::testing::SceneSpec spec;
      spec.reference_from_current =
          engine::RotationFromRollPitchYaw(0.02, -0.03, 0.5 + s);
      spec.current_position_in_reference = Eigen::Vector3d(0.3, 0.1 * s, 0.0);
      spec.seed = 100 + s;
      const engine::testing::Scene scene = engine::testing::MakeScene(spec);
      const Eigen::Matrix3d r_gt = scene.reference_from_current.transpose();
      const Eigen::Vector3d t_gt = r_gt * scene.homing_direction_in_reference;
      out.precision(12);
      out << s;
      for (int k = 0; k < 9; ++k) out << " " << r_gt(k / 3, k % 3);
      out << " " << t_gt.x() << " " << t_gt.y() << " " << t_gt.z() << " "
          << scene.matches.size() << "\n";
      for (std::size_t i = 0; i < scene.matches.size(); ++i) {
        const auto& m = scene.matches[i];
        out << m.bearing_in_reference.transpose() << " "
            << m.bearing_in_current.transpose() << " "
            << (scene.is_outlier[i] ? 0 : 1) << " " << (scene.is_far[i] ? 1 : 0)
            << "\n";
      }
    }
    return path;
  }

  // The small simulator test room as a world file.
  std::string WorldFile() {
    const std::string path = dir_.File("test-room.json");
    std::ofstream(path) << drivers::sim::TestWorldJson();
    return path;
  }

  // Two 474×474 ring images, the second the first turned by 40°.
  std::pair<std::string, std::string> RingImages() {
    cv::Mat ring(474, 474, CV_8UC1, cv::Scalar(15));
    cv::circle(ring, {237, 237}, 220, cv::Scalar(170), cv::FILLED);
    cv::RNG rng(/*state=*/9);
    for (int i = 0; i < 3000; ++i) {
      const double r = rng.uniform(70.0, 210.0), a = rng.uniform(0.0, 6.283);
      cv::circle(ring,
                 cv::Point(static_cast<int>(237 + r * std::cos(a)),
                           static_cast<int>(237 + r * std::sin(a))),
                 rng.uniform(2, 5), cv::Scalar(rng.uniform(60, 256)),
                 cv::FILLED);
    }
    cv::circle(ring, {237, 237}, 55, cv::Scalar(10), cv::FILLED);
    cv::Mat turned;
    cv::warpAffine(ring, turned,
                   cv::getRotationMatrix2D({236.5f, 236.5f}, 40.0, 1.0),
                   ring.size());
    cv::imwrite(dir_.File("a.png"), ring);
    cv::imwrite(dir_.File("b.png"), turned);
    return {dir_.File("a.png"), dir_.File("b.png")};
  }

  TempDir dir_;
};

TEST_F(CliFlagsTest, EveryUsageErrorExitsTwoNamingTheFlagOnStderr) {
  struct Case {
    std::vector<std::string> args;
    std::vector<std::string> message_parts;  // each in stderr
  };
  const std::string bench = BenchFile(1);
  const std::string world = WorldFile();
  const std::vector<Case> cases = {
      // serve
      {{"serve", "--prot", "80"}, {"ltnav serve: unknown flag '--prot'"}},
      {{"serve", "--port"}, {"--port needs a value"}},
      {{"serve", "--port=eighty"}, {"--port", "'eighty'"}},
      {{"serve", "--data-dir"}, {"--data-dir needs a value"}},
      // sim
      {{"sim", "--seed", "abc"}, {"ltnav sim: --seed", "'abc'", "integer"}},
      {{"sim", "--seed=-3"}, {"--seed", "'-3'"}},
      {{"sim", "--max-duration-s", "0"}, {"--max-duration-s", "'0'", "(0,"}},
      {{"sim", "--frobnicate", "1"}, {"unknown flag '--frobnicate'"}},
      // vision
      {{"vision"}, {"ltnav vision: needs a subcommand"}},
      {{"vision", "estimate", "a.png", "b.png", "--calibration"},
       {"--calibration needs a value"}},
      {{"vision", "estimate", "a.png"}, {"needs REFERENCE and CURRENT"}},
      {{"vision", "estimate", "a.png", "b.png",
        "--calibration=/nonexistent.json"},
       {"--calibration", "cannot read /nonexistent.json"}},
      {{"vision", "calibrate", "a.png", "--frob"}, {"unknown flag '--frob'"}},
      // bench: the old parser read `--seed abc` as seed 0
      {{"bench", "zinf", "--input", bench, "--seed", "abc"},
       {"ltnav bench zinf: --seed", "'abc'", "integer"}},
      {{"bench", "zinf", "--input", bench, "--bearing-noise-deg=x"},
       {"--bearing-noise-deg", "'x'", "number"}},
      {{"bench", "zinf"}, {"--input is required"}},
      {{"bench", "zinf", "--input", dir_.File("missing.txt")},
       {"--input", "missing.txt"}},
      {{"bench", "vision", "--render", "indoor-lab", "--frames", "0"},
       {"--frames", "'0'"}},
      {{"bench", "vision", "--input", "x", "--clock", "sundial"},
       {"--clock", "'sundial'", "cpu or wall"}},
      {{"bench", "ltmap", "--frob"},
       {"ltnav bench ltmap: unknown flag '--frob'"}},
      {{"bench", "db", "extra"}, {"unexpected argument 'extra'"}},
      {{"bench", "server", "--clients=0"}, {"--clients", "'0'", "[1, 1000]"}},
      {{"bench", "server", "--duration-s", "soon"}, {"--duration-s", "'soon'"}},
      {{"bench", "descriptors", "--input"}, {"--input needs a value"}},
      {{"bench", "nothing"}, {"unknown benchmark 'nothing'"}},
      // experiment
      {{"experiment", "--world", world, "--seeds", "0"},
       {"--seeds", "'0'", "[1, 1000]"}},
      {{"experiment", "--world=" + world, "--trims=x"}, {"--trims", "'x'"}},
      {{"experiment", "--trims", "0"}, {"--world is required"}},
      {{"experiment", "--world", "no-such-world"},
       {"--world", "no-such-world"}},
      {{"experiment", "--world", world, "--trims", "0", "--budget-pct", "40"},
       {"--budget-pct", "--trims"}},
      {{"experiment", "--world", world, "--budget-pct", "0,40"},
       {"--budget-pct", "'0,40'", "(0, 100]"}},
      {{"experiment", "--world", world, "--budget-pct", "40,"},
       {"--budget-pct", "'40,'"}},
      {{"experiment", "--world", world, "--prune", "levels"},
       {"--prune", "--budget-pct"}},
      {{"experiment", "--world", world, "--budget-pct", "40", "--prune",
        "random"},
       {"--prune", "'random'", "value or levels"}},
  };
  for (const Case& c : cases) {
    std::string line;
    for (const std::string& a : c.args) line += a + " ";
    const Outcome r = Ltnav(c.args);

    EXPECT_EQ(r.code, 2) << line << "\n" << r.err;
    EXPECT_EQ(r.out, "") << line;
    for (const std::string& part : c.message_parts) {
      EXPECT_NE(r.err.find(part), std::string::npos)
          << line << ": '" << part << "' not in: " << r.err;
    }
  }
}

TEST_F(CliFlagsTest, EqualsAndSpaceFormsReadTheSame) {
  const std::string world = WorldFile();

  const Outcome spaced =
      Ltnav({"experiment", "--world", world, "--trims", "0", "--seed-base",
             "41", "--start-offset-m", "0.1", "--change", "mild", "--json"});
  const Outcome joined =
      Ltnav({"experiment", "--world=" + world, "--trims=0", "--seed-base=41",
             "--start-offset-m=0.1", "--change=mild", "--json"});

  ASSERT_EQ(spaced.code, 0) << spaced.err;
  ASSERT_EQ(joined.code, 0) << joined.err;
  // The flags were read (the JSON echoes them), the same in both forms: the
  // same runs, only the timings differ.
  const auto without_timings = [](const std::string& out) {
    nlohmann::json j = nlohmann::json::parse(out);
    for (const char* key :
         {"wall_time_s", "speedup", "cpu_time_s", "cpu_speedup"})
      j.erase(key);
    for (nlohmann::json& row : j["rows"]) row.erase("repeat_wall_time_s");
    return j;
  };
  const nlohmann::json a = without_timings(spaced.out);
  EXPECT_EQ(a["seed_base"], 41);
  EXPECT_EQ(a["start_offset_m"], 0.1);
  EXPECT_EQ(a["change"], "mild");
  EXPECT_EQ(a, without_timings(joined.out));

  const std::string bench = BenchFile(2);
  const Outcome zinf_spaced =
      Ltnav({"bench", "zinf", "--input", bench, "--seed", "7", "--json"});
  const Outcome zinf_joined =
      Ltnav({"bench", "zinf", "--input=" + bench, "--seed=7", "--json"});
  ASSERT_EQ(zinf_spaced.code, 0) << zinf_spaced.err;
  ASSERT_EQ(zinf_joined.code, 0) << zinf_joined.err;
  const auto estimates = [](const std::string& out) {
    std::vector<nlohmann::json> rows;
    for (const std::string& line : Lines(out)) {
      nlohmann::json row = nlohmann::json::parse(line);
      if (!row.contains("scenario")) continue;
      row.erase("time_us");
      rows.push_back(row);
    }
    return rows;
  };
  ASSERT_EQ(estimates(zinf_spaced.out).size(), 2u) << zinf_spaced.out;
  EXPECT_EQ(estimates(zinf_spaced.out), estimates(zinf_joined.out));

  const Outcome serve = Ltnav({"serve", "--port=70000"});
  EXPECT_EQ(serve.code, 2);
  EXPECT_NE(serve.err.find("port must be in [0, 65535], got 70000"),
            std::string::npos)
      << serve.err;
}

TEST_F(CliFlagsTest, HelpOfEveryCommandAndBenchmarkExitsZeroOnStdout) {
  const Outcome top = Ltnav({"--help"});
  ASSERT_EQ(top.code, 0);
  std::vector<std::vector<std::string>> commands;
  bool in_commands = false;
  for (const std::string& line : Lines(top.out)) {
    if (line == "commands:") in_commands = true;
    if (in_commands && line.rfind("  ", 0) == 0) {
      commands.push_back({line.substr(2, line.find(' ', 2) - 2)});
    }
  }
  ASSERT_GE(commands.size(), 5u) << top.out;
  for (const char* benchmark :
       {"zinf", "vision", "ltmap", "db", "server", "descriptors"}) {
    commands.push_back({"bench", benchmark});
  }
  commands.push_back({"vision", "estimate"});
  commands.push_back({"vision", "calibrate"});
  // -h is the short form; one command shows it.
  commands.push_back({"experiment", "-h"});
  for (const std::vector<std::string>& args : commands) {
    std::string name = "ltnav";
    for (const std::string& a : args) name += a == "-h" ? "" : " " + a;
    std::vector<std::string> with_help = args;
    if (args.back() != "-h") with_help.push_back("--help");
    const Outcome r = Ltnav(with_help);

    EXPECT_EQ(r.code, 0) << name << ": " << r.err;
    EXPECT_NE(
        r.out.find("usage: " + (args[0] == "vision" ? "ltnav vision" : name)),
        std::string::npos)
        << name << ": " << r.out;
    EXPECT_EQ(r.err, "") << name;
  }
}

TEST_F(CliFlagsTest, BudgetRowsCarryTheBudgetTheSameColumnsAndFitIt) {
  const std::string world = WorldFile();
  const Outcome trims = Ltnav(
      {"experiment", "--world", world, "--trims", "0", "--json"}, seconds(240));
  const Outcome budgets = Ltnav(
      {"experiment", "--world", world, "--budget-pct", "100,40", "--json"},
      seconds(240));
  const Outcome levels = Ltnav({"experiment", "--world", world, "--budget-pct",
                                "40", "--prune", "levels", "--json"},
                               seconds(240));

  ASSERT_EQ(trims.code, 0) << trims.err;
  ASSERT_EQ(budgets.code, 0) << budgets.err;
  ASSERT_EQ(levels.code, 0) << levels.err;
  const nlohmann::json t = nlohmann::json::parse(trims.out);
  const nlohmann::json b = nlohmann::json::parse(budgets.out);
  ASSERT_EQ(t["rows"].size(), 1u);
  ASSERT_EQ(b["rows"].size(), 2u);
  const nlohmann::json& trim_row = t["rows"][0];
  EXPECT_EQ(trim_row["trim"], 0);
  EXPECT_TRUE(trim_row["budget_pct"].is_null());
  for (const nlohmann::json& row : b["rows"]) {
    EXPECT_TRUE(row["trim"].is_null());
    EXPECT_EQ(row["prune"], "value");
    // The same columns as a trim row.
    for (const auto& [key, value] : trim_row.items()) {
      EXPECT_TRUE(row.contains(key)) << key;
    }
    EXPECT_EQ(row.size(), trim_row.size());
  }
  EXPECT_EQ(b["rows"][0]["budget_pct"], 100);
  EXPECT_EQ(b["rows"][1]["budget_pct"], 40);
  // The same teach: the full budget is the untrimmed map.
  EXPECT_EQ(b["rows"][0]["landmarks"], trim_row["landmarks"]);
  EXPECT_DOUBLE_EQ(b["rows"][0]["memory_pct"].get<double>(), 100.0);
  const double value_pct = b["rows"][1]["memory_pct"].get<double>();
  EXPECT_LE(value_pct, 40.0);
  EXPECT_GT(value_pct, 39.0);  // exact to one landmark, not a level
  EXPECT_EQ(b["rows"][1]["viewframes"], trim_row["viewframes"]);
  const nlohmann::json l = nlohmann::json::parse(levels.out);
  const nlohmann::json& level_row = l["rows"][0];
  EXPECT_EQ(level_row["prune"], "levels");
  EXPECT_LE(level_row["memory_pct"].get<double>(), 40.0);
  EXPECT_NE(budgets.err.find("height (budget)"), std::string::npos)
      << budgets.err;
}

TEST_F(CliFlagsTest, JsonPrintsOnlyJsonOnStdout) {
  const std::string world = WorldFile();
  const std::string bench = BenchFile(2);
  const auto [a, b] = RingImages();
  struct Case {
    std::vector<std::string> args;
    bool json_lines;     // one JSON object per line, else one JSON document
    std::string report;  // a line of the human report, now on stderr
  };
  const std::vector<Case> cases = {
      {{"experiment", "--world", world, "--trims", "0", "--json"},
       false,
       "height (trim)"},
      {{"bench", "zinf", "--input", bench, "--json"}, true, ""},
      {{"bench", "ltmap", "--quick", "--json"}, false, "alive rule"},
      {{"bench", "db", "--json"}, false, "list 1000 routes"},
      {{"vision", "estimate", a, b, "--json"}, false, ""},
      {{"vision", "calibrate", a}, false, ""},
  };
  for (const Case& c : cases) {
    std::string line;
    for (const std::string& arg : c.args) line += arg + " ";
    const Outcome r = Ltnav(c.args, seconds(240));

    ASSERT_EQ(r.code, 0) << line << "\n" << r.err;
    const std::vector<std::string> documents =
        c.json_lines ? Lines(r.out) : std::vector<std::string>{r.out};
    ASSERT_FALSE(documents.empty()) << line;
    for (const std::string& document : documents) {
      const nlohmann::json j =
          nlohmann::json::parse(document, nullptr,
                                /*allow_exceptions=*/false);
      EXPECT_TRUE(j.is_object()) << line << ": stdout is not only JSON:\n"
                                 << r.out;
    }
    EXPECT_NE(r.err.find(c.report), std::string::npos) << line << ": " << r.err;
  }
}

}  // namespace
}  // namespace ltnav::test
