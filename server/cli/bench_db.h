#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav bench db [--json]` (server/cli/bench_db.cc). Returns the exit code:
// 0 done, 1 a database step failed, 2 bad usage.
int BenchDb(const std::vector<std::string>& args);

}  // namespace ltnav::server
