#include "drivers/p2os/packet.h"

#include <cstdlib>

#include "engine/common/check.h"

namespace ltnav::drivers::p2os {

uint16_t Checksum(std::span<const uint8_t> payload) {
  uint32_t sum = 0;
  size_t i = 0;
  for (; i + 1 < payload.size(); i += 2) {
    sum += (static_cast<uint32_t>(payload[i]) << 8) | payload[i + 1];
    sum &= 0xFFFF;
  }
  if (i < payload.size()) sum ^= payload[i];
  return static_cast<uint16_t>(sum & 0xFFFF);
}

Bytes Frame(std::span<const uint8_t> payload) {
  LTNAV_CHECK(payload.size() + 2 <= kMaxLength)
      << "packet payload of " << payload.size() << " bytes";
  Bytes out;
  out.reserve(payload.size() + 5);
  out.push_back(kHeader0);
  out.push_back(kHeader1);
  out.push_back(static_cast<uint8_t>(payload.size() + 2));
  out.insert(out.end(), payload.begin(), payload.end());
  const uint16_t sum = Checksum(payload);
  out.push_back(static_cast<uint8_t>(sum >> 8));
  out.push_back(static_cast<uint8_t>(sum & 0xFF));
  return out;
}

Bytes CommandPacket(Command command) {
  const uint8_t payload[] = {static_cast<uint8_t>(command)};
  return Frame(payload);
}

Bytes IntCommandPacket(Command command, int value) {
  const int magnitude = std::abs(value);
  LTNAV_CHECK(magnitude <= 0xFFFF)
      << "argument " << value << " overflows 16 bits";
  const uint8_t payload[] = {static_cast<uint8_t>(command),
                             value < 0 ? kArgNegInt : kArgInt,
                             static_cast<uint8_t>(magnitude & 0xFF),
                             static_cast<uint8_t>(magnitude >> 8)};
  return Frame(payload);
}

Bytes Vel2Packet(int left, int right) {
  LTNAV_CHECK(left >= -128 && left <= 127 && right >= -128 && right <= 127)
      << "VEL2 wheel speeds " << left << ", " << right;
  const uint8_t payload[] = {static_cast<uint8_t>(Command::kVel2), kArgInt,
                             static_cast<uint8_t>(static_cast<int8_t>(right)),
                             static_cast<uint8_t>(static_cast<int8_t>(left))};
  return Frame(payload);
}

void PacketReader::Feed(std::span<const uint8_t> bytes) {
  // Compact once the consumed prefix dominates, so the buffer stays small.
  if (start_ > 0 && start_ * 2 >= buffer_.size()) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<long>(start_));
    start_ = 0;
  }
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
}

std::optional<Bytes> PacketReader::Next() {
  while (buffer_.size() - start_ >= 3) {
    const uint8_t* p = buffer_.data() + start_;
    if (p[0] != kHeader0 || p[1] != kHeader1) {
      ++start_;
      ++counters_.skipped_bytes;
      continue;
    }
    const size_t n = p[2];
    if (n < 2 || n > kMaxLength) {
      // Not a real header: resynchronise one byte later.
      ++counters_.bad_length;
      ++start_;
      ++counters_.skipped_bytes;
      continue;
    }
    if (buffer_.size() - start_ < 3 + n) return std::nullopt;  // incomplete
    const std::span<const uint8_t> payload(p + 3, n - 2);
    const uint16_t sent =
        static_cast<uint16_t>((p[3 + n - 2] << 8) | p[3 + n - 1]);
    if (Checksum(payload) != sent) {
      // Skip only the header: a real packet may start inside this one.
      ++counters_.bad_checksum;
      start_ += 2;
      counters_.skipped_bytes += 2;
      continue;
    }
    Bytes out(payload.begin(), payload.end());
    start_ += 3 + n;
    ++counters_.packets;
    return out;
  }
  return std::nullopt;
}

void PacketReader::Reset() {
  buffer_.clear();
  start_ = 0;
}

}  // namespace ltnav::drivers::p2os
