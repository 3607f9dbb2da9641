#pragma once

// Bearer-token authentication of the API (README "Security").
// When auth is required (the server is bound to a non-loopback address, or
// `auth_required` is set) every mutating request (POST, PUT, PATCH, DELETE)
// and every stream handshake must carry `Authorization: Bearer <token>`;
// engaging the e-stop (POST /api/v1/estop) never does, releasing it does.
// A browser cannot set headers on a WebSocket, so it first POSTs
// /api/v1/auth/ticket (with the token) and opens the stream with
// `?ticket=<ticket>`: a ticket is random, single use and short-lived.
// The token is compared in constant time and never logged or echoed.
// Thread-safe.

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>

#include "drivers/clock.h"
#include "engine/common/thread_annotations.h"
#include "server/api/http_types.h"
#include "server/api/route_table.h"

namespace ltnav::server::api {

class Authenticator {
 public:
  struct Options {
    bool required = false;
    std::string token;  // must be non-empty when required
    std::chrono::milliseconds ticket_ttl{30000};
    size_t max_tickets = 256;  // outstanding; the oldest goes beyond
  };

  // `clock` must outlive the authenticator.
  Authenticator(const Options& options, const drivers::Clock& clock);

  bool required() const { return options_.required; }
  std::chrono::milliseconds ticket_ttl() const { return options_.ticket_ttl; }

  // True when `authorization` is "Bearer <token>" with the configured token
  // (constant time in the token's length). False when no token is set.
  bool BearerMatches(const std::string& authorization) const;

  // For an HTTP request through the router: nullopt when it may proceed,
  // else the 401 problem (with WWW-Authenticate: Bearer). GET, HEAD and
  // OPTIONS pass; so does everything when auth is not required.
  std::optional<Response> CheckRequest(const Request& request) const;

  // For a WebSocket handshake: a matching bearer header or a valid ticket
  // in the query (`?ticket=`, consumed). nullopt when it may proceed, else
  // the 401 problem.
  std::optional<Response> CheckHandshake(const std::string& authorization,
                                         const std::string& query);

  // A new single-use ticket valid for ticket_ttl.
  std::string IssueTicket() LTNAV_EXCLUDES(mu_);
  // True (and the ticket is spent) when `ticket` was issued, not yet used
  // and not expired.
  bool RedeemTicket(const std::string& ticket) LTNAV_EXCLUDES(mu_);

  uint64_t failures() const LTNAV_EXCLUDES(mu_);  // 401s answered

 private:
  void CountFailure() const LTNAV_EXCLUDES(mu_);

  const Options options_;
  const drivers::Clock& clock_;
  mutable Mutex mu_;
  // Each unspent ticket and when it expires.
  std::unordered_map<std::string, engine::Timestamp> tickets_
      LTNAV_GUARDED_BY(mu_);
  mutable uint64_t failures_ LTNAV_GUARDED_BY(mu_) = 0;
};

// The 401 problem: WWW-Authenticate: Bearer, detail says what was missing.
Response Unauthorized(const std::string& detail);

// GET /api/v1/auth → {required}; POST /api/v1/auth/ticket → {ticket,
// expires_in_s} (a POST, so the router has checked the bearer token).
// `auth` must outlive the routes.
void AddAuthRoutes(RouteTable& routes, Authenticator& auth);

// The value of `name` in a query string "a=1&ticket=xyz" (no decoding:
// tickets are hex), or empty.
std::string QueryValue(const std::string& query, const std::string& name);

}  // namespace ltnav::server::api
