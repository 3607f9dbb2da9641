#pragma once

// A simulated ARCOS controller on a pseudo-terminal, for driver tests. The
// driver opens `link_path` (a symlink to the pty's slave) as it would open
// /dev/ttyS0. The peer echoes the SYNC handshake, answers SYNC2 with its
// name/type/subtype, integrates VEL/RVEL into a pose and sends a standard SIP
// every 100 ms. Fault knobs: silence, corrupted SIPs, line noise, SIPs cut
// short or split in two writes, hang-up (the pty master closed: an unplug)
// and return.
// Thread-safe; runs its own thread.

#include <atomic>
#include <chrono>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "drivers/p2os/packet.h"
#include "engine/common/thread_annotations.h"

namespace ltnav::drivers::p2os::test {

class ArcosPeer {
 public:
  struct Received {
    std::chrono::steady_clock::time_point at;
    Bytes payload;  // command byte first
  };

  explicit ArcosPeer(std::string link_path, bool session_left_open = false);
  ~ArcosPeer();
  ArcosPeer(const ArcosPeer&) = delete;
  ArcosPeer& operator=(const ArcosPeer&) = delete;

  // Stops sending anything (SIPs and echoes); keeps reading.
  void SetSilent(bool silent) { silent_ = silent; }
  // Flips one bit in each of the next `count` SIPs it sends.
  void CorruptNextSips(int count) { corrupt_sips_ = count; }
  // Writes `count` bytes of noise (no valid header among them) now.
  void InjectNoise(int count) LTNAV_EXCLUDES(pty_mu_);
  // Sends only the first half of each of the next `count` SIPs.
  void TruncateNextSips(int count) { truncate_sips_ = count; }
  // Sends each of the next `count` SIPs in two writes 30 ms apart.
  void SplitNextSips(int count) { split_sips_ = count; }
  // Sets the stall bits of the SIPs it sends from now on (the wheels held,
  // as a robot pushing against a wall reports them).
  void SetStall(bool left, bool right) {
    left_stall_ = left;
    right_stall_ = right;
  }
  // Hangs up the line (closes the pty) and removes the link.
  void HangUp() LTNAV_EXCLUDES(pty_mu_);
  // A new pty behind the same link, handshake state reset.
  void ComeBack() LTNAV_EXCLUDES(pty_mu_);

  std::vector<Received> received() const LTNAV_EXCLUDES(mu_);
  // Polls `done` every 5 ms until it holds or `timeout` passes.
  static bool WaitFor(const std::function<bool()>& done,
                      std::chrono::milliseconds timeout);

  int vel_mmps() const { return vel_mmps_; }
  int rvel_degps() const { return rvel_degps_; }
  bool opened() const { return opened_; }  // OPEN received since last SYNC
  double x_mm() const LTNAV_EXCLUDES(mu_);
  int sips_sent() const { return sips_sent_; }
  // When the last whole SIP was written (the epoch before the first).
  std::chrono::steady_clock::time_point last_sip_at() const {
    return std::chrono::steady_clock::time_point(
        std::chrono::steady_clock::duration(last_sip_ticks_.load()));
  }
  // When the peer last began reading the line before it wrote that SIP: it
  // reads everything waiting, so whatever it receives after last_sip_at()
  // left the driver after this time.
  std::chrono::steady_clock::time_point looked_before_last_sip() const {
    return std::chrono::steady_clock::time_point(
        std::chrono::steady_clock::duration(looked_before_sip_ticks_.load()));
  }

 private:
  void OpenPty() LTNAV_EXCLUDES(pty_mu_);
  void ClosePty() LTNAV_EXCLUDES(pty_mu_);
  void Run() LTNAV_EXCLUDES(mu_, pty_mu_);
  // With the line held: it may answer (the handshake).
  void Handle(const Bytes& payload) LTNAV_REQUIRES(pty_mu_) LTNAV_EXCLUDES(mu_);
  // False when nothing went out (silent, or no line).
  bool Write(const Bytes& bytes) LTNAV_REQUIRES(pty_mu_);

  std::string link_path_;
  // Serialises HangUp/ComeBack with the thread's I/O on the line.
  Mutex pty_mu_;
  int master_fd_ LTNAV_GUARDED_BY(pty_mu_) = -1;
  int slave_fd_ LTNAV_GUARDED_BY(pty_mu_) = -1;
  std::atomic<bool> silent_{false};
  std::atomic<int> corrupt_sips_{0};
  std::atomic<int> truncate_sips_{0};
  std::atomic<int> split_sips_{0};
  std::atomic<bool> left_stall_{false};
  std::atomic<bool> right_stall_{false};
  std::atomic<bool> stop_{false};
  std::atomic<int> vel_mmps_{0};
  std::atomic<int> rvel_degps_{0};
  std::atomic<bool> opened_{false};
  std::atomic<bool> synced_{false};  // SYNC2 answered, OPEN expected
  std::atomic<int> sips_sent_{0};
  std::atomic<std::chrono::steady_clock::rep> last_sip_ticks_{0};
  std::atomic<std::chrono::steady_clock::rep> looked_before_sip_ticks_{0};
  bool session_left_open_;
  mutable Mutex mu_;
  std::vector<Received> received_ LTNAV_GUARDED_BY(mu_);
  double x_mm_ LTNAV_GUARDED_BY(mu_) = 0;
  double y_mm_ LTNAV_GUARDED_BY(mu_) = 0;
  double th_rad_ LTNAV_GUARDED_BY(mu_) = 0;
  std::thread thread_;
};

}  // namespace ltnav::drivers::p2os::test
