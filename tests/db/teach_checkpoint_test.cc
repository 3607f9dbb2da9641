// Teach checkpoints: the route being taught is written after every
// viewframe; an interrupted teach can be listed, loaded exactly (and taught
// on), finished as a route or discarded. A writer SIGKILLed during its
// checkpoints keeps the last acknowledged one intact.

#include <SQLiteCpp/SQLiteCpp.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "db/route_library.h"
#include "tests/db/crash_harness.h"
#include "tests/db/library_fixture.h"
#include "tests/db/route_maps.h"
#include "tests/support/lt_map_builders.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

using engine::ErrorCode;
using engine::LtMap;
using engine::LtMapSnapshot;

// The teach of test::TaughtMap, one viewframe at a time (same landmarks).
class IncrementalTeach {
 public:
  explicit IncrementalTeach(const test::TeachSpec& spec)
      : spec_(spec), map_(LtMap::Create(LtMap::Options{}).value()) {}

  void AddViewframe() {
    const int32_t base = (spec_.seed % 21000) * 100000;
    const int k = map_.viewframe_count();
    const auto tracked =
        test::Concat({test::Tracked(base + 90000, 8),
                      test::Tracked(base + k * spec_.step, spec_.window)});
    const engine::Status added = map_.AddViewframe(
        tracked, Eigen::Vector3d(0.5 * k, 0.01 * spec_.seed, 0.0));
    EXPECT_TRUE(added.has_value()) << added.error().message;
  }
  LtMap& map() { return map_; }

 private:
  test::TeachSpec spec_;
  LtMap map_;
};

TEST(TeachCheckpoint, RoundTripKeepsTheTeachStateExactly) {
  LibraryFixture f;
  auto from = f.library->CreateWorkspace("dock");
  ASSERT_TRUE(from.has_value());
  LtMap::Options parameters;
  parameters.min_homing_landmarks = 30;
  auto teach = f.library->BeginTeach(
      {.name = "dock to cell", .from_workspace_id = *from}, parameters);
  ASSERT_TRUE(teach.has_value()) << teach.error().message;
  IncrementalTeach t({.seed = 3, .viewframes = 6});

  // Before the first checkpoint: an empty map with the teach's parameters.
  auto empty = f.library->LoadTeachCheckpoint(*teach);
  ASSERT_TRUE(empty.has_value()) << empty.error().message;
  EXPECT_EQ(empty->viewframe_count(), 0);
  EXPECT_EQ(empty->options(), parameters);
  for (int k = 0; k < 6; ++k) {
    t.AddViewframe();
    const auto saved = f.library->CheckpointTeach(*teach, t.map());
    ASSERT_TRUE(saved.has_value()) << saved.error().message;
  }

  auto listed = f.library->ListInterruptedTeaches();
  auto loaded = f.library->LoadTeachCheckpoint(*teach);

  ASSERT_TRUE(listed.has_value()) << listed.error().message;
  ASSERT_EQ(listed->size(), 1u);
  const TeachCheckpoint& c = listed->front();
  EXPECT_EQ(c.id, *teach);
  EXPECT_EQ(c.route.name, "dock to cell");
  EXPECT_EQ(c.route.from_workspace_id, *from);
  EXPECT_EQ(c.parameters, parameters);
  EXPECT_EQ(c.statistics.viewframe_count, 6);
  EXPECT_EQ(c.statistics.landmark_count, t.map().Memory().landmark_count);
  EXPECT_EQ(c.statistics.map_bytes, t.map().Memory().total_bytes());
  EXPECT_GT(c.updated_unix_ms, c.started_unix_ms);
  ASSERT_TRUE(loaded.has_value()) << loaded.error().message;
  EXPECT_FALSE(loaded->complete());
  EXPECT_TRUE(loaded->Snapshot() == t.map().Snapshot());
  // One row, however many checkpoints: each replaces the previous one.
  EXPECT_EQ(f.Count("teach_checkpoints"), 1);
}

TEST(TeachCheckpoint, ResumedTeachContinuesLikeAnUninterruptedOne) {
  LibraryFixture f;
  auto teach = f.library->BeginTeach({.name = "r"}, LtMap::Options{});
  ASSERT_TRUE(teach.has_value());
  IncrementalTeach uninterrupted({.seed = 4});
  for (int k = 0; k < 5; ++k) {
    uninterrupted.AddViewframe();
    ASSERT_TRUE(f.library->CheckpointTeach(*teach, uninterrupted.map()));
  }
  for (int k = 0; k < 5; ++k) uninterrupted.AddViewframe();
  uninterrupted.map().FinishTeach();

  // "Restart": load the checkpoint and teach the remaining viewframes.
  auto loaded = f.library->LoadTeachCheckpoint(*teach);
  ASSERT_TRUE(loaded.has_value());
  IncrementalTeach resumed({.seed = 4});
  resumed.map() = std::move(loaded).value();
  for (int k = 0; k < 5; ++k) resumed.AddViewframe();
  resumed.map().FinishTeach();
  auto route = f.library->FinishTeach(*teach, resumed.map());

  ASSERT_TRUE(route.has_value()) << route.error().message;
  EXPECT_TRUE(resumed.map().Snapshot() == uninterrupted.map().Snapshot());
  EXPECT_TRUE(f.library->LoadRoute(*route)->Snapshot() ==
              uninterrupted.map().Snapshot());
}

TEST(TeachCheckpoint, FinishSavesTheRouteAndDropsTheCheckpointTogether) {
  LibraryFixture f;
  auto to = f.library->CreateWorkspace("cell");
  ASSERT_TRUE(to.has_value());
  auto teach = f.library->BeginTeach(
      {.name = "to cell", .to_workspace_id = *to, .length_m = 12.5},
      LtMap::Options{});
  ASSERT_TRUE(teach.has_value());
  LtMap map = test::TaughtMap({.seed = 5});
  ASSERT_TRUE(f.library->CheckpointTeach(*teach, map));

  auto route = f.library->FinishTeach(*teach, map);

  ASSERT_TRUE(route.has_value()) << route.error().message;
  auto info = f.library->GetRoute(*route);
  ASSERT_TRUE(info.has_value());
  EXPECT_EQ(info->name, "to cell");
  EXPECT_EQ(info->to_workspace_id, *to);
  EXPECT_EQ(info->length_m, 12.5);
  EXPECT_EQ(info->current_version, 1);
  EXPECT_TRUE(info->complete);
  EXPECT_TRUE(f.library->LoadRoute(*route)->Snapshot() == map.Snapshot());
  EXPECT_TRUE(f.library->ListInterruptedTeaches()->empty());
  EXPECT_EQ(f.library->FinishTeach(*teach, map).error().code,
            ErrorCode::kNotFound);
  EXPECT_EQ(f.Count("routes"), 1);
}

TEST(TeachCheckpoint, FinishThatFailsKeepsTheCheckpoint) {
  LibraryFixture f;
  auto teach = f.library->BeginTeach({.name = "r"}, LtMap::Options{});
  ASSERT_TRUE(teach.has_value());
  const LtMap map =
      test::TaughtMap({.seed = 6, .viewframes = 40, .window = 100});
  ASSERT_TRUE(f.library->CheckpointTeach(*teach, map));
  SQLite::Database& c = f.db->connection();
  c.exec("PRAGMA max_page_count = " +
         std::to_string(c.execAndGet("PRAGMA page_count").getInt() + 2));

  auto route = f.library->FinishTeach(*teach, map);

  ASSERT_FALSE(route.has_value());
  EXPECT_EQ(route.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_EQ(f.Count("routes"), 0);
  EXPECT_TRUE(f.library->LoadTeachCheckpoint(*teach)->Snapshot() ==
              map.Snapshot());
}

TEST(TeachCheckpoint, DiscardDropsOnlyThatTeach) {
  LibraryFixture f;
  auto a = f.library->BeginTeach({.name = "a"}, LtMap::Options{});
  auto b = f.library->BeginTeach({.name = "b"}, LtMap::Options{});
  ASSERT_TRUE(a.has_value() && b.has_value());
  ASSERT_TRUE(f.library->CheckpointTeach(*a, test::TaughtMap({.seed = 7})));

  const auto discarded = f.library->DiscardTeach(*a);

  ASSERT_TRUE(discarded.has_value());
  auto listed = f.library->ListInterruptedTeaches();
  ASSERT_EQ(listed->size(), 1u);
  EXPECT_EQ(listed->front().id, *b);
  EXPECT_EQ(f.library->DiscardTeach(*a).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(f.library->LoadTeachCheckpoint(*a).error().code,
            ErrorCode::kNotFound);
  EXPECT_EQ(f.library->CheckpointTeach(*a, test::TaughtMap({})).error().code,
            ErrorCode::kNotFound);
}

TEST(TeachCheckpoint, BadInputIsRefusedNamingTheField) {
  LibraryFixture f;
  LtMap::Options bad;
  bad.alive_fraction = 2.0;

  EXPECT_EQ(f.library->BeginTeach({.name = ""}, {}).error().pointer, "/name");
  EXPECT_EQ(f.library->BeginTeach({.name = "r", .from_workspace_id = 9}, {})
                .error()
                .pointer,
            "/from_workspace_id");
  EXPECT_EQ(f.library->BeginTeach({.name = "r"}, bad).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(f.Count("teach_checkpoints"), 0);
}

TEST(TeachCheckpoint, DamagedCheckpointIsReportedNotLoaded) {
  LibraryFixture f;
  auto teach = f.library->BeginTeach({.name = "r"}, LtMap::Options{});
  ASSERT_TRUE(teach.has_value());
  ASSERT_TRUE(f.library->CheckpointTeach(*teach, test::TaughtMap({})));
  // Flip one byte of the blob: the route-file checksum catches it.
  f.db->connection().exec(
      "UPDATE teach_checkpoints SET map = CAST(substr(map, 1, 100) || "
      "x'ff' || substr(map, 102) AS BLOB)");

  auto loaded = f.library->LoadTeachCheckpoint(*teach);

  ASSERT_FALSE(loaded.has_value());
  EXPECT_EQ(loaded.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(loaded.error().message.find("damaged"), std::string::npos)
      << loaded.error().message;
}

// --- SIGKILL during checkpoints ------------------------------------------

constexpr int kKills = 50;
constexpr int kTeachViewframes = 12;

test::TeachSpec CrashSpec(int32_t seed) {
  return {
      .seed = seed, .viewframes = kTeachViewframes, .window = 120, .step = 20};
}

// Teaches route after route, checkpointing every viewframe and finishing
// each; acknowledges "C <teach> <seed> <viewframes>" after each checkpoint
// commit, "F <teach> <seed> <route>" after each finish.
[[noreturn]] void CheckpointWriter(RouteLibrary& library, test::Acks& acks,
                                   int first_seed) {
  for (int32_t seed = first_seed;; ++seed) {
    const std::string name = "teach " + std::to_string(seed);
    auto teach = library.BeginTeach({.name = name}, LtMap::Options{});
    if (!teach) acks.Fail(teach.error().message);
    IncrementalTeach t(CrashSpec(seed));
    for (int k = 1; k <= kTeachViewframes; ++k) {
      t.AddViewframe();
      if (auto ok = library.CheckpointTeach(*teach, t.map()); !ok) {
        acks.Fail(ok.error().message);
      }
      acks.Send("C " + std::to_string(*teach) + " " + std::to_string(seed) +
                " " + std::to_string(k));
    }
    t.map().FinishTeach();
    auto route = library.FinishTeach(*teach, t.map());
    if (!route) acks.Fail(route.error().message);
    acks.Send("F " + std::to_string(*teach) + " " + std::to_string(seed) + " " +
              std::to_string(*route));
  }
}

// The map of `seed` after `viewframes` viewframes (finished when asked).
LtMapSnapshot ExpectedMap(int32_t seed, int viewframes, bool finished) {
  IncrementalTeach t(CrashSpec(seed));
  for (int k = 0; k < viewframes; ++k) t.AddViewframe();
  if (finished) t.map().FinishTeach();
  return t.map().Snapshot();
}

struct AckedTeach {
  int32_t seed = 0;
  int viewframes = 0;  // last acknowledged checkpoint
  std::optional<int64_t> route_id;
};

TEST(TeachCheckpointCrash, SigkillDuringCheckpointsKeepsTheLastAcknowledged) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  { ASSERT_TRUE(Database::Open(path).has_value()); }
  std::mt19937 rng(20261214);
  std::map<int64_t, AckedTeach> acked;

  for (int kill = 0; kill < kKills; ++kill) {
    // 0..14 commits (some kills land in a finish), then 0..3 ms more.
    std::vector<std::string> lines;
    ASSERT_NO_FATAL_FAILURE(test::RunWriterAndKill(
        path,
        [kill](RouteLibrary& library, test::Acks& acks) {
          CheckpointWriter(library, acks, /*first_seed=*/1 + kill * 1000);
        },
        rng, /*max_acks=*/14, /*max_delay_us=*/3000, lines));
    for (const std::string& line : lines) {
      std::istringstream fields(line.substr(2));
      int64_t teach = 0;
      int64_t third = 0;
      AckedTeach& a = acked[(fields >> teach, teach)];
      fields >> a.seed >> third;
      if (line[0] == 'C') a.viewframes = static_cast<int>(third);
      if (line[0] == 'F') a.route_id = third;
    }
  }

  test::CrashedFile file;
  ASSERT_NO_FATAL_FAILURE(
      test::OpenCrashedFile(path, SQLite::OPEN_READONLY, file));
  int checkpoints_checked = 0;
  ASSERT_NO_FATAL_FAILURE(test::ExpectTeachCheckpointsExact(
      file, "teach %d",
      [](int32_t seed, int n) { return ExpectedMap(seed, n, false); },
      checkpoints_checked));
  for (const auto& [id, t] : file.teaches) {
    const int n = static_cast<int>(t.statistics.viewframe_count);
    const auto it = acked.find(id);
    const int acked_n = it == acked.end() ? 0 : it->second.viewframes;
    // At most one commit past the last acknowledgement (killed before the
    // report was written).
    EXPECT_GE(n, acked_n) << t.route.name;
    EXPECT_LE(n, acked_n + 1) << t.route.name;
  }
  int finished = 0;
  for (const auto& [teach, a] : acked) {
    if (a.route_id) {
      ++finished;
      EXPECT_FALSE(file.teaches.contains(teach));
      auto loaded = file.library->LoadRoute(*a.route_id);
      ASSERT_TRUE(loaded.has_value()) << loaded.error().message;
      EXPECT_TRUE(loaded->Snapshot() ==
                  ExpectedMap(a.seed, kTeachViewframes, true));
    } else if (a.viewframes > 0) {
      // Not acknowledged as finished: still a teach, or finished unreported.
      EXPECT_TRUE(
          file.teaches.contains(teach) ||
          file.route_by_name.contains("teach " + std::to_string(a.seed)))
          << "acknowledged teach " << teach << " lost";
    }
  }
  EXPECT_GE(checkpoints_checked, kKills / 2);
  std::printf("%d kills: %d interrupted teaches verified, %d finished\n",
              kKills, checkpoints_checked, finished);
}

}  // namespace
}  // namespace ltnav::db
