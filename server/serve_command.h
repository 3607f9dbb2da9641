#pragma once

#include <string>
#include <vector>

#include "server/cli/serve_config.h"

namespace ltnav::server {

// `ltnav serve`: opens the data directory and its SQLite file, starts the
// HTTP server, prints "listening on http://ADDR:PORT" on stdout and serves
// until SIGINT/SIGTERM. Returns the process exit code.
int RunServe(const ServeConfig& config);

// The dashboard folder: `configured` when set, else the first of
// <exe>/../share/ltnav/web, <exe>/web and the source tree's web/ that holds
// index.html. Empty when none does.
std::string FindWebDir(const std::string& configured);

// Where shipped simulator worlds are looked up by name: the installed
// <exe>/../share/ltnav/worlds and the source tree's drivers/sim/worlds.
std::vector<std::string> WorldSearchDirs();

}  // namespace ltnav::server
