#include "server/client/child_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <exception>
#include <thread>

#include "server/client/http_client.h"

namespace ltnav::server::client {

ChildProcess::ChildProcess(const std::string& program,
                           const std::vector<std::string>& args,
                           const std::string& stderr_path) {
  // Everything the child needs is made before fork(): between fork and
  // exec a child of a multi-threaded program must not allocate.
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(program.c_str()));
  for (const std::string& a : args)
    argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) return;
  const pid_t parent = getpid();
  pid_ = fork();
  if (pid_ < 0) {
    close(pipe_fds[0]);
    close(pipe_fds[1]);
    return;
  }
  if (pid_ == 0) {
    // Killed with its parent, however that ends (a crash, a SIGKILL from a
    // test runner's timeout), so no server outlives the program that
    // started it; the setting survives execv. The check after it catches a
    // parent that ended before the setting took.
    if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0 || getppid() != parent) {
      _exit(127);
    }
    dup2(pipe_fds[1], STDOUT_FILENO);
    const int err =
        open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) dup2(err, STDERR_FILENO);
    execv(program.c_str(), argv.data());
    _exit(127);
  }
  close(pipe_fds[1]);
  stdout_fd_ = pipe_fds[0];
}

ChildProcess::~ChildProcess() {
  if (!reaped_ && pid_ > 0) {
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
  }
  if (stdout_fd_ >= 0) close(stdout_fd_);
}

std::optional<std::string> ChildProcess::ReadLine(
    std::chrono::milliseconds timeout) {
  if (stdout_fd_ < 0) return std::nullopt;
  const ClientClock::time_point deadline = ClientClock::now() + timeout;
  while (true) {
    const size_t newline = buffer_.find('\n');
    if (newline != std::string::npos) {
      std::string line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      return line;
    }
    pollfd p{stdout_fd_, POLLIN, 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) return std::nullopt;
    char chunk[512];
    const ssize_t n = read(stdout_fd_, chunk, sizeof(chunk));
    if (n <= 0) return std::nullopt;
    buffer_.append(chunk, static_cast<size_t>(n));
  }
}

void ChildProcess::Signal(int signal_number) {
  if (pid_ > 0 && !reaped_) kill(pid_, signal_number);
}

std::optional<int> ChildProcess::Wait(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return std::nullopt;
  const ClientClock::time_point deadline = ClientClock::now() + timeout;
  while (true) {
    int status = 0;
    const pid_t done = waitpid(pid_, &status, WNOHANG);
    if (done == pid_) {
      reaped_ = true;
      return status;
    }
    if (ClientClock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

int PortFromListeningLine(const std::string& line) {
  const std::string prefix = "listening on http://";
  if (line.rfind(prefix, 0) != 0) return -1;
  const size_t colon = line.rfind(':');
  if (colon == std::string::npos || colon < prefix.size()) return -1;
  try {
    return std::stoi(line.substr(colon + 1));
  } catch (const std::exception&) {
    return -1;
  }
}

}  // namespace ltnav::server::client
