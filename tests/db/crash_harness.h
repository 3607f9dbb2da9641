#pragma once

// The shape shared by the db crash tests (route_crash_test,
// teach_checkpoint_test, power_loss_test): a writer acknowledges each commit,
// the writer dies at a random moment (SIGKILL of a forked child, or a
// simulated power cut), and the file left behind must pass integrity_check,
// hold no half-written route and hold every acknowledged item exactly.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "db/database.h"
#include "db/route_library.h"
#include "engine/ltmap/lt_map.h"
#include "tests/db/route_maps.h"

namespace ltnav::test {

// The route of seed `seed` that the route writers save ("seed <seed>").
TeachSpec CrashRouteSpec(int32_t seed);

// A route the writer acknowledged: saved from CrashRouteSpec(seed), and
// pruned by one level when `pruned`.
struct AckedRoute {
  int32_t seed = 0;
  bool pruned = false;
};
using AckedRoutes = std::map<int64_t, AckedRoute>;  // by route id

// The snapshots a route of a seed must load as (computed once a seed).
class RouteExpectations {
 public:
  const engine::LtMapSnapshot& Saved(int32_t seed);
  // Saved(seed) pruned by one level.
  engine::LtMapSnapshot Pruned(int32_t seed);

 private:
  std::map<int32_t, engine::LtMapSnapshot> saved_;
};

// --- the writer child ------------------------------------------------------

// In the writer child: acknowledges commits to the test, one line each.
class Acks {
 public:
  explicit Acks(int fd) : fd_(fd) {}
  // Sends `line`; exits the child (3) when the test is gone.
  void Send(const std::string& line);
  // Sends "E <message>" and exits the child (1).
  [[noreturn]] void Fail(const std::string& message);

 private:
  int fd_;
};

// Writes commit after commit on `library` (its own connection, opened in the
// child), acknowledging each on `acks`, until killed.
using Writer = std::function<void(db::RouteLibrary& library, Acks& acks)>;

// Forks a child that opens `path` and runs `writer`; waits for a random
// 0..max_acks acknowledgements, then a random 0..max_delay_us microseconds
// more (drawn from `rng` in that order), SIGKILLs the child and stores every
// line it acknowledged in `lines`. A fatal failure when the child ended by
// itself or acknowledged an error ("E ..."); call with
// ASSERT_NO_FATAL_FAILURE.
void RunWriterAndKill(const std::string& path, const Writer& writer,
                      std::mt19937& rng, int max_acks, int max_delay_us,
                      std::vector<std::string>& lines);

// --- the file left behind --------------------------------------------------

// The library on a crashed file, with what it lists.
struct CrashedFile {
  std::unique_ptr<db::Database> db;
  std::unique_ptr<db::RouteLibrary> library;
  std::map<int64_t, db::RouteInfo> routes;         // listed routes, by id
  std::map<std::string, int64_t> route_by_name;    // the same, by name
  std::map<int64_t, db::TeachCheckpoint> teaches;  // interrupted, by id
};

// Checks the file as SQLite sees it (opened with `open_flags`):
// integrity_check ok, and no row of a half-written route (a route without
// its current version, a version without its landmarks, nodes or
// viewframes). Then opens the library on it and lists its routes and
// interrupted teaches into `file`. Call with ASSERT_NO_FATAL_FAILURE.
void OpenCrashedFile(const std::string& path, int open_flags,
                     CrashedFile& file);

// Every acknowledged route is listed (at version 2 when its prune was
// acknowledged); every listed route, named "seed <seed>", has at most two
// versions, its current one the last, version 1 exactly the saved map and
// version 2 exactly the pruned one. Adds the routes checked to `checked`.
void ExpectRoutesExact(CrashedFile& file, const AckedRoutes& acked,
                       RouteExpectations& expected, int& checked);

// Every interrupted teach, named after `name_format` (one %d: its seed), is
// not also a route and loads exactly as expected(seed, viewframes) of its
// checkpoint. Adds the checkpoints checked to `checked`.
void ExpectTeachCheckpointsExact(
    CrashedFile& file, const char* name_format,
    const std::function<engine::LtMapSnapshot(int32_t seed, int viewframes)>&
        expected,
    int& checked);

}  // namespace ltnav::test
