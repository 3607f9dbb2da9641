#include "drivers/base_factory.h"

#include "drivers/p2os/p2os_base.h"
#include "drivers/udp/udp_base.h"

namespace ltnav::drivers {

engine::Result<std::unique_ptr<RobotBase>> StartHardwareBase(
    const BaseSpec& spec, const Clock& clock) {
  switch (spec.kind) {
    case BaseSpec::Kind::kP2os: {
      p2os::P2osOptions options;
      options.device = spec.device;
      if (engine::Status s = options.Validate(); !s) return s.error();
      auto base = std::make_unique<p2os::P2osBase>(options, clock);
      base->Start();
      return std::unique_ptr<RobotBase>(std::move(base));
    }
    case BaseSpec::Kind::kUdp: {
      udp::UdpBaseOptions options;
      options.host = spec.host;
      options.port = spec.port;
      auto base = std::make_unique<udp::UdpBase>(options, clock);
      if (engine::Status s = base->Start(); !s) return s.error();
      return std::unique_ptr<RobotBase>(std::move(base));
    }
    case BaseSpec::Kind::kSim:
      break;
  }
  return engine::InvalidArgument(
      "the simulated base is built with its simulator", "/base");
}

}  // namespace ltnav::drivers
