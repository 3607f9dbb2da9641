#include "drivers/sim/recording.h"

#include <bit>
#include <cstring>
#include <nlohmann/json.hpp>
#include <utility>

namespace ltnav::drivers::sim {
namespace {

constexpr char kMagic[8] = {'L', 'T', 'N', 'A', 'V', 'O', 'B', 'S'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kFrameTag = 0x454d5246;  // "FRME" little-endian
constexpr uint32_t kMaxHeaderBytes = 1 << 16;
constexpr uint32_t kMaxLandmarksPerFrame = 1 << 20;
constexpr size_t kLandmarkBytes = 3 * 8 + 64 + 4 + 4 + 8;
constexpr size_t kFrameFixedBytes = 4 + 8 + 6 * 8 + 4;

void PutU32(uint32_t v, std::string& out) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>(v >> (8 * i)));
}
void PutU64(uint64_t v, std::string& out) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>(v >> (8 * i)));
}
void PutF64(double v, std::string& out) {
  PutU64(std::bit_cast<uint64_t>(v), out);
}
void PutPose(const PlanarPose& p, std::string& out) {
  PutF64(p.x_m, out);
  PutF64(p.y_m, out);
  PutF64(p.yaw_rad, out);
}

// Reads little-endian values from a byte buffer; bounds are the caller's.
struct Cursor {
  const unsigned char* p;
  uint32_t U32() {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(*p++) << (8 * i);
    return v;
  }
  uint64_t U64() {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(*p++) << (8 * i);
    return v;
  }
  double F64() { return std::bit_cast<double>(U64()); }
  PlanarPose Pose() {
    PlanarPose pose;
    pose.x_m = F64();
    pose.y_m = F64();
    pose.yaw_rad = F64();
    return pose;
  }
};

bool ReadExactly(std::ifstream& in, size_t n, std::string& buffer) {
  buffer.resize(n);
  in.read(buffer.data(), static_cast<std::streamsize>(n));
  return static_cast<size_t>(in.gcount()) == n;
}

}  // namespace

engine::Result<RecordingWriter> RecordingWriter::Create(
    const std::string& path, const RecordingHeader& header) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return engine::Unavailable("cannot create record " + path);
  const std::string text = nlohmann::json{
      {"world", header.world},
      {"seed", header.seed},
      {"teach_path", header.teach_path},
      {"rate_hz",
       header.rate_hz}}.dump();
  std::string bytes(kMagic, sizeof(kMagic));
  PutU32(kVersion, bytes);
  PutU32(static_cast<uint32_t>(text.size()), bytes);
  bytes += text;
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) return engine::Unavailable("cannot write record " + path);
  return RecordingWriter(std::move(out), path);
}

engine::Status RecordingWriter::Write(const engine::Observation& observation,
                                      const FrameTruth& truth) {
  LTNAV_CHECK(truth.landmarks.size() == observation.landmarks.size())
      << "truth for " << truth.landmarks.size() << " of "
      << observation.landmarks.size() << " landmarks";
  buffer_.clear();
  PutU32(kFrameTag, buffer_);
  PutU64(static_cast<uint64_t>(observation.stamp.time_since_epoch().count()),
         buffer_);
  PutPose(truth.world_from_body, buffer_);
  PutPose(truth.odom_from_body, buffer_);
  PutU32(static_cast<uint32_t>(observation.landmarks.size()), buffer_);
  for (size_t i = 0; i < observation.landmarks.size(); ++i) {
    const engine::LandmarkObservation& l = observation.landmarks[i];
    PutF64(l.bearing_in_body.x(), buffer_);
    PutF64(l.bearing_in_body.y(), buffer_);
    PutF64(l.bearing_in_body.z(), buffer_);
    buffer_.append(reinterpret_cast<const char*>(l.descriptor.bytes.data()),
                   l.descriptor.bytes.size());
    PutU32(static_cast<uint32_t>(truth.landmarks[i].landmark_id), buffer_);
    PutU32(static_cast<uint32_t>(truth.landmarks[i].descriptor_id), buffer_);
    PutF64(truth.landmarks[i].range_m, buffer_);
  }
  out_.write(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
  if (!out_) return engine::Unavailable("cannot write record " + path_);
  ++frames_;
  return engine::OkStatus();
}

engine::Status RecordingWriter::Close() {
  out_.close();
  if (!out_) return engine::Unavailable("cannot finish record " + path_);
  return engine::OkStatus();
}

engine::Result<RecordingReader> RecordingReader::Open(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return engine::NotFound("cannot open record " + path);
  std::string bytes;
  if (!ReadExactly(in, sizeof(kMagic) + 8, bytes) ||
      std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    return engine::InvalidArgument(path +
                                   " is not an ltnav observation record");
  }
  Cursor c{reinterpret_cast<const unsigned char*>(bytes.data()) +
           sizeof(kMagic)};
  const uint32_t version = c.U32();
  const uint32_t header_bytes = c.U32();
  if (version != kVersion) {
    return engine::InvalidArgument(
        path + ": record version " + std::to_string(version) +
        " is not the supported " + std::to_string(kVersion));
  }
  if (header_bytes > kMaxHeaderBytes || !ReadExactly(in, header_bytes, bytes)) {
    return engine::InvalidArgument(path + ": record header is truncated");
  }
  const nlohmann::json h =
      nlohmann::json::parse(bytes, nullptr, /*allow_exceptions=*/false);
  if (!h.is_object() || !h.value("world", nlohmann::json()).is_string() ||
      !h.value("seed", nlohmann::json()).is_number_unsigned() ||
      !h.value("teach_path", nlohmann::json()).is_string() ||
      !h.value("rate_hz", nlohmann::json()).is_number()) {
    return engine::InvalidArgument(path + ": record header is not valid");
  }
  RecordingReader reader(std::move(in), path);
  reader.header_.world = h["world"].get<std::string>();
  reader.header_.seed = h["seed"].get<uint64_t>();
  reader.header_.teach_path = h["teach_path"].get<std::string>();
  reader.header_.rate_hz = h["rate_hz"].get<double>();
  return reader;
}

engine::Result<bool> RecordingReader::Next(RecordedFrame& frame) {
  std::string bytes;
  if (in_.peek() == std::char_traits<char>::eof()) return false;
  const std::string where = path_ + ": frame " + std::to_string(frames_);
  if (!ReadExactly(in_, kFrameFixedBytes, bytes)) {
    return engine::InvalidArgument(where + " is truncated");
  }
  Cursor c{reinterpret_cast<const unsigned char*>(bytes.data())};
  if (c.U32() != kFrameTag)
    return engine::InvalidArgument(where + " does not start a frame");
  frame.observation.stamp =
      engine::Timestamp(engine::Duration(static_cast<int64_t>(c.U64())));
  frame.truth.stamp = frame.observation.stamp;
  frame.truth.world_from_body = c.Pose();
  frame.truth.odom_from_body = c.Pose();
  const uint32_t n = c.U32();
  if (n > kMaxLandmarksPerFrame) {
    return engine::InvalidArgument(where + " claims " + std::to_string(n) +
                                   " landmarks");
  }
  if (!ReadExactly(in_, n * kLandmarkBytes, bytes)) {
    return engine::InvalidArgument(where + " is truncated");
  }
  c = Cursor{reinterpret_cast<const unsigned char*>(bytes.data())};
  frame.observation.landmarks.resize(n);
  frame.truth.landmarks.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    engine::LandmarkObservation& l = frame.observation.landmarks[i];
    l.bearing_in_body.x() = c.F64();
    l.bearing_in_body.y() = c.F64();
    l.bearing_in_body.z() = c.F64();
    std::memcpy(l.descriptor.bytes.data(), c.p, l.descriptor.bytes.size());
    c.p += l.descriptor.bytes.size();
    LandmarkTruth& t = frame.truth.landmarks[i];
    t.landmark_id = static_cast<int32_t>(c.U32());
    t.descriptor_id = static_cast<int32_t>(c.U32());
    t.range_m = c.F64();
  }
  ++frames_;
  return true;
}

}  // namespace ltnav::drivers::sim
