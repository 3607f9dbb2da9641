#pragma once

// Configuration of `ltnav serve`: built-in defaults, overridden by a JSON
// configuration file (--config FILE), overridden by flags. Every quantity
// names its unit (STYLE §7). Documented in README.md and
// deploy/config/ltnav.example.json.

#include <string>
#include <vector>

#include "engine/common/result.h"
#include "server/log.h"

namespace ltnav::server {

struct ServeConfig {
  std::string address = "127.0.0.1";  // IPv4 or IPv6 literal to bind
  int port = 8080;                    // 0 picks a free port
  std::string data_dir = "./ltnav-data";
  std::string web_dir;  // empty: the dashboard folder found next to the binary
  LogLevel log_level = LogLevel::kInfo;
  std::string base = "sim";  // robot base: sim, p2os:DEVICE, udp:HOST:PORT
  std::string camera = "sim";  // sim, none, replay:PATH, capture:DEVICE
  std::string world = "indoor-lab";  // simulated world name or file
  // Simulated seconds per wall second (tests run the simulator faster).
  double sim_speed = 1.0;
  int64_t body_limit_bytes = 1 << 20;  // largest accepted request body
  double read_timeout_s = 30.0;        // idle connection closes after this
  int max_connections = 64;            // concurrent HTTP connections
  double shutdown_timeout_s = 1.0;     // SIGTERM to exit, at most
  // Browser origins besides the server's own that may open the stream,
  // e.g. "http://laptop.local:5173". Flag: comma-separated.
  std::vector<std::string> allowed_origins;

  // Checks every field; the error names the field (as JSON pointer), the
  // value and the rule.
  engine::Status Validate() const;
};

// Applies the JSON object in `text` over `config`. Unknown keys and values of
// the wrong type are errors naming the key; `source` names the file.
engine::Status ApplyConfigJson(const std::string& text,
                               const std::string& source, ServeConfig& config);

// Parses `serve` arguments (after the subcommand) over the defaults; reads
// --config FILE first so flags win. Sets `help` when --help was given.
engine::Result<ServeConfig> ParseServeArgs(const std::vector<std::string>& args,
                                           bool& help);

// The --help text of `ltnav serve`.
std::string ServeUsage();

}  // namespace ltnav::server
