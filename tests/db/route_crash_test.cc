// A writer process killed with SIGKILL at random points of its saves and
// prunes (reliability.md §2a, test 1): after every kill the file passes
// integrity_check, every route the writer acknowledged is there and exact,
// and no route is visible half-written.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <SQLiteCpp/SQLiteCpp.h>

#include <cstdio>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "db/route_library.h"
#include "tests/db/route_maps.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

using engine::LtMap;
using engine::LtMapSnapshot;

constexpr int kKills = 100;

test::TeachSpec SpecFor(int32_t seed) {
  return {.seed = seed, .viewframes = 10, .window = 40, .step = 8};
}

// The writer: saves route after route, prunes each by one level, and
// acknowledges each commit on `fd` ("S <id> <seed>", "P <id>"). Never
// returns; runs in the child, with its own connection (never one across
// fork).
[[noreturn]] void Writer(const std::string& path, int first_seed, int fd) {
  auto Report = [fd](const std::string& line) {
    const std::string text = line + "\n";
    if (write(fd, text.data(), text.size()) < 0) _exit(3);
  };
  auto db = Database::Open(path);
  if (!db) {
    Report("E " + db.error().message);
    _exit(1);
  }
  int64_t clock_ms = 0;
  RouteLibrary library(**db, [&clock_ms] { return ++clock_ms; });
  for (int32_t seed = first_seed;; ++seed) {
    const LtMap map = test::TaughtMap(SpecFor(seed));
    auto id = library.SaveRoute({.name = "seed " + std::to_string(seed)}, map);
    if (!id) {
      Report("E " + id.error().message);
      _exit(1);
    }
    Report("S " + std::to_string(*id) + " " + std::to_string(seed));
    auto version = library.PruneLevels(*id, 1);
    if (!version) {
      Report("E " + version.error().message);
      _exit(1);
    }
    Report("P " + std::to_string(*id));
  }
}

struct Acknowledged {
  int32_t seed = 0;
  bool pruned = false;
};

class Expectations {
 public:
  const LtMapSnapshot& Saved(int32_t seed) {
    auto it = saved_.find(seed);
    if (it == saved_.end()) {
      it = saved_.emplace(seed, test::TaughtMap(SpecFor(seed)).Snapshot())
               .first;
    }
    return it->second;
  }
  LtMapSnapshot Pruned(int32_t seed) {
    LtMap map = LtMap::FromSnapshot(Saved(seed)).value();
    EXPECT_TRUE(map.PruneLevels(1).has_value());
    return map.Snapshot();
  }

 private:
  std::map<int32_t, LtMapSnapshot> saved_;
};

// Every listed route is whole and exact; every acknowledged one is there.
void Verify(const std::string& path,
            const std::map<int64_t, Acknowledged>& acked,
            Expectations& expected) {
  {
    SQLite::Database raw(path, SQLite::OPEN_READONLY);
    ASSERT_EQ(raw.execAndGet("PRAGMA integrity_check").getString(), "ok");
    // No row of a half-written route: a route without its current version,
    // a version without its landmarks, nodes or viewframes.
    EXPECT_EQ(raw.execAndGet(R"sql(
SELECT count(*) FROM routes r WHERE NOT EXISTS (SELECT 1 FROM route_versions v
  WHERE v.route_id = r.id AND v.number = r.current_version))sql")
                  .getInt(),
              0);
    EXPECT_EQ(raw.execAndGet(R"sql(
SELECT count(*) FROM route_versions v
WHERE NOT EXISTS (SELECT 1 FROM landmark_blobs b WHERE b.version_id = v.id)
   OR v.node_count != (SELECT count(*) FROM nodes n WHERE n.version_id = v.id)
   OR v.viewframe_count !=
        (SELECT count(*) FROM viewframes f WHERE f.version_id = v.id))sql")
                  .getInt(),
              0);
  }
  auto db = Database::Open(path);
  ASSERT_TRUE(db.has_value()) << db.error().message;
  RouteLibrary library(**db, [] { return int64_t{0}; });
  auto routes = library.ListRoutes();
  ASSERT_TRUE(routes.has_value()) << routes.error().message;
  std::map<int64_t, RouteInfo> listed;
  for (const RouteInfo& r : *routes) listed.emplace(r.id, r);
  for (const auto& [id, ack] : acked) {
    ASSERT_TRUE(listed.contains(id)) << "acknowledged route " << id << " lost";
    if (ack.pruned) {
      EXPECT_EQ(listed.at(id).current_version, 2) << "route " << id;
    }
  }
  for (const auto& [id, info] : listed) {
    int32_t seed = 0;
    ASSERT_EQ(std::sscanf(info.name.c_str(), "seed %d", &seed), 1);
    auto v1 = library.LoadVersion(id, 1);
    ASSERT_TRUE(v1.has_value()) << v1.error().message;
    EXPECT_TRUE(v1->Snapshot() == expected.Saved(seed)) << "route " << id;
    auto versions = library.ListVersions(id);
    ASSERT_TRUE(versions.has_value());
    ASSERT_LE(versions->size(), 2u);
    EXPECT_EQ(info.current_version, static_cast<int>(versions->size()));
    if (versions->size() == 2) {
      auto v2 = library.LoadVersion(id, 2);
      ASSERT_TRUE(v2.has_value()) << v2.error().message;
      EXPECT_TRUE(v2->Snapshot() == expected.Pruned(seed)) << "route " << id;
    }
  }
}

TEST(RouteLibraryCrash, SigkillDuringSavesAndPrunesLosesNoAcknowledgedRoute) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  { ASSERT_TRUE(Database::Open(path).has_value()); }
  std::mt19937 rng(20261213);
  std::map<int64_t, Acknowledged> acked;
  Expectations expected;
  int kills_in_save = 0;
  int kills_in_prune = 0;

  for (int kill = 0; kill < kKills; ++kill) {
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      close(fds[0]);
      Writer(path, /*first_seed=*/1 + kill * 1000, fds[1]);
    }
    close(fds[1]);
    // Wait for 0..2 commits, then a random 0..4 ms more: the kill lands at
    // a random point of a save, a prune, or the start-up.
    const int wait_acks = std::uniform_int_distribution<int>(0, 2)(rng);
    const int delay_us = std::uniform_int_distribution<int>(0, 4000)(rng);
    std::string buffer;
    auto lines = [&buffer] {
      return static_cast<int>(std::count(buffer.begin(), buffer.end(), '\n'));
    };
    char chunk[256];
    while (lines() < wait_acks) {
      const ssize_t n = read(fds[0], chunk, sizeof(chunk));
      if (n <= 0) break;
      buffer.append(chunk, static_cast<std::size_t>(n));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    for (ssize_t n; (n = read(fds[0], chunk, sizeof(chunk))) > 0;) {
      buffer.append(chunk, static_cast<std::size_t>(n));
    }
    close(fds[0]);
    ASSERT_TRUE(WIFSIGNALED(status)) << "writer ended early: " << buffer;

    std::istringstream in(buffer);
    char last = 'P';
    for (std::string line; std::getline(in, line);) {
      ASSERT_NE(line[0], 'E') << line;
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
  std::printf("%d kills: %d in a save (or start-up), %d in a prune; %zu "
              "routes acknowledged\n",
              kKills, kills_in_save, kills_in_prune, acked.size());
}

}  // namespace
}  // namespace ltnav::db
