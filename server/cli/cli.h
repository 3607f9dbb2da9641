#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// The `ltnav` command line: `ltnav [--help|--version] <subcommand> ...`.
// Returns the process exit code: 0 success, 1 failure at run time, 2 bad
// usage (unknown subcommand or flag, a missing or bad value, a missing
// required flag, bad configuration value), the message on stderr naming the
// flag. Every subcommand reads its flags with Flags (flags.h).
int Main(const std::vector<std::string>& args);

}  // namespace ltnav::server
