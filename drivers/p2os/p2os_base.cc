#include "drivers/p2os/p2os_base.h"

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <climits>
#include <cmath>
#include <deque>
#include <functional>
#include <thread>

#include "drivers/command_deadman.h"
#include "drivers/p2os/packet.h"
#include "engine/common/angles.h"
#include "engine/common/thread_annotations.h"
#include "engine/common/validate.h"

namespace ltnav::drivers::p2os {
namespace {

namespace net = boost::asio;
using SteadyTime = std::chrono::steady_clock::time_point;
using std::chrono::milliseconds;

SteadyTime Now() { return std::chrono::steady_clock::now(); }

// Writes queued beyond this are dropped (oldest kept: they are in order);
// the next tick re-sends the current command anyway.
constexpr size_t kMaxQueuedWrites = 16;
// How long a last STOP/CLOSE may take to leave before the port closes.
constexpr milliseconds kDrainBudget{200};

}  // namespace

const char* P2osStateName(P2osState state) {
  switch (state) {
    case P2osState::kDisconnected:
      return "disconnected";
    case P2osState::kSyncing:
      return "syncing";
    case P2osState::kConnected:
      return "connected";
    case P2osState::kStopped:
      return "stopped";
  }
  return "disconnected";
}

engine::Status P2osOptions::Validate() const {
  if (device.empty())
    return engine::InvalidArgument("device must not be empty", "/device");
  constexpr unsigned kBauds[] = {9600, 19200, 38400, 57600, 115200};
  if (std::find(std::begin(kBauds), std::end(kBauds), baud) ==
      std::end(kBauds)) {
    return engine::InvalidArgument(
        "baud must be one of 9600, 19200, 38400, 57600, 115200, got " +
            std::to_string(baud),
        "/baud");
  }
  for (auto [name, v] : {std::pair{"command_timeout_ms", command_timeout},
                         {"cycle_ms", cycle},
                         {"refresh_ms", refresh},
                         {"pulse_ms", pulse},
                         {"sync_step_ms", sync_step},
                         {"sync_timeout_ms", sync_timeout},
                         {"sip_stale_ms", sip_stale},
                         {"sip_timeout_ms", sip_timeout},
                         {"reconnect_min_ms", reconnect_min},
                         {"reconnect_max_ms", reconnect_max}}) {
    if (engine::Status s =
            engine::Require(v.count() > 0, name, "> 0", v.count());
        !s) {
      return s;
    }
  }
  if (sip_stale > sip_timeout) {
    return engine::InvalidArgument(
        "sip_stale_ms must be <= sip_timeout_ms, got " +
            std::to_string(sip_stale.count()) + " > " +
            std::to_string(sip_timeout.count()),
        "/sip_stale_ms");
  }
  return engine::FirstError({
      engine::RequirePositive("params.max_speed_mps", params.max_speed_mps),
      engine::RequirePositive("params.max_yaw_rate_radps",
                              params.max_yaw_rate_radps),
  });
}

struct P2osBase::Impl : std::enable_shared_from_this<P2osBase::Impl> {
  Impl(const P2osOptions& o, const Clock& c)
      : options(o),
        clock(c),
        port(ioc),
        tick(ioc),
        retry(ioc),
        drain(ioc),
        backoff(o.reconnect_min) {}

  // All below run on the io thread unless noted.
  void Open();
  void StartRead();
  void HandlePacket(const Bytes& payload);
  void Tick();
  void ArmTick();
  void SendSync();
  void Send(Bytes packet);
  void WriteNext();
  // Runs `then` once the write queue is empty, or at `deadline`.
  void DrainThen(SteadyTime deadline, std::function<void()> then);
  void Lost(const std::string& reason);
  void ScheduleReconnect();
  void Shutdown();
  // `fn` runs with mu held; one that touches another guarded member says
  // so: [&](P2osStatus& s) LTNAV_REQUIRES(mu) { ... }.
  void UpdateStatus(const auto& fn) LTNAV_EXCLUDES(mu) {
    MutexLock lock(mu);
    fn(status);
  }

  const P2osOptions options;
  const Clock& clock;
  net::io_context ioc;
  net::serial_port port;
  net::steady_timer tick;
  net::steady_timer retry;
  net::steady_timer drain;
  std::thread thread;

  mutable Mutex mu;
  P2osStatus status LTNAV_GUARDED_BY(mu);
  CommandDeadman deadman LTNAV_GUARDED_BY(mu){options.command_timeout};
  bool estop_pending LTNAV_GUARDED_BY(mu) = false;
  bool started LTNAV_GUARDED_BY(mu) = false;

  // io thread only.
  PacketReader reader;
  std::array<uint8_t, 512> rx{};
  int sync_phase = 0;  // 0, 1, 2: the SYNC we wait the echo of
  SteadyTime sync_started{}, sync_sent{}, last_sip{}, last_command{},
      last_sent{};
  int sent_vel_mmps = INT_MIN;
  int sent_rvel_degps = INT_MIN;
  OdometryTracker odometry;
  bool odometry_reset_pending = false;
  bool stopping = false;       // the port is closed for good
  bool shutting_down = false;  // Stop() requested: no more ticks
  std::deque<Bytes> writes;
  bool writing = false;
  milliseconds backoff;
};

void P2osBase::Impl::Open() {
  if (stopping) return;
  UpdateStatus([](P2osStatus& s) { ++s.open_attempts; });
  boost::system::error_code ec;
  port.open(options.device, ec);
  if (!ec) port.set_option(net::serial_port::baud_rate(options.baud), ec);
  if (!ec) port.set_option(net::serial_port::character_size(8), ec);
  if (!ec) {
    port.set_option(net::serial_port::parity(net::serial_port::parity::none),
                    ec);
  }
  if (!ec) {
    port.set_option(
        net::serial_port::stop_bits(net::serial_port::stop_bits::one), ec);
  }
  if (!ec) {
    port.set_option(
        net::serial_port::flow_control(net::serial_port::flow_control::none),
        ec);
  }
  if (ec) {
    boost::system::error_code ignored;
    port.close(ignored);
    Lost("cannot open " + options.device + ": " + ec.message());
    return;
  }
  reader.Reset();
  writes.clear();
  writing = false;
  sync_phase = 0;
  sync_started = Now();
  UpdateStatus([](P2osStatus& s) { s.state = P2osState::kSyncing; });
  SendSync();
  StartRead();
}

void P2osBase::Impl::StartRead() {
  port.async_read_some(
      net::buffer(rx),
      [self = shared_from_this()](boost::system::error_code ec, size_t n) {
        if (self->stopping) return;
        if (ec) {
          if (ec == net::error::operation_aborted) return;  // we closed it
          return self->Lost("serial read: " + ec.message());
        }
        self->reader.Feed(std::span<const uint8_t>(self->rx.data(), n));
        while (std::optional<Bytes> p = self->reader.Next()) {
          self->HandlePacket(*p);
          if (!self->port.is_open()) return;  // lost while handling
        }
        self->UpdateStatus([&](P2osStatus& s) {
          s.bad_checksums = self->reader.counters().bad_checksum;
          s.skipped_bytes = self->reader.counters().skipped_bytes;
        });
        self->StartRead();
      });
}

void P2osBase::Impl::SendSync() {
  sync_sent = Now();
  Send(CommandPacket(static_cast<Command>(sync_phase)));
}

void P2osBase::Impl::HandlePacket(const Bytes& p) {
  P2osState state;
  {
    MutexLock lock(mu);
    state = status.state;
  }
  if (state == P2osState::kSyncing) {
    if (p.size() == 1 && p[0] == sync_phase && sync_phase < 2) {
      ++sync_phase;
      return SendSync();
    }
    if (sync_phase == 2 && !p.empty() && p[0] == 2) {
      // SYNC2's answer: name, type and subtype, each NUL-terminated.
      std::string fields[3];
      size_t field = 0;
      for (size_t i = 1; i < p.size() && field < 3; ++i) {
        if (p[i] == 0) {
          ++field;
        } else {
          fields[field] += static_cast<char>(p[i]);
        }
      }
      Send(CommandPacket(Command::kOpen));
      Send(IntCommandPacket(Command::kEnable, 1));
      last_sip = Now();
      last_command = SteadyTime{};
      sent_vel_mmps = sent_rvel_degps = INT_MIN;
      backoff = options.reconnect_min;
      UpdateStatus([&](P2osStatus& s) LTNAV_REQUIRES(mu) {
        // A new link starts at rest: nothing requested before it resumes.
        deadman.Clear();
        s.state = P2osState::kConnected;
        s.unresponsive = false;
        s.robot_name = fields[0];
        s.robot_type = fields[1];
        s.robot_subtype = fields[2];
        s.last_error.clear();
        ++s.connects;
      });
      odometry_reset_pending = true;
      return;
    }
    // Out of sequence (a robot still open from an earlier session sends
    // SIPs): close its session and start again at SYNC0.
    Send(CommandPacket(Command::kClose));
    sync_phase = 0;
    return SendSync();
  }
  if (state != P2osState::kConnected) return;
  if (!p.empty() && p[0] == 0xFF) return Lost("robot reported a reset");
  if (!IsStandardSip(p)) return;
  const std::optional<StandardSip> sip = ParseStandardSip(p, options.params);
  if (!sip) return;
  last_sip = Now();
  if (odometry_reset_pending) {
    odometry.Reset();
    odometry_reset_pending = false;
  }
  const OdometryTracker::Pose pose = odometry.Update(*sip, options.params);
  const engine::Timestamp stamp = clock.Now();
  UpdateStatus([&](P2osStatus& s) {
    s.pose = pose;
    s.pose_stamp = stamp;
    s.linear_mps = 0.5 * (sip->left_wheel_mps + sip->right_wheel_mps);
    s.angular_radps = (sip->right_wheel_mps - sip->left_wheel_mps) * 1000.0 *
                      options.params.diff_conv / 2.0;
    s.battery_v = sip->battery_v;
    s.left_stall = sip->left_stall;
    s.right_stall = sip->right_stall;
    if (!s.left_stall && !s.right_stall) {
      s.stalled_since.reset();
    } else if (!s.stalled_since) {
      s.stalled_since = stamp;
    }
    s.motors_enabled = sip->motors_enabled;
    s.unresponsive = false;
    ++s.sips;
  });
}

void P2osBase::Impl::Tick() {
  if (stopping || shutting_down) return;
  const SteadyTime now = Now();
  P2osState state;
  double linear = 0.0, angular = 0.0;
  bool send_estop = false;
  {
    MutexLock lock(mu);
    state = status.state;
    send_estop = estop_pending;
    estop_pending = false;
    // The deadman: a request not renewed in time is zero on the wire.
    const CommandDeadman::Command c = deadman.Current(now);
    linear = c.linear_mps;
    angular = c.angular_radps;
    status.command_timeouts = deadman.timeouts();
  }
  if (state == P2osState::kSyncing) {
    if (now - sync_started > options.sync_timeout) {
      Lost("handshake timed out at SYNC" + std::to_string(sync_phase));
    } else if (now - sync_sent >= options.sync_step) {
      SendSync();
    }
  } else if (state == P2osState::kConnected) {
    if (now - last_sip > options.sip_timeout) {
      // The line may still carry our bytes: ask the robot to stop, let the
      // STOP leave, then close and reconnect.
      const std::string reason =
          "no SIP from the robot for " +
          std::to_string(
              std::chrono::duration_cast<milliseconds>(now - last_sip)
                  .count()) +
          " ms";
      UpdateStatus([&](P2osStatus& st) {
        st.state = P2osState::kDisconnected;
        st.last_error = reason;
      });
      Send(CommandPacket(Command::kStop));
      DrainThen(now + kDrainBudget,
                [self = shared_from_this(), reason] { self->Lost(reason); });
    } else {
      if (now - last_sip > options.sip_stale) {
        // The robot stopped reporting: it may still hear us, so zero goes
        // on the wire now, and the request is dropped (it does not resume
        // when the SIPs do).
        linear = angular = 0.0;
        UpdateStatus([&](P2osStatus& st) LTNAV_REQUIRES(mu) {
          if (!st.unresponsive) {
            st.unresponsive = true;
            st.last_error =
                "no SIP from the robot for " +
                std::to_string(
                    std::chrono::duration_cast<milliseconds>(now - last_sip)
                        .count()) +
                " ms";
          }
          deadman.Clear();
        });
      }
      if (send_estop) Send(CommandPacket(Command::kEStop));
      const int vel = static_cast<int>(
          std::lround(std::clamp(linear, -options.params.max_speed_mps,
                                 options.params.max_speed_mps) *
                      1000.0));
      const int rvel = static_cast<int>(std::lround(engine::RadToDeg(
          std::clamp(angular, -options.params.max_yaw_rate_radps,
                     options.params.max_yaw_rate_radps))));
      if (vel != sent_vel_mmps || rvel != sent_rvel_degps ||
          now - last_command >= options.refresh) {
        Send(IntCommandPacket(Command::kVel, vel));
        Send(IntCommandPacket(Command::kRvel, rvel));
        sent_vel_mmps = vel;
        sent_rvel_degps = rvel;
        last_command = now;
        UpdateStatus([&](P2osStatus& s) {
          s.commanded_linear_mps = vel / 1000.0;
          s.commanded_angular_radps = engine::DegToRad(rvel);
        });
      } else if (now - last_sent >= options.pulse) {
        Send(CommandPacket(Command::kPulse));
      }
    }
  }
  ArmTick();
}

void P2osBase::Impl::ArmTick() {
  if (stopping || shutting_down) return;
  tick.expires_after(options.cycle);
  tick.async_wait([self = shared_from_this()](boost::system::error_code ec) {
    if (!ec) self->Tick();
  });
}

void P2osBase::Impl::Send(Bytes packet) {
  if (!port.is_open()) return;
  if (writes.size() >= kMaxQueuedWrites) return;  // line stalled: drop
  writes.push_back(std::move(packet));
  last_sent = Now();
  if (!writing) WriteNext();
}

void P2osBase::Impl::WriteNext() {
  if (writes.empty() || !port.is_open()) {
    writing = false;
    return;
  }
  writing = true;
  net::async_write(
      port, net::buffer(writes.front()),
      [self = shared_from_this()](boost::system::error_code ec, size_t) {
        if (self->stopping) return;
        if (ec) {
          self->writing = false;
          if (ec == net::error::operation_aborted) return;
          return self->Lost("serial write: " + ec.message());
        }
        self->writes.pop_front();
        self->WriteNext();
      });
}

void P2osBase::Impl::DrainThen(SteadyTime deadline,
                               std::function<void()> then) {
  if ((writes.empty() && !writing) || !port.is_open() || Now() >= deadline) {
    return then();
  }
  drain.expires_after(milliseconds(5));
  drain.async_wait(
      [self = shared_from_this(), deadline,
       then = std::move(then)](boost::system::error_code ec) mutable {
        if (ec) return;
        self->DrainThen(deadline, std::move(then));
      });
}

void P2osBase::Impl::Lost(const std::string& reason) {
  boost::system::error_code ignored;
  port.close(ignored);
  writes.clear();
  writing = false;
  UpdateStatus([&](P2osStatus& s) LTNAV_REQUIRES(mu) {
    deadman.Clear();  // nothing requested before the loss resumes after it
    s.state = P2osState::kDisconnected;
    s.unresponsive = false;
    s.last_error = reason;
    s.commanded_linear_mps = 0.0;
    s.commanded_angular_radps = 0.0;
  });
  ScheduleReconnect();
}

void P2osBase::Impl::ScheduleReconnect() {
  if (stopping) return;
  retry.expires_after(backoff);
  backoff = std::min(backoff * 2, options.reconnect_max);
  retry.async_wait([self = shared_from_this()](boost::system::error_code ec) {
    if (!ec) self->Open();
  });
}

void P2osBase::Impl::Shutdown() {
  shutting_down = true;
  tick.cancel();
  retry.cancel();
  P2osState state;
  {
    MutexLock lock(mu);
    state = status.state;
  }
  if (state == P2osState::kConnected) {
    Send(CommandPacket(Command::kStop));
    Send(CommandPacket(Command::kClose));
  }
  DrainThen(Now() + kDrainBudget, [self = shared_from_this()] {
    self->stopping = true;
    boost::system::error_code ignored;
    self->port.close(ignored);
    self->drain.cancel();
    self->UpdateStatus([](P2osStatus& s) {
      s.state = P2osState::kStopped;
      s.commanded_linear_mps = 0.0;
      s.commanded_angular_radps = 0.0;
    });
  });
}

P2osBase::P2osBase(const P2osOptions& options, const Clock& clock)
    : impl_(std::make_shared<Impl>(options, clock)) {}

P2osBase::~P2osBase() { Stop(); }

void P2osBase::Start() {
  {
    MutexLock lock(impl_->mu);
    if (impl_->started) return;
    impl_->started = true;
  }
  net::post(impl_->ioc, [self = impl_] {
    self->Open();
    self->ArmTick();
  });
  impl_->thread = std::thread([self = impl_] { self->ioc.run(); });
}

void P2osBase::Stop() {
  if (!impl_->thread.joinable()) return;
  net::post(impl_->ioc, [self = impl_] { self->Shutdown(); });
  impl_->thread.join();
  // Handlers still queued hold the Impl; run them to completion.
  impl_->ioc.restart();
  impl_->ioc.run();
}

void P2osBase::SetVelocity(double linear_mps, double angular_radps) {
  MutexLock lock(impl_->mu);
  impl_->deadman.Request(linear_mps, angular_radps, Now());
}

void P2osBase::EmergencyStop() {
  {
    MutexLock lock(impl_->mu);
    impl_->deadman.Latch();
    impl_->estop_pending = true;
    impl_->status.estopped = true;
  }
  // Act now rather than at the next tick.
  net::post(impl_->ioc, [self = impl_] { self->Tick(); });
}

void P2osBase::ReleaseEmergencyStop() {
  MutexLock lock(impl_->mu);
  impl_->deadman.Release();
  impl_->status.estopped = false;
}

engine::Status P2osBase::Send(const VelocityCommand& command) {
  if (!std::isfinite(command.linear_mps) ||
      !std::isfinite(command.angular_radps)) {
    return engine::InvalidArgument("velocity command must be finite",
                                   "/velocity");
  }
  {
    MutexLock lock(impl_->mu);
    if (impl_->deadman.latched()) {
      return engine::FailedPrecondition("emergency stop is latched");
    }
    if (impl_->status.state != P2osState::kConnected) {
      return engine::FailedPrecondition(std::string("robot base is ") +
                                        P2osStateName(impl_->status.state));
    }
    if (impl_->status.unresponsive) {
      return engine::FailedPrecondition("robot base is unresponsive: " +
                                        impl_->status.last_error);
    }
  }
  SetVelocity(command.linear_mps, command.angular_radps);
  return {};
}

engine::Result<Odometry> P2osBase::ReadOdometry() {
  // Through a reference to the Impl, so the analysis can tell that the
  // mutex held is the one `s` needs.
  const Impl& impl = *impl_;
  MutexLock lock(impl.mu);
  const P2osStatus& s = impl.status;
  if (s.state != P2osState::kConnected || s.sips == 0) {
    return engine::Unavailable(std::string("no odometry: robot base is ") +
                               P2osStateName(s.state));
  }
  Odometry odometry;
  odometry.stamp = s.pose_stamp;
  odometry.odom_from_body = {s.pose.x_m, s.pose.y_m, s.pose.yaw_rad};
  odometry.linear_mps = s.linear_mps;
  odometry.angular_radps = s.angular_radps;
  odometry.stalled_since = s.stalled_since;
  return odometry;
}

BaseHealth P2osBase::health() const {
  // Through a reference to the Impl, so the analysis can tell that the
  // mutex held is the one `s` needs.
  const Impl& impl = *impl_;
  MutexLock lock(impl.mu);
  const P2osStatus& s = impl.status;
  BaseHealth h;
  h.state = P2osStateName(s.state);
  h.connects = s.connects;
  h.last_error = s.last_error;
  if (s.state == P2osState::kConnected) {
    h.link = s.unresponsive ? BaseHealth::Link::kUnresponsive
                            : BaseHealth::Link::kConnected;
    if (s.unresponsive) h.state = "unresponsive";
    if (s.sips > 0) h.battery_v = s.battery_v;
  } else {
    h.link = s.connects == 0 ? BaseHealth::Link::kNeverConnected
                             : BaseHealth::Link::kDisconnected;
  }
  return h;
}

P2osStatus P2osBase::status() const {
  MutexLock lock(impl_->mu);
  return impl_->status;
}

}  // namespace ltnav::drivers::p2os
