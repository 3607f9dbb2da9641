#pragma once

// A test fixture that runs the real `ltnav serve` binary on a loopback port
// 0 with a temporary data dir (a real SQLite file) and the simulated robot.

#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/process.h"
#include "tests/support/temp_dir.h"

namespace ltnav::test {

using std::chrono::milliseconds;
using std::chrono::seconds;

inline constexpr char kHost[] = "127.0.0.1";
// Start-up includes opening SQLite; generous so a loaded CI machine passes.
constexpr seconds kStartupTimeout{20};
// The promise: SIGINT/SIGTERM -> exit within 1 s.
constexpr milliseconds kShutdownDeadline{1000};

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class ServeTest : public ::testing::Test {
 protected:
  // Extra flags for `ltnav serve`.
  virtual std::vector<std::string> ExtraFlags() const { return {}; }

  void SetUp() override {
    std::vector<std::string> args = {"serve",  "--port",          "0",
                                     "--data", dir_.File("data"), "--log-level",
                                     "debug"};
    for (const std::string& f : ExtraFlags()) args.push_back(f);
    server_ = std::make_unique<ChildProcess>(LtnavBinary(), args,
                                             dir_.File("stderr.log"));
    std::optional<std::string> line = server_->ReadLine(kStartupTimeout);
    ASSERT_TRUE(line.has_value()) << "no listening line; stderr:\n"
                                  << ReadFile(dir_.File("stderr.log"));
    port_ = PortFromListeningLine(*line);
    ASSERT_GT(port_, 0) << "unexpected first line: " << *line;
  }

  std::optional<HttpResponse> Get(const std::string& target) {
    return HttpRequest(kHost, port_, "GET", target);
  }

  TempDir dir_;
  std::unique_ptr<ChildProcess> server_;
  int port_ = -1;
};

}  // namespace ltnav::test
