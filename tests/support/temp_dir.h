#pragma once

// A fresh folder under $TMPDIR (or /tmp), removed with everything in it when
// the object goes. For tests that need real files (SQLite, data dirs).

#include <cstdlib>
#include <filesystem>
#include <string>

#include "engine/common/check.h"

namespace ltnav::test {

class TempDir {
 public:
  TempDir() {
    const char* base = std::getenv("TMPDIR");
    std::string pattern =
        std::string(base != nullptr && *base != '\0' ? base : "/tmp") +
        "/ltnav-test-XXXXXX";
    LTNAV_CHECK(mkdtemp(pattern.data()) != nullptr) << "mkdtemp " << pattern;
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

}  // namespace ltnav::test
