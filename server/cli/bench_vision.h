#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav bench vision --input DIR [--json] [--frames N] [--features N]
//                     [--calibration FILE|auto] [--ring-size-px PX]`
// Runs the vision pipeline (unwarp, detect, describe, match, Z∞) on the
// images of DIR on this thread and prints the per-stage medians and, last,
// one JSON line with the keys fps, unwarp_ms, detect_ms, describe_ms,
// match_ms, zinf_ms. `args` follow `vision`. Returns 0, 1 when the input
// cannot be used, 2 on bad usage.
int RunBenchVision(const std::vector<std::string>& args);

std::string BenchVisionUsage();

}  // namespace ltnav::server
