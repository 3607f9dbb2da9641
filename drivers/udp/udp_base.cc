#include "drivers/udp/udp_base.h"

#include <algorithm>
#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/udp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <thread>

#include "drivers/command_deadman.h"
#include "engine/common/thread_annotations.h"
#include "engine/common/validate.h"

namespace ltnav::drivers::udp {
namespace {

namespace net = boost::asio;
using net::ip::udp;
using SteadyTime = std::chrono::steady_clock::time_point;
using std::chrono::milliseconds;

SteadyTime Now() { return std::chrono::steady_clock::now(); }

}  // namespace

engine::Status UdpBaseOptions::Validate() const {
  boost::system::error_code ec;
  net::ip::make_address(host, ec);
  if (ec) {
    return engine::InvalidArgument(
        "host must be an IP address, got '" + host + "'", "/host");
  }
  return engine::FirstError({
      engine::RequireInRange("port", port, 1, 65535),
      engine::Require(command_timeout.count() > 0, "command_timeout_ms", "> 0",
                      command_timeout.count()),
      engine::Require(period.count() > 0, "period_ms", "> 0", period.count()),
      engine::Require(odometry_timeout.count() > 0, "odometry_timeout_ms",
                      "> 0", odometry_timeout.count()),
      engine::RequirePositive("max_speed_mps", max_speed_mps),
      engine::RequirePositive("max_yaw_rate_radps", max_yaw_rate_radps),
  });
}

std::string FormatCmdVel(uint64_t seq, double linear_mps,
                         double angular_radps) {
  char line[96];
  std::snprintf(line, sizeof(line), "CMDVEL %llu %.6f %.6f\n",
                static_cast<unsigned long long>(seq), linear_mps,
                angular_radps);
  return line;
}

std::optional<UdpOdometry> ParseOdom(const std::string& datagram) {
  std::istringstream in(datagram);
  in.imbue(std::locale::classic());
  std::string tag;
  UdpOdometry o;
  if (!(in >> tag) || tag != "ODOM") return std::nullopt;
  if (!(in >> o.seq >> o.x_m >> o.y_m >> o.yaw_rad >> o.linear_mps >>
        o.angular_radps)) {
    return std::nullopt;
  }
  std::string rest;
  if (in >> rest) return std::nullopt;  // trailing garbage
  for (double v : {o.x_m, o.y_m, o.yaw_rad, o.linear_mps, o.angular_radps}) {
    if (!std::isfinite(v)) return std::nullopt;
  }
  return o;
}

struct UdpBase::Impl : std::enable_shared_from_this<UdpBase::Impl> {
  Impl(const UdpBaseOptions& o, const Clock& c)
      : options(o), clock(c), socket(ioc), timer(ioc) {}

  void Tick();
  void Receive();
  void SendCommand(double linear, double angular);

  const UdpBaseOptions options;
  const Clock& clock;
  net::io_context ioc;
  udp::socket socket;
  udp::endpoint robot;
  net::steady_timer timer;
  std::thread thread;
  std::array<char, 512> rx{};
  udp::endpoint sender;
  uint64_t seq = 0;            // io thread only
  SteadyTime last_odometry{};  // io thread only
  bool stopping = false;       // io thread only

  mutable Mutex mu;
  UdpBaseStatus status LTNAV_GUARDED_BY(mu);
  CommandDeadman deadman LTNAV_GUARDED_BY(mu){options.command_timeout};
};

void UdpBase::Impl::SendCommand(double linear, double angular) {
  const std::string line = FormatCmdVel(++seq, linear, angular);
  boost::system::error_code ec;
  socket.send_to(net::buffer(line), robot, 0, ec);
  MutexLock lock(mu);
  if (ec) {
    status.last_error = "send: " + ec.message();
    return;
  }
  status.commanded_linear_mps = linear;
  status.commanded_angular_radps = angular;
  ++status.sent;
}

void UdpBase::Impl::Tick() {
  if (stopping) return;
  double linear = 0.0, angular = 0.0;
  const SteadyTime now = Now();
  {
    MutexLock lock(mu);
    const CommandDeadman::Command c = deadman.Current(now);
    linear =
        std::clamp(c.linear_mps, -options.max_speed_mps, options.max_speed_mps);
    angular = std::clamp(c.angular_radps, -options.max_yaw_rate_radps,
                         options.max_yaw_rate_radps);
    status.command_timeouts = deadman.timeouts();
    if (status.odometry && now - last_odometry > options.odometry_timeout) {
      status.odometry.reset();
      status.last_error = "no odometry from the robot";
      deadman.Clear();  // a robot answering again starts at rest
    }
  }
  // Always send: the robot's own deadman needs the stream, zero included.
  SendCommand(linear, angular);
  timer.expires_after(options.period);
  timer.async_wait([self = shared_from_this()](boost::system::error_code ec) {
    if (!ec) self->Tick();
  });
}

void UdpBase::Impl::Receive() {
  socket.async_receive_from(
      net::buffer(rx), sender,
      [self = shared_from_this()](boost::system::error_code ec, size_t n) {
        if (self->stopping || ec == net::error::operation_aborted) return;
        if (!ec) {
          const std::optional<UdpOdometry> odom =
              ParseOdom(std::string(self->rx.data(), n));
          MutexLock lock(self->mu);
          if (odom && self->sender.address() == self->robot.address()) {
            self->status.odometry = odom;
            ++self->status.odometry_datagrams;
            self->status.odometry_stamp = self->clock.Now();
            self->last_odometry = Now();
          } else {
            ++self->status.bad_datagrams;
          }
        }
        self->Receive();
      });
}

UdpBase::UdpBase(const UdpBaseOptions& options, const Clock& clock)
    : impl_(std::make_shared<Impl>(options, clock)) {}

UdpBase::~UdpBase() { Stop(); }

engine::Status UdpBase::Start() {
  if (engine::Status s = impl_->options.Validate(); !s) return s;
  if (impl_->thread.joinable()) return {};
  boost::system::error_code ec;
  impl_->robot =
      udp::endpoint(net::ip::make_address(impl_->options.host),
                    static_cast<unsigned short>(impl_->options.port));
  impl_->socket.open(impl_->robot.protocol(), ec);
  if (ec)
    return engine::Unavailable("cannot open a UDP socket: " + ec.message());
  net::post(impl_->ioc, [self = impl_] {
    self->Receive();
    self->Tick();
  });
  impl_->thread = std::thread([self = impl_] { self->ioc.run(); });
  return {};
}

void UdpBase::Stop() {
  if (!impl_->thread.joinable()) return;
  net::post(impl_->ioc, [self = impl_] {
    self->SendCommand(0.0, 0.0);  // the last word is "stop"
    self->stopping = true;
    self->timer.cancel();
    boost::system::error_code ignored;
    self->socket.close(ignored);
  });
  impl_->thread.join();
  impl_->ioc.restart();
  impl_->ioc.run();
}

void UdpBase::SetVelocity(double linear_mps, double angular_radps) {
  MutexLock lock(impl_->mu);
  impl_->deadman.Request(linear_mps, angular_radps, Now());
}

void UdpBase::EmergencyStop() {
  {
    MutexLock lock(impl_->mu);
    impl_->deadman.Latch();
    impl_->status.estopped = true;
  }
  net::post(impl_->ioc, [self = impl_] {
    if (!self->stopping) self->SendCommand(0.0, 0.0);
  });
}

void UdpBase::ReleaseEmergencyStop() {
  MutexLock lock(impl_->mu);
  impl_->deadman.Release();
  impl_->status.estopped = false;
}

engine::Status UdpBase::Send(const VelocityCommand& command) {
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
  }
  SetVelocity(command.linear_mps, command.angular_radps);
  return {};
}

engine::Result<Odometry> UdpBase::ReadOdometry() {
  MutexLock lock(impl_->mu);
  if (!impl_->status.odometry) {
    return engine::Unavailable("no odometry from the robot at " +
                               impl_->options.host);
  }
  const UdpOdometry& o = *impl_->status.odometry;
  Odometry odometry;
  odometry.stamp = impl_->status.odometry_stamp;
  odometry.odom_from_body = {o.x_m, o.y_m, o.yaw_rad};
  odometry.linear_mps = o.linear_mps;
  odometry.angular_radps = o.angular_radps;
  return odometry;
}

BaseHealth UdpBase::health() const {
  // Through a reference to the Impl, so the analysis can tell that the
  // mutex held is the one `s` needs.
  const Impl& impl = *impl_;
  MutexLock lock(impl.mu);
  const UdpBaseStatus& s = impl.status;
  BaseHealth h;
  h.connects = s.odometry_datagrams > 0 ? 1 : 0;
  h.last_error = s.last_error;
  if (s.odometry) {
    h.link = BaseHealth::Link::kConnected;
    h.state = "connected";
  } else if (s.odometry_datagrams > 0) {
    h.link = BaseHealth::Link::kUnresponsive;
    h.state = "no odometry";
  } else {
    h.link = BaseHealth::Link::kNeverConnected;
    h.state = "waiting for odometry";
    if (h.last_error.empty())
      h.last_error = "no ODOM from " + impl.options.host + " yet";
  }
  return h;
}

UdpBaseStatus UdpBase::status() const {
  MutexLock lock(impl_->mu);
  return impl_->status;
}

}  // namespace ltnav::drivers::udp
