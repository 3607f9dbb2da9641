#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav experiment --world NAME|FILE [--trims 0,1,2,...]
// [--direction forward|reverse] [--seeds N] [--json] [--plot FILE.png]`
//: for each seed 1..N teaches the world's route once on the
// simulator (drivers/sim/experiment.h), then repeats it once per trim level
// and prints the paper's Table I/II: height (trim), viewframes, landmarks,
// memory %, viewframe error, path error and the goal-reached rate over the
// seeds. With --json stdout holds only one JSON object (the text table goes
// to stderr)
// {"world", "direction", "seeds", "rows": [{"trim", "height", "viewframes",
// "landmarks", "memory_pct", "viewframe_error_m", "path_error_m",
// "success_rate", ...}], ...}; "trim" counts the levels cut (>= 0). --plot
// draws seed 1's taught path, viewframes and repeat paths (Fig. 6/7).
// Returns 0 when every run completed (reaching the goal or not), 1 on a
// run-time failure, 2 on bad usage (the message names the flag, the value
// and the rule).
int RunExperiment(const std::vector<std::string>& args);

// The --help text of `ltnav experiment`.
std::string ExperimentUsage();

}  // namespace ltnav::server
