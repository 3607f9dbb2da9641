#include "db/route_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "db/route_library.h"
#include "tests/db/library_fixture.h"
#include "tests/db/route_maps.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

using engine::ErrorCode;
using engine::LtMap;
using test::TaughtMap;

struct Fixture : LibraryFixture {
  LtMap map = TaughtMap({.seed = 21, .finish = false});
  int64_t route_id = 0;
  std::string file = dir.File("route.ltnav");

  Fixture() {
    route_id =
        library->SaveRoute({.name = "dock to bay", .length_m = 12.5}, map)
            .value();
  }
  std::vector<uint8_t> ReadFile() {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in),
            std::istreambuf_iterator<char>()};
  }
  void WriteFile(const std::vector<uint8_t>& bytes) {
    std::ofstream(file, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  }
  // An import of the file must be refused and store nothing.
  void ExpectRefused(const std::string& reason) {
    const std::size_t before = library->ListRoutes()->size();
    auto imported = library->ImportRoute(file);
    ASSERT_FALSE(imported.has_value());
    EXPECT_EQ(imported.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(imported.error().message.find(reason), std::string::npos)
        << imported.error().message;
    EXPECT_EQ(library->ListRoutes()->size(), before);
  }
};

TEST(RouteFile, Crc32MatchesTheStandardCheckValue) {
  const std::string text = "123456789";

  const uint32_t crc =
      Crc32({reinterpret_cast<const uint8_t*>(text.data()), text.size()});

  EXPECT_EQ(crc, 0xCBF43926u);
}

TEST(RouteFile, ExportThenImportGivesAnExactCopy) {
  Fixture f;

  ASSERT_TRUE(f.library->ExportRoute(f.route_id, f.file).has_value());
  auto imported = f.library->ImportRoute(f.file);

  ASSERT_TRUE(imported.has_value()) << imported.error().message;
  EXPECT_NE(*imported, f.route_id);
  EXPECT_TRUE(f.library->LoadRoute(*imported)->Snapshot() == f.map.Snapshot());
  const RouteInfo info = f.library->GetRoute(*imported).value();
  EXPECT_EQ(info.name, "dock to bay");
  EXPECT_EQ(info.length_m, 12.5);
  EXPECT_FALSE(std::filesystem::exists(f.file + ".partial"));
}

TEST(RouteFile, ByteCostIsTheEncodedSizeAndAValuePrunedMapRoundTrips) {
  for (const bool value_pruned : {false, true}) {
    LtMap map = TaughtMap({.seed = 5, .viewframes = 30});
    const engine::MapByteCost cost =
        RouteFileByteCost(std::string("dock").size());
    if (value_pruned) {
      ASSERT_TRUE(engine::PruneByValue(map, cost.Of(map) * 4 / 10, cost));
    }
    const RouteFile route{"dock", 3.0, 1700000000000, map.Snapshot()};

    const std::vector<uint8_t> bytes = EncodeRouteFile(route);

    EXPECT_EQ(static_cast<int64_t>(bytes.size()), cost.Of(map)) << value_pruned;
    engine::Result<RouteFile> decoded = DecodeRouteFile(bytes);
    ASSERT_TRUE(decoded.has_value()) << decoded.error().message;
    EXPECT_EQ(decoded->map, route.map);
  }
}

// Thinned by value, and with viewframes merged by value pruning first.
TEST(RouteFile, AValuePrunedMapSavesLoadsExportsAndImportsExactly) {
  for (const bool merged : {false, true}) {
    Fixture f;
    LtMap pruned = TaughtMap({.seed = 6, .viewframes = 30});
    const int viewframes = pruned.viewframe_count();
    if (merged) {
      ASSERT_TRUE(
          engine::MergeViewframe(pruned, viewframes / 2, viewframes / 2 + 1));
      ASSERT_TRUE(engine::MergeViewframe(pruned, 2, 1));
      ASSERT_EQ(pruned.viewframe_count(), viewframes - 2);
    }
    ASSERT_TRUE(
        engine::PruneByValue(pruned, pruned.Memory().total_bytes() / 3));
    const int64_t id =
        f.library->SaveRoute({.name = "pruned by value"}, pruned).value();

    engine::Result<LtMap> loaded = f.library->LoadRoute(id);
    ASSERT_TRUE(loaded.has_value()) << loaded.error().message;
    EXPECT_EQ(loaded->Snapshot(), pruned.Snapshot()) << merged;
    ASSERT_TRUE(f.library->ExportRoute(id, f.file).has_value());
    engine::Result<int64_t> imported = f.library->ImportRoute(f.file);
    ASSERT_TRUE(imported.has_value()) << imported.error().message;
    EXPECT_EQ(f.library->LoadRoute(*imported)->Snapshot(), pruned.Snapshot())
        << merged;
  }
}

TEST(RouteFile, ExportOfAMissingRouteIsNotFound) {
  Fixture f;

  const auto exported = f.library->ExportRoute(f.route_id + 1, f.file);

  EXPECT_EQ(exported.error().code, ErrorCode::kNotFound);
  EXPECT_FALSE(std::filesystem::exists(f.file));
}

TEST(RouteFile, ImportRefusesEveryFlippedByte) {
  Fixture f;
  ASSERT_TRUE(f.library->ExportRoute(f.route_id, f.file).has_value());
  const std::vector<uint8_t> good = f.ReadFile();

  // Every 97th byte, the header's and the trailer's included.
  for (std::size_t i = 0; i < good.size(); i += (i < 24 ? 1 : 97)) {
    std::vector<uint8_t> bad = good;
    bad[i] ^= 0x10;
    auto decoded = DecodeRouteFile(bad);
    ASSERT_FALSE(decoded.has_value()) << "byte " << i;
  }
  std::vector<uint8_t> bad = good;
  bad.back() ^= 0x01;
  f.WriteFile(bad);
  f.ExpectRefused("checksum mismatch");
}

TEST(RouteFile, ImportRefusesACorruptBodyNamingTheChecksum) {
  Fixture f;
  ASSERT_TRUE(f.library->ExportRoute(f.route_id, f.file).has_value());
  std::vector<uint8_t> bytes = f.ReadFile();
  bytes[bytes.size() / 2] ^= 0x01;
  f.WriteFile(bytes);

  f.ExpectRefused("checksum mismatch");
}

TEST(RouteFile, ImportRefusesATruncatedFile) {
  Fixture f;
  ASSERT_TRUE(f.library->ExportRoute(f.route_id, f.file).has_value());
  const std::vector<uint8_t> whole = f.ReadFile();
  ASSERT_GT(whole.size(), 100u);
  f.WriteFile(std::vector<uint8_t>(
      whole.begin(), whole.end() - 100));  // the last 100 bytes lost

  f.ExpectRefused("truncated");
}

TEST(RouteFile, ImportRefusesAForeignFile) {
  Fixture f;
  // The database itself is a real file that is not a route export.
  std::filesystem::copy_file(f.dir.File("ltnav.db"), f.file);

  f.ExpectRefused("not an ltnav route file");
}

TEST(RouteFile, ImportRefusesAnotherFormatVersionEvenWithAValidChecksum) {
  Fixture f;
  ASSERT_TRUE(f.library->ExportRoute(f.route_id, f.file).has_value());
  std::vector<uint8_t> bytes = f.ReadFile();
  bytes[8] = 2;  // version, little-endian u32 after the magic
  const uint32_t crc = Crc32({bytes.data(), bytes.size() - 4});
  for (int i = 0; i < 4; ++i) {
    bytes[bytes.size() - 4 + static_cast<std::size_t>(i)] =
        static_cast<uint8_t>(crc >> (8 * i));
  }
  f.WriteFile(bytes);

  f.ExpectRefused("format version 2");
}

TEST(RouteFile, ImportRefusesAMissingFile) {
  Fixture f;

  f.ExpectRefused("cannot read route file");
}

}  // namespace
}  // namespace ltnav::db
