// server/client/child_process.h with real processes (/bin/sleep, /bin/echo):
// the child never outlives its owner, whether the owner's destructor runs or
// the owner is killed outright (a test runner's timeout, a crash).

#include "server/client/child_process.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <fstream>
#include <string>
#include <thread>

#include "tests/support/temp_dir.h"

namespace ltnav::server::client {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

// True once `pid` is gone or a zombie nobody reaped yet (it runs no more).
bool Ended(pid_t pid) {
  if (kill(pid, 0) != 0) return errno == ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string pid_field, comm, state;
  stat >> pid_field >> comm >> state;
  return !stat || state == "Z" || state == "X";
}

bool EndsWithin(pid_t pid, milliseconds deadline) {
  const auto end = std::chrono::steady_clock::now() + deadline;
  while (!Ended(pid)) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(milliseconds(10));
  }
  return true;
}

TEST(ChildProcess, ReadsTheChildsStdoutAndItsExitStatus) {
  test::TempDir dir;
  ChildProcess echo("/bin/echo", {"listening on http://127.0.0.1:4242"},
                    dir.File("stderr.log"));
  ASSERT_GT(echo.pid(), 0);
  const std::optional<std::string> line = echo.ReadLine(seconds(10));
  ASSERT_TRUE(line.has_value());
  EXPECT_EQ(PortFromListeningLine(*line), 4242);
  const std::optional<int> status = echo.Wait(seconds(10));
  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
}

TEST(ChildProcess, TheDestructorKillsAndReapsARunningChild) {
  test::TempDir dir;
  pid_t pid = -1;
  {
    ChildProcess sleeper("/bin/sleep", {"60"}, dir.File("stderr.log"));
    pid = sleeper.pid();
    ASSERT_GT(pid, 0);
    EXPECT_FALSE(Ended(pid));
  }
  // Reaped by the destructor: not even a zombie is left.
  EXPECT_NE(kill(pid, 0), 0);
  EXPECT_EQ(errno, ESRCH);
}

// The owner dies by SIGKILL, so no destructor runs: the child must die too
// instead of living on as an orphan.
TEST(ChildProcess, TheChildDiesWithAnOwnerKilledOutright) {
  test::TempDir dir;
  const std::string stderr_path = dir.File("stderr.log");
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t owner = fork();
  ASSERT_GE(owner, 0);
  if (owner == 0) {
    close(fds[0]);
    ChildProcess sleeper("/bin/sleep", {"60"}, stderr_path);
    const pid_t pid = sleeper.pid();
    if (write(fds[1], &pid, sizeof(pid)) != sizeof(pid)) _exit(1);
    pause();  // until the test kills it
    _exit(0);
  }
  close(fds[1]);
  pid_t child = -1;
  const ssize_t n = read(fds[0], &child, sizeof(child));
  close(fds[0]);
  ASSERT_EQ(n, static_cast<ssize_t>(sizeof(child)));
  ASSERT_GT(child, 0);
  EXPECT_FALSE(Ended(child)) << "the child should run while its owner does";

  ASSERT_EQ(kill(owner, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(owner, &status, 0), owner);
  ASSERT_TRUE(WIFSIGNALED(status));

  EXPECT_TRUE(EndsWithin(child, seconds(5)))
      << "pid " << child << " outlived the process that started it";
  if (!Ended(child)) kill(child, SIGKILL);  // leave nothing behind
}

}  // namespace
}  // namespace ltnav::server::client
