#include "drivers/p2os/packet.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace ltnav::drivers::p2os {
namespace {

using ::testing::ElementsAreArray;

// Byte-exact vectors from the ARCOS reference (Pioneer manual; p2os).
TEST(P2osPacket, SimpleCommandsAreByteExact) {
  EXPECT_THAT(CommandPacket(Command::kSync0),
              ElementsAreArray({0xFA, 0xFB, 0x03, 0x00, 0x00, 0x00}));
  EXPECT_THAT(CommandPacket(Command::kSync1),
              ElementsAreArray({0xFA, 0xFB, 0x03, 0x01, 0x00, 0x01}));
  EXPECT_THAT(CommandPacket(Command::kSync2),
              ElementsAreArray({0xFA, 0xFB, 0x03, 0x02, 0x00, 0x02}));
  EXPECT_THAT(CommandPacket(Command::kStop),
              ElementsAreArray({0xFA, 0xFB, 0x03, 0x1D, 0x00, 0x1D}));
  EXPECT_THAT(CommandPacket(Command::kEStop),
              ElementsAreArray({0xFA, 0xFB, 0x03, 0x37, 0x00, 0x37}));
}

TEST(P2osPacket, IntegerCommandsAreByteExact) {
  EXPECT_THAT(
      IntCommandPacket(Command::kEnable, 1),
      ElementsAreArray({0xFA, 0xFB, 0x06, 0x04, 0x3B, 0x01, 0x00, 0x05, 0x3B}));
  EXPECT_THAT(
      IntCommandPacket(Command::kVel, 200),
      ElementsAreArray({0xFA, 0xFB, 0x06, 0x0B, 0x3B, 0xC8, 0x00, 0xD3, 0x3B}));
  EXPECT_THAT(
      IntCommandPacket(Command::kVel, -150),
      ElementsAreArray({0xFA, 0xFB, 0x06, 0x0B, 0x1B, 0x96, 0x00, 0xA1, 0x1B}));
  EXPECT_THAT(
      IntCommandPacket(Command::kRvel, 30),
      ElementsAreArray({0xFA, 0xFB, 0x06, 0x15, 0x3B, 0x1E, 0x00, 0x33, 0x3B}));
  EXPECT_THAT(
      IntCommandPacket(Command::kRvel, -10),
      ElementsAreArray({0xFA, 0xFB, 0x06, 0x15, 0x1B, 0x0A, 0x00, 0x1F, 0x1B}));
}

TEST(P2osPacket, OddPayloadXorsTheLastByteIntoTheLowByte) {
  const uint8_t payload[] = {0x12, 0x34, 0x56};

  EXPECT_EQ(Checksum(payload), 0x1234 ^ 0x56);
}

TEST(P2osPacketReader, ReturnsPayloadsOfBackToBackPackets) {
  PacketReader reader;
  Bytes stream = IntCommandPacket(Command::kVel, 200);
  const Bytes stop = CommandPacket(Command::kStop);
  stream.insert(stream.end(), stop.begin(), stop.end());

  reader.Feed(stream);

  EXPECT_THAT(*reader.Next(), ElementsAreArray({0x0B, 0x3B, 0xC8, 0x00}));
  EXPECT_THAT(*reader.Next(), ElementsAreArray({0x1D}));
  EXPECT_FALSE(reader.Next().has_value());
  EXPECT_EQ(reader.counters().packets, 2u);
}

TEST(P2osPacketReader, WaitsForATruncatedPacketToComplete) {
  PacketReader reader;
  const Bytes vel = IntCommandPacket(Command::kVel, 200);

  reader.Feed(std::span(vel).first(5));
  EXPECT_FALSE(reader.Next().has_value());
  reader.Feed(std::span(vel).subspan(5));

  EXPECT_TRUE(reader.Next().has_value());
}

// p2os_driver's Check() accepts any packet whose low checksum byte is
// non-zero (operator precedence); ours must not.
TEST(P2osPacketReader, DropsAWrongChecksumWithANonZeroLowByte) {
  PacketReader reader;
  Bytes vel = IntCommandPacket(Command::kVel, 200);
  vel[vel.size() - 2] ^= 0x01;  // high byte wrong, low byte 0x3B unchanged

  reader.Feed(vel);

  EXPECT_FALSE(reader.Next().has_value());
  EXPECT_EQ(reader.counters().bad_checksum, 1u);
  EXPECT_EQ(reader.counters().packets, 0u);
}

TEST(P2osPacketReader, ResynchronisesAfterGarbageAndCorruption) {
  PacketReader reader;
  Bytes stream = {0x00, 0xFA, 0x13, 0xFA, 0xFB, 0xFF, 0x42};  // noise, bad N
  Bytes corrupted = IntCommandPacket(Command::kRvel, 30);
  corrupted[5] ^= 0x40;
  stream.insert(stream.end(), corrupted.begin(), corrupted.end());
  const Bytes good = CommandPacket(Command::kStop);
  stream.insert(stream.end(), good.begin(), good.end());

  reader.Feed(stream);

  EXPECT_THAT(*reader.Next(), ElementsAreArray({0x1D}));
  EXPECT_FALSE(reader.Next().has_value());
  EXPECT_EQ(reader.counters().bad_checksum, 1u);
  EXPECT_EQ(reader.counters().bad_length, 1u);
  EXPECT_GT(reader.counters().skipped_bytes, 0u);
}

TEST(P2osPacketReader, ResetDropsAPartialPacket) {
  PacketReader reader;
  const Bytes vel = IntCommandPacket(Command::kVel, 200);
  reader.Feed(std::span(vel).first(4));

  reader.Reset();
  reader.Feed(CommandPacket(Command::kStop));

  EXPECT_THAT(*reader.Next(), ElementsAreArray({0x1D}));
}

}  // namespace
}  // namespace ltnav::drivers::p2os
