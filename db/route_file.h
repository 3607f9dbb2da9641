#pragma once

// The export format of one route: a single self-describing file,
// little-endian throughout.
//
//   magic       8 bytes  "LTNAVRTE"
//   version     u32      kRouteFileVersion
//   body_bytes  u64      length of the body
//   body                 name, length, creation time, LtMap parameters,
//                        nodes, viewframes, packed landmarks and track ids
//                        (the landmark_blobs format of db/internal/)
//   crc32       u32      CRC-32 (IEEE 802.3) of every byte before it
//
// Decoding checks the magic, the version, the length and the checksum before
// it reads the body, then rebuilds the map with LtMap::FromSnapshot, so a
// corrupt, truncated or foreign file is refused with the reason.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/lt_map_value.h"

namespace ltnav::db {

inline constexpr uint32_t kRouteFileVersion = 1;

struct RouteFile {
  std::string name;
  std::optional<double> length_m;
  int64_t created_unix_ms = 0;
  engine::LtMapSnapshot map;
};

std::vector<uint8_t> EncodeRouteFile(const RouteFile& route);

// kInvalidArgument naming what is wrong: not a route file (magic), a newer
// version, truncated or too long, checksum mismatch, or a broken map.
engine::Result<RouteFile> DecodeRouteFile(std::span<const uint8_t> bytes);

// The size EncodeRouteFile gives a route named with `name_bytes` bytes,
// as a linear function of its map's counts (track ids, teach state, not
// counted: a complete map has none). For pruning to a share of the
// exported size.
engine::MapByteCost RouteFileByteCost(std::size_t name_bytes);

// CRC-32 (IEEE 802.3, reflected, as zlib's crc32).
uint32_t Crc32(std::span<const uint8_t> bytes);

}  // namespace ltnav::db
