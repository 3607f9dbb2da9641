#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav bench server [--json] [--duration-s S] [--clients N] [--rps R]
// [--baseline-s B]` (server/cli/bench_server.cc): the real `ltnav serve`
// with the simulator repeating a route it taught first, under REST and
// WebSocket load. Returns 0 done, 1 the server (or the teach or repeat)
// failed, 2 bad usage.
int BenchServer(const std::vector<std::string>& args);

}  // namespace ltnav::server
