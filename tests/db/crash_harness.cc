#include "tests/db/crash_harness.h"

#include <SQLiteCpp/SQLiteCpp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <thread>

namespace ltnav::test {

using db::Database;
using db::RouteInfo;
using db::RouteLibrary;
using db::TeachCheckpoint;
using engine::LtMap;
using engine::LtMapSnapshot;

TeachSpec CrashRouteSpec(int32_t seed) {
  return {.seed = seed, .viewframes = 10, .window = 40, .step = 8};
}

const LtMapSnapshot& RouteExpectations::Saved(int32_t seed) {
  auto it = saved_.find(seed);
  if (it == saved_.end()) {
    it = saved_.emplace(seed, TaughtMap(CrashRouteSpec(seed)).Snapshot()).first;
  }
  return it->second;
}

LtMapSnapshot RouteExpectations::Pruned(int32_t seed) {
  LtMap map = LtMap::FromSnapshot(Saved(seed)).value();
  EXPECT_TRUE(map.PruneLevels(1).has_value());
  return map.Snapshot();
}

void Acks::Send(const std::string& line) {
  const std::string text = line + "\n";
  if (write(fd_, text.data(), text.size()) < 0) _exit(3);
}

void Acks::Fail(const std::string& message) {
  Send("E " + message);
  _exit(1);
}

namespace {

// The writer child: its own connection (never one across fork), a clock
// that ticks 1 ms a reading. Never returns.
[[noreturn]] void RunWriterChild(const std::string& path, const Writer& writer,
                                 int fd) {
  Acks acks(fd);
  auto db = Database::Open(path);
  if (!db) acks.Fail(db.error().message);
  int64_t clock_ms = 0;
  RouteLibrary library(**db, [&clock_ms] { return ++clock_ms; });
  writer(library, acks);
  _exit(2);  // a writer writes until it is killed
}

}  // namespace

void RunWriterAndKill(const std::string& path, const Writer& writer,
                      std::mt19937& rng, int max_acks, int max_delay_us,
                      std::vector<std::string>& lines) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fds[0]);
    RunWriterChild(path, writer, fds[1]);
  }
  close(fds[1]);
  // The kill lands at a random point of a commit, between two, or in the
  // start-up.
  const int wait_acks = std::uniform_int_distribution<int>(0, max_acks)(rng);
  const int delay_us = std::uniform_int_distribution<int>(0, max_delay_us)(rng);
  std::string buffer;
  auto count = [&buffer] {
    return static_cast<int>(std::count(buffer.begin(), buffer.end(), '\n'));
  };
  char chunk[256];
  while (count() < wait_acks) {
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

  lines.clear();
  std::istringstream in(buffer);
  for (std::string line; std::getline(in, line);) {
    ASSERT_NE(line[0], 'E') << line;
    lines.push_back(line);
  }
}

void OpenCrashedFile(const std::string& path, int open_flags,
                     CrashedFile& file) {
  {
    SQLite::Database raw(path, open_flags);
    ASSERT_EQ(raw.execAndGet("PRAGMA integrity_check").getString(), "ok");
    // A power cut before the schema's first sync leaves no tables (and
    // nothing acknowledged): no rows to check.
    const bool has_schema = raw.execAndGet(
                                   "SELECT count(*) FROM sqlite_master WHERE "
                                   "type = 'table' AND name = 'routes'")
                                .getInt() == 1;
    if (has_schema) {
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
  }
  auto db = Database::Open(path);
  ASSERT_TRUE(db.has_value()) << db.error().message;
  file.db = std::move(db).value();
  file.library =
      std::make_unique<RouteLibrary>(*file.db, [] { return int64_t{0}; });
  auto routes = file.library->ListRoutes();
  ASSERT_TRUE(routes.has_value()) << routes.error().message;
  for (const RouteInfo& r : *routes) {
    file.routes.emplace(r.id, r);
    file.route_by_name[r.name] = r.id;
  }
  auto teaches = file.library->ListInterruptedTeaches();
  ASSERT_TRUE(teaches.has_value()) << teaches.error().message;
  for (const TeachCheckpoint& t : *teaches) file.teaches.emplace(t.id, t);
}

void ExpectRoutesExact(CrashedFile& file, const AckedRoutes& acked,
                       RouteExpectations& expected, int& checked) {
  for (const auto& [id, ack] : acked) {
    ASSERT_TRUE(file.routes.contains(id))
        << "acknowledged route " << id << " lost";
    if (ack.pruned) {
      EXPECT_EQ(file.routes.at(id).current_version, 2) << "route " << id;
    }
  }
  RouteLibrary& library = *file.library;
  for (const auto& [id, info] : file.routes) {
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
    ++checked;
  }
}

void ExpectTeachCheckpointsExact(
    CrashedFile& file, const char* name_format,
    const std::function<LtMapSnapshot(int32_t seed, int viewframes)>& expected,
    int& checked) {
  for (const auto& [id, t] : file.teaches) {
    int32_t seed = 0;
    ASSERT_EQ(std::sscanf(t.route.name.c_str(), name_format, &seed), 1);
    // A teach is either interrupted or a route, never both.
    EXPECT_FALSE(file.route_by_name.contains(t.route.name)) << t.route.name;
    const int n = static_cast<int>(t.statistics.viewframe_count);
    auto loaded = file.library->LoadTeachCheckpoint(id);
    ASSERT_TRUE(loaded.has_value()) << loaded.error().message;
    EXPECT_TRUE(loaded->Snapshot() == expected(seed, n))
        << t.route.name << " at " << n << " viewframes";
    ++checked;
  }
}

}  // namespace ltnav::test
