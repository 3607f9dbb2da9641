#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav bench zinf --input FILE [--json] [--seed S] [--bearing-noise-deg D]`
// Reads the bearing-correspondence benchmark format (server/README.md,
// "Benchmark input") into memory, runs the Z∞ estimator once per
// scenario, timing each call, and prints per-scenario rows (with --json one
// JSON object per line) and, last, one JSON summary line. `args` follow
// `zinf`. Returns 0, 1 on an unreadable or malformed file, 2 on bad usage.
int RunBenchZinf(const std::vector<std::string>& args);

std::string BenchZinfUsage();

}  // namespace ltnav::server
