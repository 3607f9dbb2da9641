#include "drivers/base_spec.h"

#include <arpa/inet.h>

namespace ltnav::drivers {
namespace {

bool IsIpLiteral(const std::string& host) {
  unsigned char buf[16];
  return inet_pton(AF_INET, host.c_str(), buf) == 1 ||
         inet_pton(AF_INET6, host.c_str(), buf) == 1;
}

engine::Error Bad(const std::string& text, const std::string& why) {
  return engine::InvalidArgument(
      "base must be sim, p2os:DEVICE or udp:HOST:PORT (" + why + "), got '" +
          text + "'",
      "/base");
}

}  // namespace

std::string BaseSpec::ToString() const {
  switch (kind) {
    case Kind::kSim:
      return "sim";
    case Kind::kP2os:
      return "p2os:" + device;
    case Kind::kUdp: {
      const bool v6 = host.find(':') != std::string::npos;
      return "udp:" + (v6 ? "[" + host + "]" : host) + ":" +
             std::to_string(port);
    }
  }
  return "sim";
}

engine::Result<BaseSpec> ParseBaseSpec(const std::string& text) {
  BaseSpec spec;
  if (text == "sim") return spec;
  if (text.rfind("p2os:", 0) == 0) {
    spec.kind = BaseSpec::Kind::kP2os;
    spec.device = text.substr(5);
    if (spec.device.empty() || spec.device[0] != '/') {
      return Bad(text, "the device must be an absolute path");
    }
    return spec;
  }
  if (text.rfind("udp:", 0) == 0) {
    spec.kind = BaseSpec::Kind::kUdp;
    std::string rest = text.substr(4);
    const size_t colon = rest.rfind(':');
    if (colon == std::string::npos) return Bad(text, "missing :PORT");
    spec.host = rest.substr(0, colon);
    if (spec.host.size() > 2 && spec.host.front() == '[' &&
        spec.host.back() == ']') {
      spec.host = spec.host.substr(1, spec.host.size() - 2);
    }
    if (!IsIpLiteral(spec.host)) return Bad(text, "HOST must be an IP address");
    const std::string port = rest.substr(colon + 1);
    if (port.empty() || port.size() > 5 ||
        port.find_first_not_of("0123456789") != std::string::npos) {
      return Bad(text, "PORT must be a number");
    }
    spec.port = std::stoi(port);
    if (spec.port < 1 || spec.port > 65535)
      return Bad(text, "PORT must be in [1, 65535]");
    return spec;
  }
  return Bad(text, "unknown kind");
}

}  // namespace ltnav::drivers
