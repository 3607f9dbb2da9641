#include "server/api/request_guard.h"

#include <arpa/inet.h>

#include <algorithm>
#include <cctype>

#include "server/api/problem.h"
#include "server/api/request_kind.h"

namespace ltnav::server::api {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  return s;
}

std::string Trim(const std::string& s) {
  const size_t first = s.find_first_not_of(" \t");
  if (first == std::string::npos) return {};
  const size_t last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

bool IsIpLiteral(const std::string& host) {
  unsigned char buffer[16];
  return inet_pton(AF_INET, host.c_str(), buffer) == 1 ||
         inet_pton(AF_INET6, host.c_str(), buffer) == 1;
}

// The value of `key` in the first element of a Forwarded header
// (RFC 7239: `for=…;proto=https;host=robot.example, for=…`), unquoted.
std::string ForwardedParameter(const std::string& forwarded,
                               const std::string& key) {
  const std::string first = forwarded.substr(0, forwarded.find(','));
  size_t start = 0;
  while (start < first.size()) {
    size_t end = first.find(';', start);
    if (end == std::string::npos) end = first.size();
    const std::string pair = Trim(first.substr(start, end - start));
    const size_t eq = pair.find('=');
    if (eq != std::string::npos && Lower(Trim(pair.substr(0, eq))) == key) {
      std::string value = Trim(pair.substr(eq + 1));
      if (value.size() >= 2 && value.front() == '"' && value.back() == '"') {
        value = value.substr(1, value.size() - 2);
      }
      return value;
    }
    start = end + 1;
  }
  return {};
}

// The first item of a comma-separated header (X-Forwarded-* may be chained).
std::string FirstItem(const std::string& value) {
  return Trim(value.substr(0, value.find(',')));
}

RequestGuard::Decision Refuse(RequestGuard::Refusal reason, int status,
                              const std::string& type, const std::string& title,
                              const std::string& detail) {
  return RequestGuard::Decision{reason,
                                ProblemResponse(status, type, title, detail)};
}

}  // namespace

std::optional<std::string> NormaliseOrigin(const std::string& origin) {
  const size_t sep = origin.find("://");
  if (sep == std::string::npos) return std::nullopt;
  const std::string scheme = Lower(origin.substr(0, sep));
  if (scheme != "http" && scheme != "https") return std::nullopt;
  std::string authority = Lower(origin.substr(sep + 3));
  if (authority.empty() ||
      authority.find_first_of("/?#@ ") != std::string::npos) {
    return std::nullopt;
  }
  // Split host and port; an IPv6 literal is bracketed.
  std::string host = authority;
  std::string port;
  if (authority.front() == '[') {
    const size_t close = authority.find(']');
    if (close == std::string::npos) return std::nullopt;
    host = authority.substr(0, close + 1);
    const std::string rest = authority.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return std::nullopt;
      port = rest.substr(1);
    }
  } else if (const size_t colon = authority.rfind(':');
             colon != std::string::npos) {
    host = authority.substr(0, colon);
    port = authority.substr(colon + 1);
  }
  if (host.empty() || host == "[]") return std::nullopt;
  if (!port.empty() &&
      !std::all_of(port.begin(), port.end(),
                   [](unsigned char c) { return std::isdigit(c); })) {
    return std::nullopt;
  }
  if ((scheme == "http" && port == "80") ||
      (scheme == "https" && port == "443")) {
    port.clear();
  }
  return scheme + "://" + host + (port.empty() ? "" : ":" + port);
}

std::string HostWithoutPort(const std::string& host_header) {
  const std::string host = Lower(Trim(host_header));
  if (!host.empty() && host.front() == '[') {
    const size_t close = host.find(']');
    return close == std::string::npos ? host : host.substr(1, close - 1);
  }
  const size_t colon = host.find(':');
  // More than one colon without brackets is not a valid Host; keep it whole
  // so that it fails the checks below.
  if (colon != std::string::npos &&
      host.find(':', colon + 1) == std::string::npos) {
    return host.substr(0, colon);
  }
  return host;
}

RequestGuard::RequestGuard(Options options) : options_(std::move(options)) {
  for (const std::string& o : options_.allowed_origins) {
    if (std::optional<std::string> n = NormaliseOrigin(o))
      allowed_origins_.push_back(*n);
  }
  for (std::string& h : options_.allowed_hosts) h = Lower(h);
  if (std::optional<std::string> n = NormaliseOrigin(options_.public_origin)) {
    public_origin_ = *n;
    const std::string authority = n->substr(n->find("://") + 3);
    public_host_ = HostWithoutPort(authority);
  }
}

engine::Status RequestGuard::Validate(const Options& options) {
  for (size_t i = 0; i < options.allowed_origins.size(); ++i) {
    if (!NormaliseOrigin(options.allowed_origins[i])) {
      return engine::InvalidArgument(
          "allowed_origins entries must be origins like https://host[:port] "
          "(no path), got '" +
              options.allowed_origins[i] + "'",
          "/allowed_origins/" + std::to_string(i));
    }
  }
  for (size_t i = 0; i < options.allowed_hosts.size(); ++i) {
    const std::string& h = options.allowed_hosts[i];
    if (h.empty() || h.find_first_of(":/ @") != std::string::npos) {
      return engine::InvalidArgument(
          "allowed_hosts entries must be host names without port or scheme, "
          "got '" +
              h + "'",
          "/allowed_hosts/" + std::to_string(i));
    }
  }
  for (size_t i = 0; i < options.trusted_proxies.size(); ++i) {
    if (!IsIpLiteral(options.trusted_proxies[i])) {
      return engine::InvalidArgument(
          "trusted_proxies entries must be IP addresses, got '" +
              options.trusted_proxies[i] + "'",
          "/trusted_proxies/" + std::to_string(i));
    }
  }
  if (!options.public_origin.empty() &&
      !NormaliseOrigin(options.public_origin)) {
    return engine::InvalidArgument(
        "public_origin must be an origin like https://robot.example[:port] (no "
        "path), got '" +
            options.public_origin + "'",
        "/public_origin");
  }
  return {};
}

bool RequestGuard::TrustedProxy(const std::string& peer_address) const {
  if (peer_address.empty()) return false;
  // An IPv4 peer on a dual-stack socket reads "::ffff:a.b.c.d".
  const std::string v4_mapped = "::ffff:";
  const std::string peer = peer_address.rfind(v4_mapped, 0) == 0
                               ? peer_address.substr(v4_mapped.size())
                               : peer_address;
  return std::any_of(
      options_.trusted_proxies.begin(), options_.trusted_proxies.end(),
      [&](const std::string& p) { return Lower(p) == Lower(peer); });
}

std::optional<RequestGuard::Decision> RequestGuard::CheckHost(
    const Request& request) const {
  const std::string host_header = request.header("Host");
  // HTTP/1.0 clients may omit Host; a browser never does, so an absent Host
  // cannot be a rebinding.
  if (host_header.empty()) return std::nullopt;
  const std::string host = HostWithoutPort(host_header);
  if (IsIpLiteral(host) || host == "localhost" ||
      (!public_host_.empty() && host == public_host_) ||
      std::find(options_.allowed_hosts.begin(), options_.allowed_hosts.end(),
                host) != options_.allowed_hosts.end()) {
    return std::nullopt;
  }
  return Refuse(Refusal::kHost, 421, "misdirected-host", "Misdirected request",
                "this server does not answer for host '" + host +
                    "'; add it to allowed_hosts if it is the robot's own name");
}

bool RequestGuard::OriginIsOwnOrAllowed(const std::string& origin,
                                        const Request& request,
                                        const std::string& peer_address) const {
  const std::optional<std::string> normalised = NormaliseOrigin(origin);
  if (!normalised) return false;  // "null", garbage
  if (!public_origin_.empty() && *normalised == public_origin_) return true;
  for (const std::string& allowed : allowed_origins_) {
    if (*normalised == allowed) return true;
  }
  std::string scheme = "http";
  std::string host = Trim(request.header("Host"));
  if (TrustedProxy(peer_address)) {
    const std::string forwarded = request.header("Forwarded");
    std::string proto = ForwardedParameter(forwarded, "proto");
    std::string forwarded_host = ForwardedParameter(forwarded, "host");
    if (proto.empty()) proto = FirstItem(request.header("X-Forwarded-Proto"));
    if (forwarded_host.empty())
      forwarded_host = FirstItem(request.header("X-Forwarded-Host"));
    if (!proto.empty()) scheme = Lower(proto);
    if (!forwarded_host.empty()) host = forwarded_host;
  }
  if (host.empty()) return false;
  const std::optional<std::string> own = NormaliseOrigin(scheme + "://" + host);
  return own && *own == *normalised;
}

std::optional<RequestGuard::Decision> RequestGuard::Check(
    const Request& request, const std::string& peer_address) const {
  if (std::optional<Decision> host = CheckHost(request)) return host;
  if (!ChangesState(request.method) || EngagesEmergencyStop(request))
    return std::nullopt;
  const std::string origin = request.header("Origin");
  if (!origin.empty()) {
    if (OriginIsOwnOrAllowed(origin, request, peer_address))
      return std::nullopt;
    return Refuse(
        Refusal::kOrigin, 403, "forbidden-origin", "Forbidden origin",
        request.method + " " + request.path() + " from origin " + origin +
            " is refused: only the dashboard's own origin and allowed_origins "
            "may change the robot's state");
  }
  const std::string fetch_site = Lower(Trim(request.header("Sec-Fetch-Site")));
  if (fetch_site == "cross-site" || fetch_site == "same-site") {
    return Refuse(Refusal::kOrigin, 403, "forbidden-origin", "Forbidden origin",
                  request.method + " " + request.path() + " from a " +
                      fetch_site + " page is refused");
  }
  return std::nullopt;
}

std::optional<RequestGuard::Decision> RequestGuard::CheckHandshake(
    const Request& request, const std::string& peer_address) const {
  if (std::optional<Decision> host = CheckHost(request)) return host;
  const std::string origin = request.header("Origin");
  if (origin.empty() || OriginIsOwnOrAllowed(origin, request, peer_address)) {
    return std::nullopt;
  }
  return Refuse(Refusal::kOrigin, 403, "forbidden-origin", "Forbidden origin",
                "origin " + origin + " may not open " + request.path());
}

}  // namespace ltnav::server::api
