#include "server/cli/flags.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

namespace ltnav::server {
namespace {

// The error message of reading `args`, or "" when they were read.
std::string Error(Flags& flags, const std::vector<std::string>& args) {
  const engine::Result<bool> read = flags.Read(args);
  return read ? "" : read.error().message;
}

TEST(Flags, BothFormsNegativeValuesAndTheLastRepeatWin) {
  int64_t seed = 0;
  double offset = 1.0;
  bool json = false;
  Flags flags("ltnav t", "usage");
  flags.Integer("--seed", seed, -10, 10).Number("--offset", offset, -5.0, 5.0);
  flags.Switch("--json", json);

  EXPECT_EQ(
      Error(flags, {"--seed=3", "--offset", "-0.5", "--json", "--seed", "-2"}),
      "");

  EXPECT_EQ(seed, -2);
  EXPECT_DOUBLE_EQ(offset, -0.5);
  EXPECT_TRUE(json);
}

TEST(Flags, IntegersAreDecimalOnly) {
  int seeds = 0;
  Flags a("ltnav t", ""), b("ltnav t", ""), c("ltnav t", "");
  a.Integer("--seeds", seeds, 0, 100);
  b.Integer("--seeds", seeds, 0, 100);
  c.Integer("--seeds", seeds, 0, 100);

  EXPECT_EQ(Error(a, {"--seeds", "010"}), "");
  EXPECT_EQ(seeds, 10);  // not octal 8
  EXPECT_EQ(Error(b, {"--seeds", "0x10"}),
            "--seeds: must be an integer in [0, 100], got '0x10'");
  EXPECT_EQ(Error(c, {"--seeds", " 5"}),
            "--seeds: must be an integer in [0, 100], got ' 5'");
}

TEST(Flags, EveryUsageErrorNamesTheFlag) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--in", "f", "--seed", "abc"},
       "--seed: must be an integer in [0, 9], got 'abc'"},
      {{"--in", "f", "--seed"}, "--seed needs a value"},
      {{"--in", "f", "--rate", "nan"},
       "--rate: must be a number in (0, 2], got 'nan'"},
      {{"--in", "f", "--rate=0"},
       "--rate: must be a number in (0, 2], got '0'"},
      {{"--in", "f", "--mode", "up"}, "--mode: must be a, b or c, got 'up'"},
      {{"--in", ""}, "--in: must not be empty"},
      {{}, "--in is required"},
      // A misspelt required flag is named as unknown, not as missing.
      {{"--inn", "f"}, "unknown flag '--inn' (see ltnav t --help)"},
      {{"--in", "f", "stray"},
       "unexpected argument 'stray' (see ltnav t --help)"},
  };
  for (const Case& c : cases) {
    std::string in, mode;
    int seed = 0;
    double rate = 1.0;
    Flags flags("ltnav t", "");
    flags.Text("--in", in).Required();
    flags.Integer("--seed", seed, 0, 9);
    flags.Number("--rate", rate, 0.0, 2.0, /*above=*/true);
    flags.Choice("--mode", mode, {"a", "b", "c"});

    EXPECT_EQ(Error(flags, c.args), c.message);
  }
}

TEST(Flags, HelpWinsOverAMissingRequiredFlag) {
  std::string in;
  Flags flags("ltnav t", "usage: ltnav t --in X\n");
  flags.Text("--in", in).Required();

  const engine::Result<bool> help = flags.Read({"-h"});

  ASSERT_TRUE(help.has_value()) << help.error().message;
  EXPECT_TRUE(*help);
}

TEST(Flags, ChoiceMapsNamesToValuesAndPositionalsAreCollected) {
  enum class Side { kLeft, kRight };
  Side side = Side::kLeft;
  std::vector<std::string> paths;
  Flags flags("ltnav t", "");
  flags.Choice<Side>("--side", side,
                     {{"left", Side::kLeft}, {"right", Side::kRight}});
  flags.Positionals(paths);

  EXPECT_EQ(Error(flags, {"a.png", "--side=right", "b.png"}), "");

  EXPECT_EQ(side, Side::kRight);
  EXPECT_EQ(paths, (std::vector<std::string>{"a.png", "b.png"}));
}

TEST(Flags, AValueNamesTheFlagAsWrittenFirst) {
  std::string dir;
  Flags flags("ltnav t", "");
  flags.Value("--data-dir,--data", [&dir](const std::string& v) {
    dir = v;
    return v == "bad" ? std::string("must not be bad") : std::string();
  });

  EXPECT_EQ(Error(flags, {"--data", "bad"}), "--data-dir: must not be bad");
}

}  // namespace
}  // namespace ltnav::server
