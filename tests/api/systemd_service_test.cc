// `ltnav serve` as the packaged systemd unit runs it, on a machine without
// systemd: the real binary with the environment systemd gives a service —
// NOTIFY_SOCKET/WATCHDOG_USEC (a test socket receives the datagrams),
// CREDENTIALS_DIRECTORY (as an unprivileged user, like the unit's dynamic
// user), JOURNAL_STREAM (log lines with their priorities).

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "tests/support/notify_socket.h"
#include "tests/support/process.h"
#include "tests/support/serve_fixture.h"
#include "tests/support/temp_dir.h"

namespace ltnav::test {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::vector<std::string> ServeArgs(const TempDir& dir,
                                   std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"serve", "--port", "0", "--data",
                                   dir.File("data")};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

// A loopback UDP socket for `--base udp:...` (a robot that only listens).
class UdpRobot {
 public:
  UdpRobot() {
    fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    LTNAV_CHECK(bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0)
        << "bind";
    socklen_t len = sizeof(a);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~UdpRobot() { close(fd_); }
  UdpRobot(const UdpRobot&) = delete;
  UdpRobot& operator=(const UdpRobot&) = delete;
  std::string Spec() const { return "udp:127.0.0.1:" + std::to_string(port_); }

 private:
  int fd_ = -1;
  int port_ = 0;
};

// Starts `ltnav serve` and returns its port (-1 when it did not start).
int StartAndReadPort(ChildProcess& server) {
  std::optional<std::string> line = server.ReadLine(kStartupTimeout);
  return line ? PortFromListeningLine(*line) : -1;
}

// WATCHDOG=1 datagrams within `window`, and the time of each.
std::vector<Clock::time_point> PingTimes(NotifySocket& systemd,
                                         milliseconds window) {
  std::vector<Clock::time_point> pings;
  const Clock::time_point end = Clock::now() + window;
  while (Clock::now() < end) {
    const auto left =
        std::chrono::duration_cast<milliseconds>(end - Clock::now());
    std::optional<std::string> d =
        systemd.Receive(std::max(left, milliseconds(1)));
    if (!d) break;
    if (d->find("WATCHDOG=1") != std::string::npos)
      pings.push_back(Clock::now());
  }
  return pings;
}

// READY=1 once the server listens, WATCHDOG=1 every half WATCHDOG_USEC while
// the simulator's robot loop runs, STOPPING=1 on SIGTERM.
TEST(SystemdService,
     NotifiesReadyAfterListeningPingsTheWatchdogAndSaysStopping) {
  TempDir dir;
  NotifySocket systemd(dir.File("notify"));
  ScopedEnv socket("NOTIFY_SOCKET", systemd.name());
  ScopedEnv usec("WATCHDOG_USEC", "1000000");  // 1 s: a ping every 0.5 s
  ScopedEnv pid("WATCHDOG_PID", std::nullopt);
  ChildProcess server(LtnavBinary(), ServeArgs(dir), dir.File("stderr.log"));

  std::optional<std::string> ready =
      systemd.ReceiveContaining("READY=1", kStartupTimeout);
  ASSERT_TRUE(ready.has_value()) << ReadFile(dir.File("stderr.log"));
  // Ready means listening: the port printed before it answers now.
  const int port = StartAndReadPort(server);
  ASSERT_GT(port, 0);
  const std::optional<HttpResponse> health =
      HttpRequest(kHost, port, "GET", "/api/v1/health");
  ASSERT_TRUE(health.has_value());
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(*ready, "READY=1\nSTATUS=serving http://127.0.0.1:" +
                        std::to_string(port) + ", robot base sim, camera sim");

  const std::vector<Clock::time_point> pings =
      PingTimes(systemd, milliseconds(3000));
  // About 6; a loaded CI machine may wake the feeder or this test late.
  ASSERT_GE(pings.size(), 4u) << ReadFile(dir.File("stderr.log"));
  EXPECT_LE(pings.size(), 8u);
  for (size_t i = 1; i < pings.size(); ++i) {
    const double gap_s =
        std::chrono::duration<double>(pings[i] - pings[i - 1]).count();
    EXPECT_GT(gap_s, 0.2) << "ping " << i;
    EXPECT_LT(gap_s, 1.0) << "ping " << i;
  }

  server.Signal(SIGTERM);
  std::optional<std::string> stopping =
      systemd.ReceiveContaining("STOPPING=1", seconds(5));
  ASSERT_TRUE(stopping.has_value());
  const std::optional<int> status = server.Wait(seconds(5));
  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
  EXPECT_NE(ReadFile(dir.File("stderr.log"))
                .find("pinged every 500 ms while the robot loop beats"),
            std::string::npos);
}

// Without a robot loop (camera none) the io thread's heartbeat feeds the
// watchdog; the abstract socket form of NOTIFY_SOCKET works too.
TEST(SystemdService, WithoutARobotLoopTheIoThreadFeedsTheWatchdog) {
  TempDir dir;
  UdpRobot robot;
  NotifySocket systemd("@ltnav-serve-notify-" + std::to_string(getpid()));
  ScopedEnv socket_env("NOTIFY_SOCKET", systemd.name());
  ScopedEnv usec("WATCHDOG_USEC", "1000000");
  ScopedEnv pid("WATCHDOG_PID", std::nullopt);
  ChildProcess server(
      LtnavBinary(),
      ServeArgs(dir, {"--base", robot.Spec(), "--camera", "none"}),
      dir.File("stderr.log"));

  ASSERT_TRUE(systemd.ReceiveContaining("READY=1", kStartupTimeout).has_value())
      << ReadFile(dir.File("stderr.log"));
  const std::vector<Clock::time_point> pings =
      PingTimes(systemd, milliseconds(2000));

  EXPECT_GE(pings.size(), 3u) << ReadFile(dir.File("stderr.log"));
  EXPECT_NE(
      ReadFile(dir.File("stderr.log")).find("while the server io thread beats"),
      std::string::npos);
}

// --- the token as a systemd credential, read by an unprivileged user ------

// Runs `ltnav serve` as nobody (the packaged unit's dynamic user is just as
// unprivileged) through setpriv. Skips unless the test runs as root with
// setpriv installed.
class CredentialTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (geteuid() != 0)
      GTEST_SKIP() << "needs root to run the server as nobody";
    if (access("/usr/bin/setpriv", X_OK) != 0)
      GTEST_SKIP() << "needs setpriv (util-linux)";
    const passwd* pw = getpwnam("nobody");
    if (pw == nullptr) GTEST_SKIP() << "no user nobody";
    // A root directory other users cannot search (a chroot made in a
    // mktemp -d folder, mode 0700) leaves nobody unable to load any library.
    struct stat root_dir {};
    if (stat("/", &root_dir) != 0 || (root_dir.st_mode & S_IXOTH) == 0)
      GTEST_SKIP() << "the root directory is not searchable by other users, "
                      "so nobody could run any program here";
    uid_ = pw->pw_uid;
    gid_ = pw->pw_gid;
    // The test folder is 0700 root: let nobody in, and own its data dir.
    chmod(dir_.path().c_str(), 0755);
    fs::create_directory(dir_.File("data"));
    ASSERT_EQ(chown(dir_.File("data").c_str(), uid_, gid_), 0);
    // /etc/ltnav/token as the README has root make it: root-only.
    { std::ofstream(dir_.File("etc-token")) << kToken << "\n"; }
    chmod(dir_.File("etc-token").c_str(), 0600);
    // $CREDENTIALS_DIRECTORY as systemd hands it over: the service user's
    // read-only copy.
    fs::create_directory(dir_.File("credentials"));
    { std::ofstream(dir_.File("credentials/token")) << kToken << "\n"; }
    chmod(dir_.File("credentials/token").c_str(), 0400);
    ASSERT_EQ(chown(dir_.File("credentials/token").c_str(), uid_, gid_), 0);
    chmod(dir_.File("credentials").c_str(), 0500);
    ASSERT_EQ(chown(dir_.File("credentials").c_str(), uid_, gid_), 0);
  }

  std::unique_ptr<ChildProcess> ServeAsNobody(
      const std::vector<std::string>& flags) {
    // The uid change clears ChildProcess's parent-death signal; keep sets
    // it again after the change.
    std::vector<std::string> args = {"--reuid=" + std::to_string(uid_),
                                     "--regid=" + std::to_string(gid_),
                                     "--clear-groups",
                                     "--pdeathsig=keep",
                                     "--",
                                     LtnavBinary(),
                                     "serve",
                                     "--port",
                                     "0",
                                     "--data",
                                     dir_.File("data"),
                                     "--auth-required",
                                     "true"};
    args.insert(args.end(), flags.begin(), flags.end());
    return std::make_unique<ChildProcess>("/usr/bin/setpriv", args,
                                          dir_.File("stderr.log"));
  }

  int Post(int port, const std::string& target,
           const std::vector<std::string>& headers) {
    std::vector<std::string> all = {"Connection: close"};
    all.insert(all.end(), headers.begin(), headers.end());
    const std::string raw = FormatHttpRequest(
        "POST", target, std::string(kHost) + ":" + std::to_string(port), all);
    return ParseHttpResponse(RawExchange(kHost, port, raw, seconds(5)))
        .value_or(HttpResponse{})
        .status;
  }

  static constexpr char kToken[] = "credential-token-0123456789";
  TempDir dir_;
  uid_t uid_ = 0;
  gid_t gid_ = 0;
};

TEST_F(CredentialTest, TheServiceUserCannotReadTheRootOnlyTokenFileItself) {
  ScopedEnv credentials("CREDENTIALS_DIRECTORY", std::nullopt);
  std::unique_ptr<ChildProcess> server =
      ServeAsNobody({"--auth-token-file", dir_.File("etc-token")});

  const std::optional<int> status = server->Wait(seconds(10));

  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 2) << *status;
  EXPECT_NE(ReadFile(dir_.File("stderr.log"))
                .find("cannot read auth_token_file " + dir_.File("etc-token")),
            std::string::npos)
      << ReadFile(dir_.File("stderr.log"));
}

TEST_F(CredentialTest, TheCredentialComesFirstAndGuardsTheApi) {
  ScopedEnv credentials("CREDENTIALS_DIRECTORY", dir_.File("credentials"));
  // The configured file (unreadable for nobody) is not even opened.
  std::unique_ptr<ChildProcess> server =
      ServeAsNobody({"--auth-token-file", dir_.File("etc-token")});

  const int port = StartAndReadPort(*server);
  ASSERT_GT(port, 0) << ReadFile(dir_.File("stderr.log"));

  EXPECT_EQ(Post(port, "/api/v1/estop/release", {}), 401);
  EXPECT_EQ(Post(port, "/api/v1/estop/release",
                 {"Authorization: Bearer not-the-token-000000"}),
            401);
  EXPECT_EQ(Post(port, "/api/v1/estop/release",
                 {std::string("Authorization: Bearer ") + kToken}),
            200);
  const std::string log = ReadFile(dir_.File("stderr.log"));
  EXPECT_NE(log.find("auth: the token from the systemd credential " +
                     dir_.File("credentials/token")),
            std::string::npos)
      << log;
  EXPECT_EQ(log.find(kToken), std::string::npos) << "the token is never logged";
}

TEST_F(CredentialTest,
       ABlankCredentialIsTheUnitsDefaultAndFallsBackToTheConfiguredToken) {
  // SetCredential=token:\n in the unit: what the service sees when there is
  // no /etc/ltnav/token (root writes through the read-only modes).
  { std::ofstream(dir_.File("credentials/token"), std::ios::trunc) << "\n"; }
  ScopedEnv credentials("CREDENTIALS_DIRECTORY", dir_.File("credentials"));
  std::unique_ptr<ChildProcess> server =
      ServeAsNobody({"--auth-token", "inline-token-0123456789"});

  const int port = StartAndReadPort(*server);
  ASSERT_GT(port, 0) << ReadFile(dir_.File("stderr.log"));

  EXPECT_EQ(Post(port, "/api/v1/estop/release",
                 {"Authorization: Bearer inline-token-0123456789"}),
            200);
  EXPECT_NE(
      ReadFile(dir_.File("stderr.log")).find("auth: the token from auth_token"),
      std::string::npos);
}

// --- journald priorities ---------------------------------------------------

// "DEVICE:INODE" of a file, as systemd puts it in $JOURNAL_STREAM.
std::string DeviceInode(const std::string& path) {
  struct stat st {};
  EXPECT_EQ(stat(path.c_str(), &st), 0) << path;
  return std::to_string(static_cast<unsigned long long>(st.st_dev)) + ":" +
         std::to_string(static_cast<unsigned long long>(st.st_ino));
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// The stderr file exists before the server opens it (truncating keeps its
// inode), so $JOURNAL_STREAM can name it: the server's stderr is "the journal".
TEST(JournalPriorities, EveryLineCarriesItsPriorityWhenStderrIsTheJournal) {
  TempDir dir;
  { std::ofstream(dir.File("stderr.log")) << ""; }
  UdpRobot robot;
  ScopedEnv journal("JOURNAL_STREAM", DeviceInode(dir.File("stderr.log")));
  {
    // camera none says so as a warning; debug adds debug lines.
    ChildProcess server(LtnavBinary(),
                        ServeArgs(dir, {"--base", robot.Spec(), "--camera",
                                        "none", "--log-level", "debug"}),
                        dir.File("stderr.log"));
    const int port = StartAndReadPort(server);
    ASSERT_GT(port, 0) << ReadFile(dir.File("stderr.log"));
    ASSERT_TRUE(HttpRequest(kHost, port, "GET", "/api/v1/health").has_value());
    server.Signal(SIGTERM);
    ASSERT_TRUE(server.Wait(seconds(5)).has_value());
  }
  const std::vector<std::string> lines =
      Lines(ReadFile(dir.File("stderr.log")));

  ASSERT_FALSE(lines.empty());
  int info = 0, warn = 0, debug = 0;
  for (const std::string& line : lines) {
    ASSERT_GE(line.size(), 4u) << line;
    const std::string prefix = line.substr(0, 3);
    EXPECT_TRUE(prefix == "<3>" || prefix == "<4>" || prefix == "<6>" ||
                prefix == "<7>")
        << line;
    // The journal keeps the time: the line starts with its level name.
    if (line.rfind("<6>info ", 0) == 0) ++info;
    if (line.rfind("<4>warn ", 0) == 0) ++warn;
    if (line.rfind("<7>debug ", 0) == 0) ++debug;
  }
  EXPECT_GT(info, 0);
  EXPECT_GT(warn, 0);  // "camera none: the robot loop is not running"
  EXPECT_GT(debug, 0);
}

TEST(JournalPriorities, AFatalErrorIsAnErrorInTheJournal) {
  TempDir dir;
  { std::ofstream(dir.File("stderr.log")) << ""; }
  ScopedEnv journal("JOURNAL_STREAM", DeviceInode(dir.File("stderr.log")));
  ChildProcess server(LtnavBinary(), ServeArgs(dir, {"--no-such-flag"}),
                      dir.File("stderr.log"));

  const std::optional<int> status = server.Wait(seconds(10));

  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(WEXITSTATUS(*status), 2);
  EXPECT_EQ(ReadFile(dir.File("stderr.log"))
                .rfind("<3>ltnav serve: unknown flag '--no-such-flag'", 0),
            0u)
      << ReadFile(dir.File("stderr.log"));
}

// A JOURNAL_STREAM inherited by a process whose stderr went elsewhere (here:
// another file) is not the journal: plain lines with their time stamps.
TEST(JournalPriorities, AStreamVariableThatNamesAnotherFileIsIgnored) {
  TempDir dir;
  { std::ofstream(dir.File("other")) << ""; }
  ScopedEnv journal("JOURNAL_STREAM", DeviceInode(dir.File("other")));
  ChildProcess server(LtnavBinary(), ServeArgs(dir), dir.File("stderr.log"));
  ASSERT_GT(StartAndReadPort(server), 0);
  server.Signal(SIGTERM);
  ASSERT_TRUE(server.Wait(seconds(5)).has_value());

  const std::vector<std::string> lines =
      Lines(ReadFile(dir.File("stderr.log")));
  ASSERT_FALSE(lines.empty());
  for (const std::string& line : lines) {
    EXPECT_NE(line[0], '<') << line;
    EXPECT_TRUE(line.size() > 24 && line[4] == '-' && line[10] == 'T')
        << line;  // a UTC stamp
  }
}

}  // namespace
}  // namespace ltnav::test
