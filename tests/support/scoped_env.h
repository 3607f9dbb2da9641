#pragma once

// Test support: an environment variable set for a scope, for the code under
// test and the child processes a test starts meanwhile.

#include <cstdlib>
#include <optional>
#include <string>

namespace ltnav::test {

// Sets (or, with nullopt, unsets) an environment variable for the scope:
// child processes started meanwhile inherit it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, std::optional<std::string> value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) {
      setenv(name, value->c_str(), 1);
    } else {
      unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (old_) {
      setenv(name_.c_str(), old_->c_str(), 1);
    } else {
      unsetenv(name_.c_str());
    }
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  std::string name_;
  std::optional<std::string> old_;
};

}  // namespace ltnav::test
