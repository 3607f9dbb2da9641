#pragma once

// One way to read a subcommand's flags, for every `ltnav` command. The
// tokenising is CLI11's (`--x y` and `--x=y`, `-h`/`--help`, a value that
// starts with '-' such as `-1`, flags in any order, the last of a repeated
// flag wins); the rules of a value (decimal integers only, finite numbers,
// ranges, choices) and the wording of the messages are this file's, so that
// every command refuses bad input the same way:
//
//   ltnav bench zinf: --seed: must be an integer in [0, 9223372036854775807],
//   got 'abc'
//
// on stderr and exit code 2, for an unknown flag, a missing value, a bad
// value and a missing required flag alike. Help prints the command's own
// usage text on stdout and exits 0.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "engine/common/result.h"

namespace CLI {
class App;
}

namespace ltnav::server {

// "must be a, b or c, got 'd'".
std::string MustBeOneOf(const std::vector<std::string>& choices,
                        const std::string& got);

class Flags {
 public:
  // `command` prefixes every message ("ltnav bench zinf"); `usage` is what
  // --help prints.
  Flags(std::string command, std::string usage);
  ~Flags();
  Flags(const Flags&) = delete;
  Flags& operator=(const Flags&) = delete;

  // Checks and converts one value: an error message (without the flag's
  // name, e.g. "must be forward or reverse, got 'up'") or "" when it took it.
  using Setter = std::function<std::string(const std::string& value)>;

  // A flag without a value (`--json`; `--json=false` turns it off).
  Flags& Switch(const std::string& name, bool& out);
  // A value of any text but empty.
  Flags& Text(const std::string& name, std::string& out);
  // A decimal integer in [lo, hi] (within int64_t).
  template <typename Int>
  Flags& Integer(const std::string& name, Int& out,
                 std::type_identity_t<Int> lo, std::type_identity_t<Int> hi) {
    return IntegerIn(name, static_cast<int64_t>(lo), static_cast<int64_t>(hi),
                     [&out](int64_t v) { out = static_cast<Int>(v); });
  }
  // A finite number in [lo, hi], or in (lo, hi] when `above` is true.
  Flags& Number(const std::string& name, double& out, double lo, double hi,
                bool above = false);
  // One of `choices`.
  Flags& Choice(const std::string& name, std::string& out,
                std::vector<std::string> choices);
  // One of `choices`' names, setting `out` to its value.
  template <typename T>
  Flags& Choice(const std::string& name, T& out,
                std::vector<std::pair<std::string, T>> choices) {
    return Value(name,
                 [&out, choices = std::move(choices)](const std::string& v) {
                   std::vector<std::string> names;
                   for (const auto& [choice, value] : choices) {
                     if (choice == v) {
                       out = value;
                       return std::string();
                     }
                     names.push_back(choice);
                   }
                   return MustBeOneOf(names, v);
                 });
  }
  // Anything else: `set` checks and converts the value. `name` may list
  // aliases: "--data-dir,--data".
  Flags& Value(const std::string& name, Setter set);
  // The last flag added must be given.
  Flags& Required();
  // Arguments that are no flag land in `out` (by default they are errors).
  Flags& Positionals(std::vector<std::string>& out);

  // Reads `args` (after the subcommand): true when --help was asked for,
  // false when the command should run, or the usage error (its message names
  // the flag).
  engine::Result<bool> Read(const std::vector<std::string>& args);

  // Read, printing: nullopt when the command should run; else the exit code,
  // 0 after --help (usage on stdout), 2 after a usage error (on stderr).
  std::optional<int> Parse(const std::vector<std::string>& args);

  // A usage error found after parsing (two flags that exclude each other, a
  // file a flag names that is not there): prints it, returns 2.
  int Fail(const std::string& message) const;

  // Prefixes every printed message (serve: the journal's priority).
  void set_message_prefix(std::string prefix) { prefix_ = std::move(prefix); }

 private:
  std::string command_;
  std::string usage_;
  std::string prefix_;
  Flags& IntegerIn(const std::string& name, int64_t lo, int64_t hi,
                   std::function<void(int64_t)> set);

  std::unique_ptr<CLI::App> app_;
  std::vector<std::string>* positionals_ = nullptr;
  void* last_ = nullptr;  // the CLI::Option added last, for Required()
};

}  // namespace ltnav::server
