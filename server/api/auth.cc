#include "server/api/auth.h"

#include <nlohmann/json.hpp>
#include <random>
#include <vector>

#include "server/api/problem.h"
#include "server/api/request_kind.h"

namespace ltnav::server::api {
namespace {

constexpr char kBearerPrefix[] = "Bearer ";
constexpr size_t kTicketBytes = 16;  // 128 random bits

// Compares without an early exit, so the time taken does not reveal how
// much of a guess was right; only the length leaks.
bool ConstantTimeEquals(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const size_t n = std::max(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  return diff == 0;
}

}  // namespace

Response Unauthorized(const std::string& detail) {
  Response r = ProblemResponse(401, "unauthorized", "Unauthorized", detail);
  r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"ltnav\"");
  return r;
}

std::string QueryValue(const std::string& query, const std::string& name) {
  size_t start = 0;
  while (start <= query.size()) {
    size_t end = query.find('&', start);
    if (end == std::string::npos) end = query.size();
    const std::string pair = query.substr(start, end - start);
    const size_t eq = pair.find('=');
    if (eq != std::string::npos && pair.compare(0, eq, name) == 0 &&
        eq == name.size()) {
      return pair.substr(eq + 1);
    }
    start = end + 1;
  }
  return {};
}

Authenticator::Authenticator(const Options& options,
                             const drivers::Clock& clock)
    : options_(options), clock_(clock) {}

bool Authenticator::BearerMatches(const std::string& authorization) const {
  if (options_.token.empty()) return false;
  const size_t prefix = sizeof(kBearerPrefix) - 1;
  if (authorization.size() < prefix ||
      authorization.compare(0, prefix, kBearerPrefix) != 0) {
    return false;
  }
  return ConstantTimeEquals(authorization.substr(prefix), options_.token);
}

std::optional<Response> Authenticator::CheckRequest(
    const Request& request) const {
  if (!options_.required || !ChangesState(request.method)) return std::nullopt;
  // Safety before security: whoever can reach the robot may stop it (an
  // operator whose token expired, a page still asking for one). Engaging the
  // e-stop only ever stops motion; releasing it needs the token.
  if (EngagesEmergencyStop(request)) return std::nullopt;
  const std::string authorization = request.header("Authorization");
  if (BearerMatches(authorization)) return std::nullopt;
  CountFailure();
  return Unauthorized(authorization.empty()
                          ? request.method + " " + request.path() +
                                " needs an Authorization: Bearer token"
                          : "the bearer token is not valid");
}

std::optional<Response> Authenticator::CheckHandshake(
    const std::string& authorization, const std::string& query) {
  if (!options_.required) return std::nullopt;
  if (BearerMatches(authorization)) return std::nullopt;
  const std::string ticket = QueryValue(query, "ticket");
  if (!ticket.empty() && RedeemTicket(ticket)) return std::nullopt;
  CountFailure();
  if (!ticket.empty()) {
    return Unauthorized("the ticket is unknown, expired or already used");
  }
  return Unauthorized(
      authorization.empty()
          ? "the stream needs an Authorization: Bearer token or "
            "?ticket= from POST /api/v1/auth/ticket"
          : "the bearer token is not valid");
}

std::string Authenticator::IssueTicket() {
  static constexpr char kHex[] = "0123456789abcdef";
  std::random_device random;  // the kernel's CSPRNG on Linux
  std::string ticket;
  for (size_t i = 0; i < kTicketBytes / 4; ++i) {
    uint32_t word = random();
    for (int k = 0; k < 8; ++k, word >>= 4) ticket.push_back(kHex[word & 0xF]);
  }
  const engine::Timestamp now = clock_.Now();
  MutexLock lock(mu_);
  std::erase_if(tickets_, [now](const auto& t) { return t.second <= now; });
  while (tickets_.size() >= options_.max_tickets) {
    auto oldest = tickets_.begin();
    for (auto it = tickets_.begin(); it != tickets_.end(); ++it) {
      if (it->second < oldest->second) oldest = it;
    }
    tickets_.erase(oldest);
  }
  tickets_[ticket] = now + options_.ticket_ttl;
  return ticket;
}

bool Authenticator::RedeemTicket(const std::string& ticket) {
  const engine::Timestamp now = clock_.Now();
  MutexLock lock(mu_);
  auto it = tickets_.find(ticket);
  if (it == tickets_.end()) return false;
  const bool valid = now < it->second;
  tickets_.erase(it);  // single use, and an expired one is gone as well
  return valid;
}

uint64_t Authenticator::failures() const {
  MutexLock lock(mu_);
  return failures_;
}

void Authenticator::CountFailure() const {
  MutexLock lock(mu_);
  ++failures_;
}

void AddAuthRoutes(RouteTable& routes, Authenticator& auth) {
  routes.Add("GET", "/api/v1/auth", [&auth](const Request&, const PathParams&) {
    Response r;
    r.body = nlohmann::json{{"required", auth.required()}}.dump();
    r.headers.emplace_back("Cache-Control", "no-store");
    return r;
  });
  routes.Add(
      "POST", "/api/v1/auth/ticket",
      [&auth](const Request&, const PathParams&) {
        const std::string ticket = auth.IssueTicket();
        Response r;
        r.body =
            nlohmann::json{
                {"ticket", ticket},
                {"expires_in_s",
                 std::chrono::duration<double>(auth.ticket_ttl()).count()}}
                .dump();
        r.headers.emplace_back("Cache-Control", "no-store");
        return r;
      });
}

}  // namespace ltnav::server::api
