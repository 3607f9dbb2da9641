#pragma once

// P2OS/ARCOS serial packets (Pioneer robots), both directions:
//   0xFA 0xFB | N | payload (N-2 bytes: command or type byte + args) | chk_hi
//   chk_lo
// N counts the payload and the two checksum bytes. The checksum sums the
// payload as big-endian 16-bit words and XORs a last odd byte into the low
// byte. Integer arguments are a type byte (ARGINT 0x3B positive, ARGNINT 0x1B
// negative, magnitude sent) and a little-endian 16-bit magnitude.
// Thread-compatible values and functions; no I/O here.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace ltnav::drivers::p2os {

using Bytes = std::vector<uint8_t>;

// Command numbers (ARCOS).
enum class Command : uint8_t {
  kSync0 = 0,  // also PULSE once connected
  kPulse = 0,
  kSync1 = 1,  // also OPEN
  kOpen = 1,
  kSync2 = 2,  // also CLOSE
  kClose = 2,
  kEnable = 4,
  kSetA = 5,
  kSetV = 6,
  kSetO = 7,
  kVel = 11,
  kRvel = 21,
  kSetRa = 23,
  kSonar = 28,
  kStop = 29,
  kVel2 = 32,
  kEStop = 55,
};

inline constexpr uint8_t kHeader0 = 0xFA;
inline constexpr uint8_t kHeader1 = 0xFB;
inline constexpr uint8_t kArgInt = 0x3B;
inline constexpr uint8_t kArgNegInt = 0x1B;
inline constexpr uint8_t kArgStr = 0x2B;
// The largest N the protocol allows (payload + checksum).
inline constexpr size_t kMaxLength = 200;

// The ARCOS checksum of a payload.
uint16_t Checksum(std::span<const uint8_t> payload);

// Frames a payload: header, N, payload, checksum.
Bytes Frame(std::span<const uint8_t> payload);

// A command without argument, e.g. STOP: FA FB 03 1D 00 1D.
Bytes CommandPacket(Command command);

// A command with one signed integer argument, e.g. VEL +200 mm/s:
// FA FB 06 0B 3B C8 00 D3 3B. |value| must fit 16 bits (clamp before).
Bytes IntCommandPacket(Command command, int value);

// VEL2: left and right wheel speeds in units of the robot's Vel2Divisor,
// each in [-128, 127], packed as one integer argument (low byte right).
Bytes Vel2Packet(int left, int right);

// Reassembles packets from a byte stream: finds the header, checks N and the
// checksum, and drops what does not check out, counting it.
class PacketReader {
 public:
  struct Counters {
    uint64_t packets = 0;        // valid packets returned
    uint64_t bad_checksum = 0;   // framed packets with a wrong checksum
    uint64_t bad_length = 0;     // N below 2 or above kMaxLength
    uint64_t skipped_bytes = 0;  // bytes outside any valid packet
  };

  // Appends received bytes.
  void Feed(std::span<const uint8_t> bytes);

  // The next valid packet's payload (command/type byte first), or nullopt
  // when the buffered bytes hold no complete packet (yet).
  std::optional<Bytes> Next();

  // Drops buffered bytes (a truncated packet at a reconnect is never
  // completed by the next connection's bytes).
  void Reset();

  const Counters& counters() const { return counters_; }
  size_t buffered() const { return buffer_.size() - start_; }

 private:
  Bytes buffer_;
  size_t start_ = 0;
  Counters counters_;
};

}  // namespace ltnav::drivers::p2os
