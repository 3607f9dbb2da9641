#include "db/route_file.h"

#include <array>
#include <bit>
#include <cstring>

#include "db/internal/map_codec.h"

namespace ltnav::db {
namespace {

constexpr char kMagic[8] = {'L', 'T', 'N', 'A', 'V', 'R', 'T', 'E'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 8;
constexpr std::size_t kTrailerBytes = 4;

class Writer {
 public:
  void U8(uint8_t v) { out_.push_back(v); }
  void U32(uint32_t v) {
    for (int i = 0; i < 4; ++i)
      out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void U64(uint64_t v) {
    for (int i = 0; i < 8; ++i)
      out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void I32(int32_t v) { U32(static_cast<uint32_t>(v)); }
  void I64(int64_t v) { U64(static_cast<uint64_t>(v)); }
  void F64(double v) { U64(std::bit_cast<uint64_t>(v)); }
  void Bytes(std::span<const uint8_t> b) {
    U64(b.size());
    out_.insert(out_.end(), b.begin(), b.end());
  }
  void String(const std::string& s) {
    Bytes({reinterpret_cast<const uint8_t*>(s.data()), s.size()});
  }
  std::vector<uint8_t>& out() { return out_; }

 private:
  std::vector<uint8_t> out_;
};

// Reads the body; any read past the end marks it failed and returns zeros,
// so decoding checks `ok()` once per section instead of per field.
class Reader {
 public:
  explicit Reader(std::span<const uint8_t> in) : in_(in) {}
  uint8_t U8() { return Take(1) ? in_[pos_ - 1] : 0; }
  uint32_t U32() {
    if (!Take(4)) return 0;
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
      v |= static_cast<uint32_t>(in_[pos_ - 4 + i]) << (8 * i);
    return v;
  }
  uint64_t U64() {
    if (!Take(8)) return 0;
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i)
      v |= static_cast<uint64_t>(in_[pos_ - 8 + i]) << (8 * i);
    return v;
  }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  int64_t I64() { return static_cast<int64_t>(U64()); }
  double F64() { return std::bit_cast<double>(U64()); }
  std::span<const uint8_t> Bytes() {
    const uint64_t n = U64();
    if (!ok_ || n > in_.size() - pos_) {
      ok_ = false;
      return {};
    }
    pos_ += n;
    return in_.subspan(pos_ - n, n);
  }
  std::string String() {
    const std::span<const uint8_t> b = Bytes();
    return {reinterpret_cast<const char*>(b.data()), b.size()};
  }
  bool ok() const { return ok_; }
  bool at_end() const { return pos_ == in_.size(); }

 private:
  bool Take(std::size_t n) {
    if (!ok_ || n > in_.size() - pos_) {
      ok_ = false;
      return false;
    }
    pos_ += n;
    return true;
  }
  std::span<const uint8_t> in_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

engine::Error Refused(const std::string& why) {
  return engine::InvalidArgument("route file refused: " + why);
}

}  // namespace

uint32_t Crc32(std::span<const uint8_t> bytes) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  for (uint8_t b : bytes) crc = table[(crc ^ b) & 0xFF] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

std::vector<uint8_t> EncodeRouteFile(const RouteFile& route) {
  const engine::LtMapSnapshot& s = route.map;
  Writer body;
  body.String(route.name);
  body.U8(route.length_m.has_value() ? 1 : 0);
  body.F64(route.length_m.value_or(0.0));
  body.I64(route.created_unix_ms);
  body.F64(s.options.alive_fraction);
  body.U8(s.options.alive_needs_alive_parent ? 1 : 0);
  body.U8(s.options.rehome_tracked ? 1 : 0);
  body.I32(s.options.min_homing_landmarks);
  body.I64(s.options.budget_bytes);
  body.U8(s.complete ? 1 : 0);
  body.U64(s.nodes.size());
  for (const auto& node : s.nodes) {
    body.I32(node.parent);
    body.U64(node.landmarks.size());
    body.U8(node.track_ids.empty() ? 0 : 1);
  }
  body.U64(s.viewframes.size());
  for (const engine::Viewframe& v : s.viewframes) {
    body.I32(v.end_node);
    body.I32(v.merged_count);
    body.U8(v.has_position ? 1 : 0);
    body.F64(v.position_in_route.x());
    body.F64(v.position_in_route.y());
    body.F64(v.position_in_route.z());
  }
  const internal::PackedMap packed = internal::PackLandmarks(s);
  body.Bytes(packed.landmarks);
  body.Bytes(packed.track_ids);

  Writer file;
  for (char c : kMagic) file.U8(static_cast<uint8_t>(c));
  file.U32(kRouteFileVersion);
  file.U64(body.out().size());
  file.out().insert(file.out().end(), body.out().begin(), body.out().end());
  file.U32(Crc32(file.out()));
  return std::move(file.out());
}

engine::MapByteCost RouteFileByteCost(std::size_t name_bytes) {
  // EncodeRouteFile field by field: magic, version, body length; the
  // name, length_m (flag, value), created; the LtMap options; complete,
  // node count, viewframe count, the two blob lengths; the CRC.
  engine::MapByteCost cost;
  cost.fixed_bytes = static_cast<int64_t>(kHeaderBytes + (8 + name_bytes) +
                                          (1 + 8) + 8 + (8 + 1 + 1 + 4 + 8) +
                                          1 + 8 + 8 + 8 + 8 + kTrailerBytes);
  cost.landmark_bytes = static_cast<int64_t>(internal::kPackedLandmarkBytes);
  cost.node_bytes = 4 + 8 + 1;               // parent, count, has ids
  cost.viewframe_bytes = 4 + 4 + 1 + 3 * 8;  // end, merged, has position, xyz
  return cost;
}

engine::Result<RouteFile> DecodeRouteFile(std::span<const uint8_t> bytes) {
  if (bytes.size() < sizeof(kMagic) ||
      std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    return Refused("not an ltnav route file (no LTNAVRTE magic)");
  }
  if (bytes.size() < kHeaderBytes + kTrailerBytes) {
    return Refused("truncated: " + std::to_string(bytes.size()) +
                   " bytes is shorter than the header");
  }
  Reader header(bytes.subspan(sizeof(kMagic), 12));
  const uint32_t version = header.U32();
  const uint64_t body_bytes = header.U64();
  if (version != kRouteFileVersion) {
    return Refused("format version " + std::to_string(version) +
                   " is not the version " + std::to_string(kRouteFileVersion) +
                   " this build reads");
  }
  const uint64_t expected = kHeaderBytes + body_bytes + kTrailerBytes;
  if (body_bytes > bytes.size() || expected != bytes.size()) {
    return Refused((bytes.size() < expected ? "truncated: " : "too long: ") +
                   std::to_string(bytes.size()) + " bytes, the header says " +
                   std::to_string(expected));
  }
  Reader trailer(bytes.subspan(bytes.size() - kTrailerBytes));
  const uint32_t stored_crc = trailer.U32();
  const uint32_t crc = Crc32(bytes.first(bytes.size() - kTrailerBytes));
  if (crc != stored_crc) {
    return Refused("checksum mismatch (the file is corrupt)");
  }

  Reader in(bytes.subspan(kHeaderBytes, body_bytes));
  RouteFile route;
  route.name = in.String();
  const bool has_length = in.U8() != 0;
  const double length_m = in.F64();
  if (has_length) route.length_m = length_m;
  route.created_unix_ms = in.I64();
  engine::LtMapSnapshot& s = route.map;
  s.options.alive_fraction = in.F64();
  s.options.alive_needs_alive_parent = in.U8() != 0;
  s.options.rehome_tracked = in.U8() != 0;
  s.options.min_homing_landmarks = in.I32();
  s.options.budget_bytes = in.I64();
  s.complete = in.U8() != 0;
  std::vector<internal::NodeLayout> layout;
  const uint64_t node_count = in.U64();
  for (uint64_t i = 0; in.ok() && i < node_count; ++i) {
    internal::NodeLayout n;
    n.parent = in.I32();
    n.landmark_count = in.I64();
    n.has_track_ids = in.U8() != 0;
    layout.push_back(n);
  }
  const uint64_t viewframe_count = in.U64();
  for (uint64_t k = 0; in.ok() && k < viewframe_count; ++k) {
    engine::Viewframe v;
    v.end_node = in.I32();
    v.merged_count = in.I32();
    v.has_position = in.U8() != 0;
    const double x = in.F64();
    const double y = in.F64();
    const double z = in.F64();
    v.position_in_route = {x, y, z};
    s.viewframes.push_back(v);
  }
  const std::span<const uint8_t> landmarks = in.Bytes();
  const std::span<const uint8_t> track_ids = in.Bytes();
  if (!in.ok() || !in.at_end()) {
    return Refused("the body does not match its layout");
  }
  if (engine::Status unpacked =
          internal::UnpackLandmarks(layout, landmarks, track_ids, &s);
      !unpacked) {
    return Refused(unpacked.error().message);
  }
  if (auto map = engine::LtMap::FromSnapshot(s); !map) {
    return Refused(map.error().message);
  }
  return route;
}

}  // namespace ltnav::db
