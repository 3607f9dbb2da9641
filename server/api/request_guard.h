#pragma once

// Refuses requests that a browser was tricked into sending, before they have
// any effect. Two attacks matter for a robot on an operator's network:
//
// - Cross-site requests. A page of any other site the operator's browser
//   visits may POST to the robot: a POST without a body (or with a form
//   body) needs no CORS preflight, so the browser sends it and only hides
//   the answer. Every state-changing request (any method but GET, HEAD and
//   OPTIONS) that carries an `Origin` other than the server's own or one in
//   `allowed_origins` is refused with 403; `Origin: null` (sandboxed frames,
//   file: pages) is foreign, and so is `Sec-Fetch-Site: cross-site` or
//   `same-site` on a request without `Origin`. A request without either
//   header is not a browser's (curl, scripts, the Python client) and passes;
//   the bearer-token rules still apply to it. Engaging the e-stop
//   (POST /api/v1/estop) is open to every origin: whoever can reach the robot
//   may stop it.
// - DNS rebinding. An attacker's name first resolves to their server, then to
//   the robot's address: the attacker's page is then same-origin with the
//   robot as far as the browser knows, and may send JSON and read answers.
//   Its requests still name the attacker's host, so `Host` must be an IP
//   literal, `localhost`, or a name in `allowed_hosts` (the robot's own DNS
//   names, which the operator chooses), else 421 Misdirected Request. This
//   holds for every request and for WebSocket handshakes.
//
// The server's own origin is `http://` + Host, or, for a request that came
// through a proxy in `trusted_proxies` (by the peer's IP address), the scheme
// and host the proxy reports in `Forwarded: proto=…;host=…` or
// `X-Forwarded-Proto` / `X-Forwarded-Host`. `public_origin`, when set, is
// always the server's own too (the URL operators type, e.g. behind a TLS
// proxy), and its host is an allowed host.
//
// Origins compare as RFC 6454 serialisations: scheme and host
// case-insensitively, a default port (80 for http, 443 for https) the same
// as none. No I/O, no Beast: the HTTP layer calls it with what it read.
// Immutable after construction, so thread-safe.

#include <optional>
#include <string>
#include <vector>

#include "engine/common/result.h"
#include "server/api/http_types.h"

namespace ltnav::server::api {

class RequestGuard {
 public:
  struct Options {
    // Browser origins ("scheme://host[:port]") besides the server's own that
    // may send state-changing requests and open the streams.
    std::vector<std::string> allowed_origins;
    // Host names (without port) that `Host` may carry besides IP literals and
    // localhost: the robot's DNS names.
    std::vector<std::string> allowed_hosts;
    // IP addresses of reverse proxies whose forwarding headers are believed.
    std::vector<std::string> trusted_proxies;
    // The URL operators open ("https://robot.example"), or empty.
    std::string public_origin;
  };

  // Why a request was refused, for /metrics.
  enum class Refusal { kHost, kOrigin };

  struct Decision {
    Refusal reason;
    Response response;  // the problem to answer with
  };

  explicit RequestGuard(Options options);

  // Checks an HTTP request from `peer_address` (the TCP peer's IP address as
  // text). nullopt when it may proceed.
  std::optional<Decision> Check(const Request& request,
                                const std::string& peer_address) const;

  // Checks a WebSocket handshake: the Host rule, and an `Origin`, when sent,
  // must be the server's own or allowed (a handshake is a GET, but it opens
  // a channel that reads telemetry and can command the robot).
  std::optional<Decision> CheckHandshake(const Request& request,
                                         const std::string& peer_address) const;

  // Checks the options: every origin a valid "http(s)://host[:port]",
  // every proxy an IP address, every host name non-empty without a port.
  // `field` prefixes are the configuration keys.
  static engine::Status Validate(const Options& options);

 private:
  std::optional<Decision> CheckHost(const Request& request) const;
  bool OriginIsOwnOrAllowed(const std::string& origin, const Request& request,
                            const std::string& peer_address) const;
  bool TrustedProxy(const std::string& peer_address) const;

  Options options_;
  std::vector<std::string> allowed_origins_;  // normalised
  std::string public_origin_;                 // normalised, or empty
  std::string public_host_;                   // its host, or empty
};

// "Scheme://host[:port]" in RFC 6454 form: lower-case scheme and host, the
// default port dropped. nullopt when `origin` is not an http(s) origin (a
// path, a query, user info or an empty host make it invalid).
std::optional<std::string> NormaliseOrigin(const std::string& origin);

// The host part of a Host header value ("robot:8080" → "robot",
// "[::1]:8080" → "::1"), lower-case.
std::string HostWithoutPort(const std::string& host_header);

}  // namespace ltnav::server::api
