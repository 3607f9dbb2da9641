#pragma once

// A child process with its stdout on a pipe, for programs that start an
// `ltnav serve` and talk to it: `ltnav bench server` and the API tests.

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace ltnav::server::client {

// Runs `program` with `args` (argv[0] is `program`), its stdout on a pipe
// and its stderr to the file `stderr_path`. The destructor kills (SIGKILL)
// and reaps it if it still runs, and the child gets SIGKILL when its parent
// dies without running the destructor (PR_SET_PDEATHSIG: a crash, an abort,
// a SIGKILL). Linux ties that to the thread that forked: construct it on a
// thread that lives as long as the child should. When the pipe or the fork
// fails, pid() is -1 and ReadLine() and Wait() give nullopt.
class ChildProcess {
 public:
  ChildProcess(const std::string& program, const std::vector<std::string>& args,
               const std::string& stderr_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // The next stdout line (without '\n'), or nullopt on EOF or timeout.
  std::optional<std::string> ReadLine(std::chrono::milliseconds timeout);

  void Signal(int signal_number);
  // The exit status as from waitpid, or nullopt when it did not exit in time.
  std::optional<int> Wait(std::chrono::milliseconds timeout);

  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string buffer_;
  bool reaped_ = false;
};

// Parses "listening on http://HOST:PORT" (what `ltnav serve` prints first)
// into the port; -1 when it does not match.
int PortFromListeningLine(const std::string& line);

}  // namespace ltnav::server::client
