#include "tests/drivers/p2os/arcos_peer.h"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "engine/common/check.h"
#include "tests/drivers/p2os/sip_builder.h"

namespace ltnav::drivers::p2os::test {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::chrono::milliseconds kSipPeriod{100};
constexpr double kAngleConvRad = 0.001534;

}  // namespace

ArcosPeer::ArcosPeer(std::string link_path, bool session_left_open)
    : link_path_(std::move(link_path)), session_left_open_(session_left_open) {
  OpenPty();
  if (session_left_open_) opened_ = true;
  thread_ = std::thread([this] { Run(); });
}

ArcosPeer::~ArcosPeer() {
  stop_ = true;
  thread_.join();
  ClosePty();
}

void ArcosPeer::OpenPty() {
  MutexLock lock(pty_mu_);
  int master = -1;
  char name[128];
  LTNAV_CHECK(openpty(&master, &slave_fd_, name, nullptr, nullptr) == 0)
      << "openpty";
  termios t{};
  tcgetattr(slave_fd_, &t);
  cfmakeraw(&t);
  tcsetattr(slave_fd_, TCSANOW, &t);
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  std::error_code ec;
  std::filesystem::remove(link_path_, ec);
  std::filesystem::create_symlink(name, link_path_);
  master_fd_ = master;
}

void ArcosPeer::ClosePty() {
  MutexLock lock(pty_mu_);
  if (master_fd_ >= 0) close(master_fd_);
  if (slave_fd_ >= 0) close(slave_fd_);
  master_fd_ = -1;
  slave_fd_ = -1;
}

void ArcosPeer::HangUp() {
  ClosePty();
  std::error_code ec;
  std::filesystem::remove(link_path_, ec);
  opened_ = false;
}

void ArcosPeer::ComeBack() {
  OpenPty();
  opened_ = false;
  synced_ = false;
}

void ArcosPeer::InjectNoise(int count) {
  Bytes noise;
  uint32_t state = 12345;
  for (int i = 0; i < count; ++i) {
    state = state * 1103515245u + 12345u;
    uint8_t b = static_cast<uint8_t>(state >> 16);
    if (b == kHeader0) b = 0x00;  // noise, not a packet
    noise.push_back(b);
  }
  MutexLock lock(pty_mu_);
  Write(noise);
}

double ArcosPeer::x_mm() const {
  MutexLock lock(mu_);
  return x_mm_;
}

std::vector<ArcosPeer::Received> ArcosPeer::received() const {
  MutexLock lock(mu_);
  return received_;
}

bool ArcosPeer::WaitFor(const std::function<bool()>& done,
                        std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done();
}

bool ArcosPeer::Write(const Bytes& bytes) {
  if (silent_) return false;
  const int fd = master_fd_;
  if (fd < 0) return false;
  return write(fd, bytes.data(), bytes.size()) ==
         static_cast<ssize_t>(bytes.size());
}

void ArcosPeer::Handle(const Bytes& p) {
  {
    MutexLock lock(mu_);
    received_.push_back({Clock::now(), p});
  }
  const uint8_t command = p[0];
  auto int_arg = [&p]() {
    const int magnitude = p[2] | (p[3] << 8);
    return p[1] == kArgNegInt ? -magnitude : magnitude;
  };
  if (!opened_) {
    // Handshake: echo SYNC0/SYNC1, answer SYNC2 with the robot's names;
    // OPEN after a completed SYNC2 starts the session.
    if (p.size() != 1) return;
    if (command == 0) synced_ = false;
    if (command == 1 && synced_) {
      opened_ = true;
      return;
    }
    if (command == 0 || command == 1) {
      Write(Frame(p));
      return;
    }
    if (command == 2) {
      synced_ = true;
      Bytes reply = {2};
      for (const char* s : {"Pioneer", "P3DX", "P3DX-SH"}) {
        reply.insert(reply.end(), s, s + std::string(s).size());
        reply.push_back(0);
      }
      Write(Frame(reply));
      return;
    }
    return;
  }
  if (command == static_cast<uint8_t>(Command::kVel) && p.size() == 4)
    vel_mmps_ = int_arg();
  if (command == static_cast<uint8_t>(Command::kRvel) && p.size() == 4)
    rvel_degps_ = int_arg();
  if (command == static_cast<uint8_t>(Command::kStop) ||
      command == static_cast<uint8_t>(Command::kEStop)) {
    vel_mmps_ = 0;
    rvel_degps_ = 0;
  }
  if (p.size() == 1 && command == static_cast<uint8_t>(Command::kClose)) {
    opened_ = false;  // back to the handshake
  }
}

void ArcosPeer::Run() {
  PacketReader reader;
  auto next_sip = Clock::now() + kSipPeriod;
  while (!stop_) {
    const auto looked = Clock::now();
    {
      MutexLock lock(pty_mu_);
      const int fd = master_fd_;
      if (fd >= 0) {
        // Everything waiting on the line, so that what comes later was sent
        // later.
        pollfd pfd{fd, POLLIN, 0};
        while (poll(&pfd, 1, 0) > 0 && (pfd.revents & POLLIN)) {
          uint8_t buf[256];
          const ssize_t n = read(fd, buf, sizeof(buf));
          if (n <= 0) break;
          reader.Feed(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
        }
        while (std::optional<Bytes> p = reader.Next()) Handle(*p);
      }
    }
    const auto now = Clock::now();
    if (now >= next_sip) {
      next_sip += kSipPeriod;
      const double dt = std::chrono::duration<double>(kSipPeriod).count();
      SipFields f;
      {
        MutexLock lock(mu_);
        th_rad_ += rvel_degps_ * M_PI / 180.0 * dt;
        x_mm_ += vel_mmps_ * std::cos(th_rad_) * dt;
        y_mm_ += vel_mmps_ * std::sin(th_rad_) * dt;
        f.x = static_cast<uint16_t>(static_cast<int>(std::lround(x_mm_)) &
                                    0x7FFF);
        f.y = static_cast<uint16_t>(static_cast<int>(std::lround(y_mm_)) &
                                    0x7FFF);
        f.th = static_cast<int16_t>(std::lround(th_rad_ / kAngleConvRad));
      }
      f.moving = vel_mmps_ != 0 || rvel_degps_ != 0;
      f.left_vel = static_cast<int16_t>(vel_mmps_.load());
      f.right_vel = static_cast<int16_t>(vel_mmps_.load());
      f.left_stall = left_stall_;
      f.right_stall = right_stall_;
      if (opened_) {
        Bytes sip = Frame(SipPayload(f));
        if (corrupt_sips_ > 0) {
          --corrupt_sips_;
          sip[6] ^= 0x10;
        }
        const Bytes head(sip.begin(),
                         sip.begin() + static_cast<long>(sip.size() / 2));
        const Bytes tail(sip.begin() + static_cast<long>(sip.size() / 2),
                         sip.end());
        if (truncate_sips_ > 0) {
          --truncate_sips_;
          MutexLock lock(pty_mu_);
          Write(head);
        } else if (split_sips_ > 0) {
          --split_sips_;
          {
            MutexLock lock(pty_mu_);
            Write(head);
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(30));
          MutexLock lock(pty_mu_);
          if (Write(tail)) {
            ++sips_sent_;
            looked_before_sip_ticks_ = looked.time_since_epoch().count();
            last_sip_ticks_ = Clock::now().time_since_epoch().count();
          }
        } else {
          MutexLock lock(pty_mu_);
          if (Write(sip)) {
            ++sips_sent_;
            looked_before_sip_ticks_ = looked.time_since_epoch().count();
            last_sip_ticks_ = Clock::now().time_since_epoch().count();
          }
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

}  // namespace ltnav::drivers::p2os::test
