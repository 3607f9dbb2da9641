// `ltnav bench db [--json]`: the route library on real SQLite files in a
// scratch folder : save and load of a ~10,000-landmark
// route, file bytes per landmark, listing 1,000 routes. Prints; asserts
// nothing. Timings are medians of kRepeats runs (the machine is shared).

#include "server/cli/bench_db.h"

#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "db/database.h"
#include "db/route_library.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/synthetic_route.h"
#include "server/cli/flags.h"

namespace ltnav::server {
namespace {

using engine::LtMap;

constexpr int kRepeats = 5;
constexpr int kListedRoutes = 1000;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now() - start)
      .count();
}

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// About 10,000 stored landmarks (the target size).
engine::SyntheticRouteOptions TenThousandLandmarkRoute() {
  engine::SyntheticRouteOptions o;
  o.length_m = 55.0;
  o.landmark_count = 3000;
  o.max_distance_m = 30.0;
  o.seed = 8;
  return o;
}

// Removes the scratch folder however the benchmark ends.
struct ScratchDir {
  std::string path;
  ScratchDir() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "ltnav-bench-db-XXXXXX")
            .string();
    if (mkdtemp(pattern.data()) != nullptr) path = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

struct Figures {
  double save_ms = 0;
  double load_ms = 0;
  double list_1000_ms = 0;
  double file_bytes_per_landmark = 0;
  double checkpoint_ms = 0;  // one teach checkpoint of the same map
};

int Fail(const std::string& what, const engine::Error& error) {
  std::fprintf(stderr, "ltnav bench db: %s: %s\n", what.c_str(),
               error.message.c_str());
  return 1;
}

int Run(std::FILE* out, const std::string& dir, Figures& figures) {
  const engine::Result<LtMap> map = engine::TeachSyntheticRoute(
      engine::MakeSyntheticRoute(TenThousandLandmarkRoute()), {});
  if (!map) return Fail("teach", map.error());
  const engine::MemoryUsage usage = map->Memory();
  std::fprintf(
      out, "route: %lld landmarks, %lld nodes, %lld viewframes, height %d\n",
      static_cast<long long>(usage.landmark_count),
      static_cast<long long>(usage.node_count),
      static_cast<long long>(usage.viewframe_count), map->height());

  // One route alone in a file: its size against the 72-byte payload.
  {
    const std::string path = dir + "/one.db";
    auto db = db::Database::Open(path);
    if (!db) return Fail("open", db.error());
    db::RouteLibrary library(**db, NowUnixMs);
    const auto start = std::chrono::steady_clock::now();
    auto id = library.SaveRoute({.name = "bench"}, *map);
    const double first_save_ms = MillisecondsSince(start);
    if (!id) return Fail("save", id.error());
    if (auto done = (*db)->Checkpoint(); !done) {
      return Fail("checkpoint", done.error());
    }
    const auto bytes = std::filesystem::file_size(path);
    figures.file_bytes_per_landmark =
        static_cast<double>(bytes) / static_cast<double>(usage.landmark_count);
    std::fprintf(
        out,
        "file with one route: %llu bytes, %.2f per landmark (payload 72, "
        "x%.3f); first save %.2f ms\n",
        static_cast<unsigned long long>(bytes), figures.file_bytes_per_landmark,
        figures.file_bytes_per_landmark / 72.0, first_save_ms);
  }

  const std::string path = dir + "/ltnav.db";
  auto db = db::Database::Open(path);
  if (!db) return Fail("open", db.error());
  db::RouteLibrary library(**db, NowUnixMs);
  std::vector<double> save_ms, load_ms;
  int64_t id = 0;
  for (int r = 0; r < kRepeats; ++r) {
    auto start = std::chrono::steady_clock::now();
    auto saved = library.SaveRoute({.name = "bench"}, *map);
    save_ms.push_back(MillisecondsSince(start));
    if (!saved) return Fail("save", saved.error());
    id = *saved;
  }
  for (int r = 0; r < kRepeats; ++r) {
    auto start = std::chrono::steady_clock::now();
    auto loaded = library.LoadRoute(id);
    load_ms.push_back(MillisecondsSince(start));
    if (!loaded) return Fail("load", loaded.error());
    if (!(loaded->Snapshot() == map->Snapshot())) {
      std::fprintf(stderr, "ltnav bench db: loaded route differs\n");
      return 1;
    }
  }
  // A teach checkpoint of the same map, replacing the previous one (what a
  // teach writes after every viewframe).
  auto teach = library.BeginTeach({.name = "bench teach"}, map->options());
  if (!teach) return Fail("begin teach", teach.error());
  std::vector<double> checkpoint_ms;
  for (int r = 0; r < kRepeats + 1; ++r) {
    auto start = std::chrono::steady_clock::now();
    auto written = library.CheckpointTeach(*teach, *map);
    if (r > 0) checkpoint_ms.push_back(MillisecondsSince(start));
    if (!written) return Fail("checkpoint teach", written.error());
  }
  if (auto discarded = library.DiscardTeach(*teach); !discarded) {
    return Fail("discard teach", discarded.error());
  }
  figures.checkpoint_ms = Median(checkpoint_ms);
  std::fprintf(out,
               "teach checkpoint (replaces the previous one): %.2f ms "
               "(median of %d)\n",
               figures.checkpoint_ms, kRepeats);
  figures.save_ms = Median(save_ms);
  figures.load_ms = Median(load_ms);
  std::fprintf(out,
               "save (BEGIN IMMEDIATE .. COMMIT, synchronous=FULL): %.2f ms, "
               "load: %.2f ms (medians of %d)\n",
               figures.save_ms, figures.load_ms, kRepeats);

  // Small routes up to kListedRoutes in all, then list them.
  const engine::Result<LtMap> tiny = engine::TeachSyntheticRoute(
      engine::MakeSyntheticRoute({.length_m = 2.0, .landmark_count = 200}), {});
  if (!tiny) return Fail("teach", tiny.error());
  const auto fill_start = std::chrono::steady_clock::now();
  for (int i = kRepeats; i < kListedRoutes; ++i) {
    auto saved =
        library.SaveRoute({.name = "route " + std::to_string(i)}, *tiny);
    if (!saved) return Fail("save", saved.error());
  }
  const double fill_ms = MillisecondsSince(fill_start);
  std::vector<double> list_ms;
  std::size_t listed = 0;
  for (int r = 0; r < kRepeats; ++r) {
    auto start = std::chrono::steady_clock::now();
    auto routes = library.ListRoutes();
    list_ms.push_back(MillisecondsSince(start));
    if (!routes) return Fail("list", routes.error());
    listed = routes->size();
  }
  figures.list_1000_ms = Median(list_ms);
  std::fprintf(out,
               "list %zu routes with statistics: %.2f ms (median of %d); "
               "saving %d small routes took %.0f ms (%.2f ms each)\n",
               listed, figures.list_1000_ms, kRepeats, kListedRoutes - kRepeats,
               fill_ms, fill_ms / (kListedRoutes - kRepeats));
  return 0;
}

}  // namespace

int BenchDb(const std::vector<std::string>& args) {
  bool json = false;
  Flags flags("ltnav bench db",
              "usage: ltnav bench db [--json]\n"
              "Route library on SQLite files in a scratch folder: save\n"
              "and load of a ~10,000-landmark route, file bytes per\n"
              "landmark, listing 1,000 routes; --json prints one JSON\n"
              "object on stdout (the text report on stderr).\n");
  flags.Switch("--json", json);
  if (const std::optional<int> code = flags.Parse(args)) return *code;
  ScratchDir dir;
  if (dir.path.empty()) {
    std::cerr << "ltnav bench db: cannot create a scratch folder\n";
    return 1;
  }
  Figures figures;
  // With --json, stdout holds the JSON object only.
  if (const int code = Run(json ? stderr : stdout, dir.path, figures);
      code != 0)
    return code;
  if (json) {
    std::printf(
        "{\"save_ms\": %.3f, \"load_ms\": %.3f, \"list_1000_ms\": %.3f, "
        "\"file_bytes_per_landmark\": %.3f, \"checkpoint_ms\": %.3f}\n",
        figures.save_ms, figures.load_ms, figures.list_1000_ms,
        figures.file_bytes_per_landmark, figures.checkpoint_ms);
  }
  return 0;
}

}  // namespace ltnav::server
