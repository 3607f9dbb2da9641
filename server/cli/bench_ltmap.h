#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav bench ltmap [--json]` (server/cli/bench_ltmap.cc). Returns the exit
// code: 0 done, 2 bad usage.
int BenchLtMap(const std::vector<std::string>& args);

}  // namespace ltnav::server
