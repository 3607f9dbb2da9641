#include "server/cli/flags.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

namespace ltnav::server {
namespace {

std::string Got(const std::string& value) { return ", got '" + value + "'"; }

// Decimal only: strtoll's base 0 would read 010 as 8 and 0x10 as 16.
std::optional<int64_t> ParseDecimal(const std::string& text) {
  if (text.empty() || (!std::isdigit(static_cast<unsigned char>(text[0])) &&
                       text[0] != '-' && text[0] != '+')) {
    return std::nullopt;
  }
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno != 0 || end != text.c_str() + text.size()) return std::nullopt;
  return v;
}

std::string Format(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// CLI11 says "--port: 1 required TEXT missing" for a flag left without
// its value; the commands say "--port needs a value".
std::string Message(const CLI::ParseError& e) {
  std::string m = e.what();
  if (dynamic_cast<const CLI::ArgumentMismatch*>(&e) != nullptr &&
      m.ends_with(" missing")) {
    if (const size_t colon = m.find(':'); colon != std::string::npos) {
      return m.substr(0, colon) + " needs a value";
    }
  }
  return m;
}

}  // namespace

std::string MustBeOneOf(const std::vector<std::string>& choices,
                        const std::string& got) {
  std::string list;
  for (size_t i = 0; i < choices.size(); ++i) {
    list += (i == 0                    ? ""
             : i + 1 == choices.size() ? " or "
                                       : ", ") +
            choices[i];
  }
  return "must be " + list + Got(got);
}

Flags::Flags(std::string command, std::string usage)
    : command_(std::move(command)),
      usage_(std::move(usage)),
      app_(std::make_unique<CLI::App>("", command_)) {
  app_->set_help_flag("-h,--help");
  // Unknown arguments are collected and refused below with our message.
  app_->allow_extras();
  app_->option_defaults()->multi_option_policy(
      CLI::MultiOptionPolicy::TakeLast);
}

Flags::~Flags() = default;

Flags& Flags::Value(const std::string& name, Setter set) {
  // The message names the flag as written first: "--data-dir: ...".
  const std::string flag = name.substr(0, name.find(','));
  last_ = app_->add_option(
      name, [set = std::move(set), flag](const CLI::results_t& r) {
        if (const std::string error = set(r.back()); !error.empty()) {
          throw CLI::ValidationError(flag, error);
        }
        return true;
      });
  return *this;
}

Flags& Flags::Switch(const std::string& name, bool& out) {
  last_ = app_->add_flag(name, out);
  return *this;
}

Flags& Flags::Text(const std::string& name, std::string& out) {
  return Value(name, [&out](const std::string& v) -> std::string {
    if (v.empty()) return "must not be empty";
    out = v;
    return "";
  });
}

Flags& Flags::IntegerIn(const std::string& name, int64_t lo, int64_t hi,
                        std::function<void(int64_t)> set) {
  return Value(
      name,
      [set = std::move(set), lo, hi](const std::string& v) -> std::string {
        const std::optional<int64_t> parsed = ParseDecimal(v);
        if (!parsed || *parsed < lo || *parsed > hi) {
          return "must be an integer in [" + std::to_string(lo) + ", " +
                 std::to_string(hi) + "]" + Got(v);
        }
        set(*parsed);
        return "";
      });
}

Flags& Flags::Number(const std::string& name, double& out, double lo, double hi,
                     bool above) {
  return Value(
      name, [&out, lo, hi, above](const std::string& v) -> std::string {
        char* end = nullptr;
        const double parsed = std::strtod(v.c_str(), &end);
        const bool in_range = above ? parsed > lo : parsed >= lo;
        if (v.empty() || end != v.c_str() + v.size() ||
            !std::isfinite(parsed) || !in_range || parsed > hi) {
          return std::string("must be a number in ") + (above ? "(" : "[") +
                 Format(lo) + ", " + Format(hi) + "]" + Got(v);
        }
        out = parsed;
        return "";
      });
}

Flags& Flags::Choice(const std::string& name, std::string& out,
                     std::vector<std::string> choices) {
  return Value(
      name,
      [&out,
       choices = std::move(choices)](const std::string& v) -> std::string {
        if (std::find(choices.begin(), choices.end(), v) != choices.end()) {
          out = v;
          return "";
        }
        return MustBeOneOf(choices, v);
      });
}

Flags& Flags::Required() {
  static_cast<CLI::Option*>(last_)->required();
  return *this;
}

Flags& Flags::Positionals(std::vector<std::string>& out) {
  positionals_ = &out;
  return *this;
}

engine::Result<bool> Flags::Read(const std::vector<std::string>& args) {
  std::optional<std::string> error;
  try {
    // CLI11 takes the arguments last first.
    app_->parse(std::vector<std::string>(args.rbegin(), args.rend()));
  } catch (const CLI::CallForHelp&) {
    return true;
  } catch (const CLI::ParseError& e) {
    error = Message(e);
  }
  // What CLI11 did not take, in order: an unknown flag is named first (a
  // misspelt required flag is "unknown", not "required").
  const std::vector<std::string> rest = app_->remaining();
  for (const std::string& arg : rest) {
    if (arg.size() > 1 && arg[0] == '-') {
      return engine::InvalidArgument("unknown flag '" + arg + "' (see " +
                                     command_ + " --help)");
    }
  }
  if (error) return engine::InvalidArgument(*error);
  for (const std::string& arg : rest) {
    if (positionals_ == nullptr) {
      return engine::InvalidArgument("unexpected argument '" + arg + "' (see " +
                                     command_ + " --help)");
    }
    positionals_->push_back(arg);
  }
  return false;
}

std::optional<int> Flags::Parse(const std::vector<std::string>& args) {
  const engine::Result<bool> help = Read(args);
  if (!help) return Fail(help.error().message);
  if (*help) {
    std::cout << usage_;
    return 0;
  }
  return std::nullopt;
}

int Flags::Fail(const std::string& message) const {
  std::cerr << prefix_ << command_ << ": " << message << "\n";
  return 2;
}

}  // namespace ltnav::server
