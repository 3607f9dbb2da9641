#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav sim`: drives a world's teach path with the scripted operator on the
// simulator, optionally records the observation stream (drivers/sim/README.md
// "Observation record format"), and prints landmark statistics per frame.
// Returns the process exit code: 0 done, 1 run-time failure, 2 bad usage.
int RunSim(const std::vector<std::string>& args);

// The --help text of `ltnav sim`.
std::string SimUsage();

}  // namespace ltnav::server
