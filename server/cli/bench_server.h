#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav bench server [--json] [--duration-s S] [--clients N] [--rps R]`
// (server/cli/bench_server.cc): the real `ltnav serve` with the simulator
// under REST and WebSocket load. Returns 0 done, 1 the server failed, 2 bad
// usage.
int BenchServer(const std::vector<std::string>& args);

}  // namespace ltnav::server
