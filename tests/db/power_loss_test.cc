// Power loss during saves and prunes (#8 leftovers), simulated with
// an SQLite VFS shim: it passes every call to the real (unix) VFS and keeps,
// for the database and its WAL, the content as of the last xSync (what a
// disk holds for sure) plus the writes since (what it may or may not hold).
// At random writes and syncs it records a "power cut" image: the synced
// content with each later write applied or not, at random, and a write torn
// at a 512-byte sector when applied partly. Every image must open with
// integrity_check ok and hold every route acknowledged before the cut,
// exactly, and no route half-written; the same for teach checkpoints.

#include <SQLiteCpp/SQLiteCpp.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "db/database.h"
#include "db/route_library.h"
#include "tests/db/crash_harness.h"
#include "tests/db/route_maps.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

using engine::LtMap;
using engine::LtMapSnapshot;
using engine::Result;

constexpr int kSectorBytes = 512;

struct PendingWrite {
  int64_t offset = 0;
  std::string bytes;  // empty with truncate_to >= 0: a truncation
  int64_t truncate_to = -1;
};

// What the disk holds of one file.
struct FileState {
  std::string synced;
  std::vector<PendingWrite> pending;
};

// A teach checkpoint acknowledged: teach id -> (seed, viewframes).
using TeachAcks = std::map<int64_t, std::pair<int32_t, int>>;

struct CutImage {
  std::string dir;
  test::AckedRoutes acknowledged;
  TeachAcks teaches;
};

// The shim's global state: SQLite calls the VFS through C function
// pointers, and the test runs on one thread.
struct Simulation {
  sqlite3_vfs* real = nullptr;
  sqlite3_vfs vfs{};
  std::map<std::string, FileState> files;  // database and WAL, by path
  std::mt19937 rng{20261215};
  double cut_probability = 0.0;
  std::string image_root;
  test::AckedRoutes acknowledged;  // updated by the driver
  TeachAcks teaches;               // updated by the driver
  std::vector<CutImage> images;
};
Simulation* g_sim = nullptr;

struct ShimFile {
  sqlite3_file base;
  const char* path;  // SQLite keeps the name alive while the file is open
  bool tracked;
  sqlite3_file* real() { return reinterpret_cast<sqlite3_file*>(this + 1); }
};

ShimFile* Shim(sqlite3_file* f) { return reinterpret_cast<ShimFile*>(f); }

std::string ReadAll(sqlite3_file* real) {
  sqlite3_int64 size = 0;
  if (real->pMethods->xFileSize(real, &size) != SQLITE_OK) return {};
  std::string out(static_cast<std::size_t>(size), '\0');
  if (size > 0)
    real->pMethods->xRead(real, out.data(), static_cast<int>(size), 0);
  return out;
}

void Apply(const PendingWrite& w, std::string& content, std::size_t length) {
  if (w.truncate_to >= 0) {
    content.resize(static_cast<std::size_t>(w.truncate_to));
    return;
  }
  const std::size_t end = static_cast<std::size_t>(w.offset) + length;
  if (content.size() < end) content.resize(end, '\0');
  std::memcpy(content.data() + w.offset, w.bytes.data(), length);
}

// Writes the image a power cut now would leave.
void RecordCut() {
  Simulation& s = *g_sim;
  const std::string dir =
      s.image_root + "/cut" + std::to_string(s.images.size());
  std::filesystem::create_directories(dir);
  for (const auto& [path, state] : s.files) {
    std::string content = state.synced;
    for (const PendingWrite& w : state.pending) {
      const int choice = std::uniform_int_distribution<int>(0, 3)(s.rng);
      if (choice == 0) continue;  // never reached the disk
      std::size_t length = w.bytes.size();
      if (choice == 1 && length > kSectorBytes) {  // torn at a sector
        const std::size_t sectors = length / kSectorBytes;
        length = kSectorBytes * std::uniform_int_distribution<std::size_t>(
                                    0, sectors - 1)(s.rng);
      }
      Apply(w, content, length);
    }
    const std::string name = std::filesystem::path(path).filename().string();
    std::ofstream(dir + "/" + name, std::ios::binary)
        .write(content.data(), static_cast<std::streamsize>(content.size()));
  }
  s.images.push_back({dir, s.acknowledged, s.teaches});
}

void MaybeCut() {
  if (std::bernoulli_distribution(g_sim->cut_probability)(g_sim->rng)) {
    RecordCut();
  }
}

int ShimClose(sqlite3_file* f) {
  const int rc = Shim(f)->real()->pMethods->xClose(Shim(f)->real());
  return rc;
}
int ShimRead(sqlite3_file* f, void* data, int amount, sqlite3_int64 offset) {
  return Shim(f)->real()->pMethods->xRead(Shim(f)->real(), data, amount,
                                          offset);
}
int ShimWrite(sqlite3_file* f, const void* data, int amount,
              sqlite3_int64 offset) {
  ShimFile* shim = Shim(f);
  if (shim->tracked) {
    MaybeCut();
    g_sim->files[shim->path].pending.push_back(
        {offset,
         std::string(static_cast<const char*>(data),
                     static_cast<std::size_t>(amount)),
         -1});
  }
  return shim->real()->pMethods->xWrite(shim->real(), data, amount, offset);
}
int ShimTruncate(sqlite3_file* f, sqlite3_int64 size) {
  ShimFile* shim = Shim(f);
  if (shim->tracked) g_sim->files[shim->path].pending.push_back({0, {}, size});
  return shim->real()->pMethods->xTruncate(shim->real(), size);
}
int ShimSync(sqlite3_file* f, int flags) {
  ShimFile* shim = Shim(f);
  if (shim->tracked) MaybeCut();
  const int rc = shim->real()->pMethods->xSync(shim->real(), flags);
  if (shim->tracked && rc == SQLITE_OK) {
    FileState& state = g_sim->files[shim->path];
    state.synced = ReadAll(shim->real());
    state.pending.clear();
  }
  return rc;
}
int ShimFileSize(sqlite3_file* f, sqlite3_int64* size) {
  return Shim(f)->real()->pMethods->xFileSize(Shim(f)->real(), size);
}
int ShimLock(sqlite3_file* f, int level) {
  return Shim(f)->real()->pMethods->xLock(Shim(f)->real(), level);
}
int ShimUnlock(sqlite3_file* f, int level) {
  return Shim(f)->real()->pMethods->xUnlock(Shim(f)->real(), level);
}
int ShimCheckReservedLock(sqlite3_file* f, int* out) {
  return Shim(f)->real()->pMethods->xCheckReservedLock(Shim(f)->real(), out);
}
int ShimFileControl(sqlite3_file* f, int op, void* arg) {
  return Shim(f)->real()->pMethods->xFileControl(Shim(f)->real(), op, arg);
}
int ShimSectorSize(sqlite3_file* f) {
  return Shim(f)->real()->pMethods->xSectorSize(Shim(f)->real());
}
int ShimDeviceCharacteristics(sqlite3_file* f) {
  return Shim(f)->real()->pMethods->xDeviceCharacteristics(Shim(f)->real());
}
int ShimShmMap(sqlite3_file* f, int region, int size, int extend,
               void volatile** out) {
  return Shim(f)->real()->pMethods->xShmMap(Shim(f)->real(), region, size,
                                            extend, out);
}
int ShimShmLock(sqlite3_file* f, int offset, int n, int flags) {
  return Shim(f)->real()->pMethods->xShmLock(Shim(f)->real(), offset, n, flags);
}
void ShimShmBarrier(sqlite3_file* f) {
  Shim(f)->real()->pMethods->xShmBarrier(Shim(f)->real());
}
int ShimShmUnmap(sqlite3_file* f, int delete_flag) {
  return Shim(f)->real()->pMethods->xShmUnmap(Shim(f)->real(), delete_flag);
}

const sqlite3_io_methods kShimMethods = {
    2,  // no xFetch/xUnfetch: memory-mapped I/O stays off
    ShimClose,
    ShimRead,
    ShimWrite,
    ShimTruncate,
    ShimSync,
    ShimFileSize,
    ShimLock,
    ShimUnlock,
    ShimCheckReservedLock,
    ShimFileControl,
    ShimSectorSize,
    ShimDeviceCharacteristics,
    ShimShmMap,
    ShimShmLock,
    ShimShmBarrier,
    ShimShmUnmap,
    nullptr,
    nullptr};

int ShimOpen(sqlite3_vfs*, sqlite3_filename name, sqlite3_file* f, int flags,
             int* out_flags) {
  ShimFile* shim = Shim(f);
  shim->path = name;
  shim->tracked =
      name != nullptr && (flags & (SQLITE_OPEN_MAIN_DB | SQLITE_OPEN_WAL)) != 0;
  const int rc =
      g_sim->real->xOpen(g_sim->real, name, shim->real(), flags, out_flags);
  if (rc != SQLITE_OK) {
    shim->base.pMethods = nullptr;
    return rc;
  }
  shim->base.pMethods = &kShimMethods;
  if (shim->tracked && !g_sim->files.contains(name)) {
    // What is there at first open was written by earlier, closed
    // connections: on the disk.
    g_sim->files[name].synced = ReadAll(shim->real());
  }
  return rc;
}
int ShimDelete(sqlite3_vfs*, const char* name, int sync_dir) {
  g_sim->files.erase(name);
  return g_sim->real->xDelete(g_sim->real, name, sync_dir);
}
int ShimAccess(sqlite3_vfs*, const char* name, int flags, int* out) {
  return g_sim->real->xAccess(g_sim->real, name, flags, out);
}
int ShimFullPathname(sqlite3_vfs*, const char* name, int n, char* out) {
  return g_sim->real->xFullPathname(g_sim->real, name, n, out);
}
int ShimRandomness(sqlite3_vfs*, int n, char* out) {
  return g_sim->real->xRandomness(g_sim->real, n, out);
}
int ShimSleep(sqlite3_vfs*, int us) {
  return g_sim->real->xSleep(g_sim->real, us);
}
int ShimCurrentTime(sqlite3_vfs*, double* out) {
  return g_sim->real->xCurrentTime(g_sim->real, out);
}
int ShimGetLastError(sqlite3_vfs*, int n, char* out) {
  return g_sim->real->xGetLastError(g_sim->real, n, out);
}
int ShimCurrentTimeInt64(sqlite3_vfs*, sqlite3_int64* out) {
  return g_sim->real->xCurrentTimeInt64(g_sim->real, out);
}

// Registers the shim as the default VFS for the object's lifetime.
class PowerLossVfs {
 public:
  explicit PowerLossVfs(Simulation& sim) {
    g_sim = &sim;
    sim.real = sqlite3_vfs_find(nullptr);
    sqlite3_vfs& v = sim.vfs;
    v.iVersion = 2;
    v.szOsFile = static_cast<int>(sizeof(ShimFile)) + sim.real->szOsFile;
    v.mxPathname = sim.real->mxPathname;
    v.zName = "ltnav-power-loss";
    v.xOpen = ShimOpen;
    v.xDelete = ShimDelete;
    v.xAccess = ShimAccess;
    v.xFullPathname = ShimFullPathname;
    v.xRandomness = ShimRandomness;
    v.xSleep = ShimSleep;
    v.xCurrentTime = ShimCurrentTime;
    v.xGetLastError = ShimGetLastError;
    v.xCurrentTimeInt64 = ShimCurrentTimeInt64;
    sqlite3_vfs_register(&v, /*makeDflt=*/1);
  }
  ~PowerLossVfs() {
    sqlite3_vfs_unregister(&g_sim->vfs);
    sqlite3_vfs_register(g_sim->real, /*makeDflt=*/1);
    g_sim = nullptr;
  }
};

// The teach of test::CrashRouteSpec(seed) after `viewframes`, unfinished (a
// checkpoint).
LtMap PartialMap(int32_t seed, int viewframes) {
  if (viewframes == 0) return LtMap::Create(LtMap::Options{}).value();
  test::TeachSpec spec = test::CrashRouteSpec(seed);
  spec.viewframes = viewframes;
  spec.finish = false;
  return test::TaughtMap(spec);
}

TEST(RouteLibraryPowerLoss, EveryCutImageHoldsEveryAcknowledgedRouteExactly) {
  test::TempDir dir;
  Simulation sim;
  sim.image_root = dir.File("cuts");
  sim.cut_probability = 0.08;
  constexpr int kRoutes = 30;
  {
    PowerLossVfs vfs(sim);
    auto db = Database::Open(dir.File("ltnav.db"));
    ASSERT_TRUE(db.has_value()) << db.error().message;
    // Checkpoints often, so cuts also land while pages move into the file.
    (*db)->connection().exec("PRAGMA wal_autocheckpoint = 16");
    int64_t clock_ms = 0;
    RouteLibrary library(**db, [&clock_ms] { return ++clock_ms; });
    for (int32_t seed = 1; seed <= kRoutes; ++seed) {
      const std::string name = "seed " + std::to_string(seed);
      Result<int64_t> id = engine::NotFound("not saved");
      if (seed % 2 == 1) {
        id = library.SaveRoute({.name = name},
                               test::TaughtMap(test::CrashRouteSpec(seed)));
      } else {
        // Taught with checkpoints at 5 and 10 viewframes, then finished.
        auto teach = library.BeginTeach({.name = name}, LtMap::Options{});
        ASSERT_TRUE(teach.has_value()) << teach.error().message;
        sim.teaches[*teach] = {seed, 0};
        for (int viewframes : {5, 10}) {
          ASSERT_TRUE(
              library.CheckpointTeach(*teach, PartialMap(seed, viewframes)));
          sim.teaches[*teach].second = viewframes;
        }
        id = library.FinishTeach(*teach,
                                 test::TaughtMap(test::CrashRouteSpec(seed)));
        if (id) sim.teaches.erase(*teach);
      }
      ASSERT_TRUE(id.has_value()) << id.error().message;
      sim.acknowledged[*id] = {.seed = seed, .pruned = false};
      if (seed % 3 == 0) {
        ASSERT_TRUE(library.PruneLevels(*id, 1).has_value());
        sim.acknowledged[*id].pruned = true;
      }
    }
  }
  ASSERT_GE(sim.images.size(), 20u);

  test::RouteExpectations expected;
  int routes_checked = 0;
  int teaches_checked = 0;
  for (const CutImage& image : sim.images) {
    SCOPED_TRACE(image.dir);
    const std::string path = image.dir + "/ltnav.db";
    if (!std::filesystem::exists(path)) {
      // Cut before the file's first sync: nothing was acknowledged.
      EXPECT_TRUE(image.acknowledged.empty());
      continue;
    }
    test::CrashedFile file;
    ASSERT_NO_FATAL_FAILURE(
        test::OpenCrashedFile(path, SQLite::OPEN_READWRITE, file));
    ASSERT_NO_FATAL_FAILURE(test::ExpectRoutesExact(file, image.acknowledged,
                                                    expected, routes_checked));
    // Every acknowledged teach checkpoint is there (or its teach finished),
    // exactly; a teach is never both interrupted and a route.
    ASSERT_NO_FATAL_FAILURE(test::ExpectTeachCheckpointsExact(
        file, "seed %d",
        [](int32_t seed, int n) { return PartialMap(seed, n).Snapshot(); },
        teaches_checked));
    for (const auto& [teach, ack] : image.teaches) {
      const std::string name = "seed " + std::to_string(ack.first);
      if (file.teaches.contains(teach)) {
        EXPECT_GE(file.teaches.at(teach).statistics.viewframe_count, ack.second)
            << name;
      } else {
        EXPECT_TRUE(file.route_by_name.contains(name))
            << "acknowledged teach " << teach << " lost";
      }
    }
  }
  std::printf(
      "%zu power-cut images, %d routes and %d teach checkpoints checked\n",
      sim.images.size(), routes_checked, teaches_checked);
}

}  // namespace
}  // namespace ltnav::db
