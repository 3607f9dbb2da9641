#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// The `ltnav` command line: `ltnav [--help|--version] <subcommand> ...`.
// Returns the process exit code: 0 success, 1 failure at run time, 2 bad
// usage (unknown subcommand or flag, bad configuration value).
int Main(const std::vector<std::string>& args);

}  // namespace ltnav::server
