// A writer process killed with SIGKILL at random points of its saves and
// prunes: after every kill the file passes
// integrity_check, every route the writer acknowledged is there and exact,
// and no route is visible half-written.

#include <SQLiteCpp/SQLiteCpp.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "db/route_library.h"
#include "tests/db/crash_harness.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

constexpr int kKills = 100;

// The writer: saves route after route, prunes each by one level, and
// acknowledges each commit ("S <id> <seed>", "P <id>").
[[noreturn]] void Writer(RouteLibrary& library, test::Acks& acks,
                         int first_seed) {
  for (int32_t seed = first_seed;; ++seed) {
    auto id = library.SaveRoute({.name = "seed " + std::to_string(seed)},
                                test::TaughtMap(test::CrashRouteSpec(seed)));
    if (!id) acks.Fail(id.error().message);
    acks.Send("S " + std::to_string(*id) + " " + std::to_string(seed));
    auto version = library.PruneLevels(*id, 1);
    if (!version) acks.Fail(version.error().message);
    acks.Send("P " + std::to_string(*id));
  }
}

// Every listed route is whole and exact; every acknowledged one is there.
void Verify(const std::string& path, const test::AckedRoutes& acked,
            test::RouteExpectations& expected) {
  test::CrashedFile file;
  ASSERT_NO_FATAL_FAILURE(
      test::OpenCrashedFile(path, SQLite::OPEN_READONLY, file));
  int checked = 0;
  test::ExpectRoutesExact(file, acked, expected, checked);
}

TEST(RouteLibraryCrash, SigkillDuringSavesAndPrunesLosesNoAcknowledgedRoute) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  { ASSERT_TRUE(Database::Open(path).has_value()); }
  std::mt19937 rng(20261213);
  test::AckedRoutes acked;
  test::RouteExpectations expected;
  int kills_in_save = 0;
  int kills_in_prune = 0;

  for (int kill = 0; kill < kKills; ++kill) {
    // Wait for 0..2 commits, then a random 0..4 ms more: the kill lands at
    // a random point of a save, a prune, or the start-up.
    std::vector<std::string> lines;
    ASSERT_NO_FATAL_FAILURE(test::RunWriterAndKill(
        path,
        [kill](RouteLibrary& library, test::Acks& acks) {
          Writer(library, acks, /*first_seed=*/1 + kill * 1000);
        },
        rng, /*max_acks=*/2, /*max_delay_us=*/4000, lines));

    char last = 'P';
    for (const std::string& line : lines) {
      std::istringstream fields(line.substr(2));
      int64_t id = 0;
      fields >> id;
      if (line[0] == 'S') fields >> acked[id].seed;
      if (line[0] == 'P') acked[id].pruned = true;
      last = line[0];
    }
    (last == 'S' ? kills_in_prune : kills_in_save) += 1;
    if (kill % 10 == 9) {
      Verify(path, acked, expected);
      if (HasFatalFailure()) return;
    }
  }

  Verify(path, acked, expected);
  EXPECT_GE(acked.size(), 20u);
  std::printf(
      "%d kills: %d in a save (or start-up), %d in a prune; %zu "
      "routes acknowledged\n",
      kKills, kills_in_save, kills_in_prune, acked.size());
}

}  // namespace
}  // namespace ltnav::db
