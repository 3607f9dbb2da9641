#pragma once

// Configuration of `ltnav serve`: built-in defaults, overridden by a JSON
// configuration file (--config FILE), overridden by flags. Every quantity
// names its unit (server/README.md). Documented in README.md and
// deploy/config/ltnav.example.json.

#include <string>
#include <vector>

#include "engine/common/result.h"
#include "server/api/request_guard.h"
#include "server/log.h"

namespace ltnav::server {

struct ServeConfig {
  std::string address = "127.0.0.1";  // IPv4 or IPv6 literal to bind
  int port = 8080;                    // 0 picks a free port
  std::string data_dir = "./ltnav-data";
  std::string web_dir;  // empty: the dashboard folder found next to the binary
  LogLevel log_level = LogLevel::kInfo;
  std::string base = "sim";    // robot base: sim, p2os:DEVICE, udp:HOST:PORT
  std::string camera = "sim";  // sim, none, replay:PATH, capture:DEVICE
  // Ring calibration file (ltnav vision calibrate) of a replay or capture
  // camera; empty: estimated from the camera's first frame.
  std::string camera_calibration;
  std::string world = "indoor-lab";  // simulated world name or file
  // Simulated seconds per wall second (tests run the simulator faster).
  double sim_speed = 1.0;
  int64_t body_limit_bytes = 1 << 20;  // largest accepted request body
  double read_timeout_s = 30.0;        // idle connection closes after this
  int max_connections = 64;            // concurrent HTTP connections
  double shutdown_timeout_s = 1.0;     // SIGTERM to exit, at most
  // Browser requests (server/api/request_guard.h): origins besides the
  // server's own that may change state and open the streams, e.g.
  // "https://app.foxglove.dev"; host names `Host` may carry besides IP
  // literals and localhost (the robot's DNS names); reverse proxies (IP
  // addresses) whose Forwarded / X-Forwarded-Proto headers are believed; the
  // URL operators open, when a proxy serves it. Lists: comma-separated flags.
  std::vector<std::string> allowed_origins;
  std::vector<std::string> allowed_hosts;
  std::vector<std::string> trusted_proxies;
  std::string public_origin;
  int64_t header_limit_bytes = 8192;      // request line + headers (431 beyond)
  int64_t ws_message_limit_bytes = 4096;  // a WebSocket client's message
  int max_ws_clients = 64;                // stream + Foxglove clients
  // Security (README "Security"): bound to anything but loopback, or with
  // auth_required, every mutating request and every stream handshake needs
  // `Authorization: Bearer <auth_token>` (or a ticket). Without a token such
  // a server refuses to start. auth_token_file: a file whose first line is
  // the token (preferred: a flag shows in `ps`). Never logged.
  std::string auth_token;
  std::string auth_token_file;
  bool auth_required = false;  // force auth on loopback too (tests)
  // Names this robot in health, /metrics and Foxglove; empty: the host name
  // (or "ltnav" when that is no valid name). 1-63 of [A-Za-z0-9._-].
  std::string robot_name;
  // Not a key: where LoadAuthTokenFile found the token, for the log (never
  // the token itself); empty without one.
  std::string auth_token_source;

  // True when the API needs the bearer token: auth_required or an address
  // other than 127.0.0.0/8 and ::1.
  bool AuthRequired() const;

  // The request guard's settings.
  api::RequestGuard::Options GuardOptions() const;

  // Checks every field; the error names the field (as JSON pointer), the
  // value and the rule.
  engine::Status Validate() const;
};

// `robot_name`, or the host name when it is empty and a valid name, else
// "ltnav".
std::string ResolveRobotName(const ServeConfig& config);

// Applies the JSON object in `text` over `config`. Unknown keys and values of
// the wrong type are errors naming the key; `source` names the file.
engine::Status ApplyConfigJson(const std::string& text,
                               const std::string& source, ServeConfig& config);

// Parses `serve` arguments (after the subcommand) over the defaults; reads
// --config FILE first so flags win, then finds the token
// (LoadAuthTokenFile). Sets `help` when --help was given.
engine::Result<ServeConfig> ParseServeArgs(const std::vector<std::string>& args,
                                           bool& help);

// Finds the bearer token, first match wins: the systemd credential
// $CREDENTIALS_DIRECTORY/token (when the variable is set and the file is
// there and not empty), then `auth_token_file`, then `auth_token`. A file's
// token is its first line, trimmed. An error names the file when it cannot
// be read or its first line is empty, or when both auth_token and
// auth_token_file are set (without a credential).
engine::Status LoadAuthTokenFile(ServeConfig& config);

// The credential's name in the unit's LoadCredential=token:/etc/ltnav/token.
inline constexpr char kTokenCredential[] = "token";

// The --help text of `ltnav serve`.
std::string ServeUsage();

}  // namespace ltnav::server
