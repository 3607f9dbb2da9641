#include "server/cli/serve_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/support/scoped_env.h"
#include "tests/support/source_dir.h"
#include "tests/support/temp_dir.h"

namespace ltnav::server {
namespace {

engine::Result<ServeConfig> Parse(const std::vector<std::string>& args) {
  bool help = false;
  return ParseServeArgs(args, help);
}

TEST(ServeConfig, DefaultsAreTheDocumentedOnes) {
  auto config = Parse({});

  ASSERT_TRUE(config.has_value()) << config.error().message;
  EXPECT_EQ(config->address, "127.0.0.1");
  EXPECT_EQ(config->port, 8080);
  EXPECT_EQ(config->data_dir, "./ltnav-data");
  EXPECT_EQ(config->base, "sim");
  EXPECT_EQ(config->log_level, LogLevel::kInfo);
}

TEST(ServeConfig, FlagsSetFieldsInBothForms) {
  auto config = Parse({"--port", "0", "--data", "/tmp/x", "--log-level=debug",
                       "--read-timeout-s", "2.5", "--address", "::1"});

  ASSERT_TRUE(config.has_value()) << config.error().message;
  EXPECT_EQ(config->port, 0);
  EXPECT_EQ(config->data_dir, "/tmp/x");
  EXPECT_EQ(config->log_level, LogLevel::kDebug);
  EXPECT_DOUBLE_EQ(config->read_timeout_s, 2.5);
  EXPECT_EQ(config->address, "::1");
}

TEST(ServeConfig, UnknownFlagIsNamed) {
  auto config = Parse({"--prot", "80"});

  ASSERT_FALSE(config.has_value());
  EXPECT_NE(config.error().message.find("--prot"), std::string::npos);
}

TEST(ServeConfig, BadPortNamesFieldValueAndRule) {
  auto config = Parse({"--port", "70000"});

  ASSERT_FALSE(config.has_value());
  EXPECT_EQ(config.error().message, "port must be in [0, 65535], got 70000");
  EXPECT_EQ(config.error().pointer, "/port");
}

TEST(ServeConfig, RobotNameIsAHostNameLikeWordAndDefaultsToTheHostName) {
  EXPECT_EQ(Parse({"--robot-name", "pioneer-7"})->robot_name, "pioneer-7");
  EXPECT_EQ(ResolveRobotName(*Parse({"--robot-name", "pioneer-7"})),
            "pioneer-7");
  const std::string resolved = ResolveRobotName(*Parse({}));
  EXPECT_FALSE(resolved.empty());
  EXPECT_LE(resolved.size(), 63u);

  for (const std::string& bad :
       std::vector<std::string>{"two words", "quote\"", std::string(64, 'a')}) {
    auto config = Parse({"--robot-name", bad});
    ASSERT_FALSE(config.has_value()) << bad;
    EXPECT_EQ(config.error().pointer, "/robot_name");
    EXPECT_NE(config.error().message.find("robot_name must be"),
              std::string::npos);
  }
}

TEST(ServeConfig, SimSpeedIsAPositiveFactorUpToFifty) {
  EXPECT_EQ(Parse({"--sim-speed", "4"})->sim_speed, 4.0);

  auto config = Parse({"--sim-speed", "0"});

  ASSERT_FALSE(config.has_value());
  EXPECT_EQ(config.error().message, "sim_speed must be in (0, 50], got 0");
  EXPECT_EQ(config.error().pointer, "/sim_speed");
}

TEST(ServeConfig, NonNumericValueIsNamed) {
  auto config = Parse({"--port", "eighty"});

  ASSERT_FALSE(config.has_value());
  EXPECT_NE(
      config.error().message.find("port must be an integer, got 'eighty'"),
      std::string::npos)
      << config.error().message;
}

TEST(ServeConfig, NaNTimeoutIsRefused) {
  auto config = Parse({"--read-timeout-s", "nan"});

  ASSERT_FALSE(config.has_value());
  EXPECT_EQ(config.error().pointer, "/read_timeout_s");
}

TEST(ServeConfig, MissingFlagValueIsNamed) {
  auto config = Parse({"--port"});

  ASSERT_FALSE(config.has_value());
  EXPECT_EQ(config.error().message, "--port needs a value");
}

TEST(ServeConfig, ConfigFileIsAppliedAndFlagsWin) {
  test::TempDir dir;
  const std::string file = dir.File("ltnav.json");
  std::ofstream(file) << R"({"port": 9000, "log_level": "warn",
                            "data_dir": "/var/lib/ltnav"})";

  auto config = Parse({"--port", "9100", "--config", file});

  ASSERT_TRUE(config.has_value()) << config.error().message;
  EXPECT_EQ(config->port, 9100);
  EXPECT_EQ(config->log_level, LogLevel::kWarn);
  EXPECT_EQ(config->data_dir, "/var/lib/ltnav");
}

TEST(ServeConfig, ConfigFileUnknownKeyIsNamedWithTheFile) {
  ServeConfig config;

  engine::Status s = ApplyConfigJson(R"({"prot": 1})", "my.json", config);

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().message, "my.json: unknown key 'prot'");
}

TEST(ServeConfig, ConfigFileWrongTypeIsNamed) {
  ServeConfig config;

  engine::Status s = ApplyConfigJson(R"({"port": "8080"})", "my.json", config);

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().message,
            "my.json: port must be an integer, got \"8080\"");
}

TEST(ServeConfig, ConfigFileThatIsNotJsonIsRefused) {
  ServeConfig config;

  engine::Status s = ApplyConfigJson("{port: 1", "my.json", config);

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().message, "my.json: not valid JSON");
}

TEST(ServeConfig, MissingConfigFileIsNamed) {
  auto config = Parse({"--config", "/nonexistent/ltnav.json"});

  ASSERT_FALSE(config.has_value());
  EXPECT_EQ(config.error().message,
            "cannot read config file /nonexistent/ltnav.json");
}

TEST(ServeConfig, EveryShippedConfigFileIsValid) {
  test::TempDir dir;
  const std::string token_file = dir.File("token");
  std::ofstream(token_file) << "shipped-config-test-token\n";
  for (const char* name :
       {"ltnav.example.json", "ltnav.service.json", "pioneer.example.json"}) {
    const std::string file =
        ltnav::test::SourceDir() + "/deploy/config/" + name;
    // The token file a robot has in /etc/ltnav/token, here a temp file.
    auto config = Parse({"--config", file, "--auth-token-file", token_file});

    EXPECT_TRUE(config.has_value()) << name << ": " << config.error().message;
  }
}

TEST(ServeConfig, HelpListsEveryFlag) {
  const std::string usage = ServeUsage();

  for (const char* flag : {"--address", "--port", "--data-dir", "--web-dir",
                           "--log-level", "--read-timeout-s", "--config"}) {
    EXPECT_NE(usage.find(flag), std::string::npos) << flag;
  }
}

}  // namespace
}  // namespace ltnav::server

namespace ltnav::server {
namespace {

TEST(ServeConfig, BaseSelectsARealRobotWithoutCodeChanges) {
  bool help = false;
  auto config = ParseServeArgs(
      {"--base", "p2os:/dev/ttyUSB0", "--camera", "capture:0"}, help);
  ASSERT_TRUE(config.has_value()) << config.error().message;
  EXPECT_EQ(config->base, "p2os:/dev/ttyUSB0");

  auto bad = ParseServeArgs({"--base", "roomba"}, help);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().pointer, "/base");
}

}  // namespace
}  // namespace ltnav::server

namespace ltnav::server {
namespace {

TEST(ServeConfig, AllowedOriginsFromFileAndFlag) {
  ServeConfig config;
  ASSERT_TRUE(ApplyConfigJson(R"({"allowed_origins": ["http://a.local:5173"]})",
                              "f.json", config)
                  .has_value());
  EXPECT_EQ(config.allowed_origins,
            std::vector<std::string>{"http://a.local:5173"});

  bool help = false;
  auto flagged =
      ParseServeArgs({"--allowed-origins", "http://a:1,https://b"}, help);
  ASSERT_TRUE(flagged.has_value()) << flagged.error().message;
  EXPECT_EQ(flagged->allowed_origins.size(), 2u);

  auto bad = ParseServeArgs({"--allowed-origins", "ftp://x"}, help);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().pointer, "/allowed_origins/0");
}

}  // namespace
}  // namespace ltnav::server

namespace ltnav::server {
namespace {

TEST(ServeConfig, TheRenderedCameraGoesWithTheSimulatorsBase) {
  bool help = false;

  auto rendered = ParseServeArgs({"--camera", "render"}, help);
  auto real_base = ParseServeArgs(
      {"--base", "udp:192.0.2.1:9000", "--camera", "render"}, help);

  ASSERT_TRUE(rendered.has_value()) << rendered.error().message;
  EXPECT_EQ(rendered->camera, "render");
  ASSERT_FALSE(real_base.has_value());
  EXPECT_EQ(real_base.error().pointer, "/camera");
}

TEST(ServeConfig, TheSimulatorsCameraGoesOnlyWithTheSimulatorsBase) {
  bool help = false;

  auto real_base_sim_camera =
      ParseServeArgs({"--base", "udp:192.0.2.1:9000"}, help);
  auto sim_base_real_camera = ParseServeArgs({"--camera", "capture:0"}, help);

  ASSERT_FALSE(real_base_sim_camera.has_value());
  EXPECT_EQ(real_base_sim_camera.error().pointer, "/camera");
  ASSERT_FALSE(sim_base_real_camera.has_value());
  EXPECT_EQ(sim_base_real_camera.error().message,
            "camera must be sim or render with base sim, got 'capture:0'");
}

TEST(ServeConfig, NonLoopbackWithoutATokenRefusesToStart) {
  auto config = Parse({"--address", "0.0.0.0"});

  ASSERT_FALSE(config.has_value());
  EXPECT_EQ(config.error().pointer, "/auth_token");
  EXPECT_NE(config.error().message.find("0.0.0.0 is not loopback"),
            std::string::npos)
      << config.error().message;
}

TEST(ServeConfig, LoopbackNeedsNoTokenButAuthRequiredDoes) {
  auto loopback = Parse({"--address", "::1"});
  auto forced = Parse({"--auth-required=true"});

  ASSERT_TRUE(loopback.has_value()) << loopback.error().message;
  EXPECT_FALSE(loopback->AuthRequired());
  ASSERT_FALSE(forced.has_value());
  EXPECT_EQ(forced.error().pointer, "/auth_token");
}

TEST(ServeConfig, TokenFileIsReadTrimmedAndNeverEchoed) {
  test::TempDir dir;
  std::ofstream(dir.File("token")) << "  s3cret-token-abcdefgh \nsecond line\n";
  std::ofstream(dir.File("short")) << "s3cret\n";

  auto config =
      Parse({"--address", "0.0.0.0", "--auth-token-file", dir.File("token")});
  auto too_short =
      Parse({"--address", "0.0.0.0", "--auth-token-file", dir.File("short")});

  ASSERT_TRUE(config.has_value()) << config.error().message;
  EXPECT_TRUE(config->AuthRequired());
  EXPECT_EQ(config->auth_token, "s3cret-token-abcdefgh");
  ASSERT_FALSE(too_short.has_value());
  EXPECT_EQ(too_short.error().pointer, "/auth_token");
  EXPECT_EQ(too_short.error().message.find("s3cret"), std::string::npos);
}

TEST(ServeConfig, MissingTokenFileAndBothTokenSourcesAreRefused) {
  test::TempDir dir;
  std::ofstream(dir.File("token")) << "s3cret-token-abcdefgh\n";

  auto missing = Parse({"--auth-token-file", "/nonexistent/token"});
  auto both = Parse({"--auth-token", "s3cret-token-abcdefgh",
                     "--auth-token-file", dir.File("token")});

  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().message,
            "cannot read auth_token_file /nonexistent/token");
  ASSERT_FALSE(both.has_value());
  EXPECT_EQ(both.error().pointer, "/auth_token_file");
}

TEST(ServeConfig, CameraCalibrationIsForReplayAndCaptureCameras) {
  bool help = false;
  auto config = ParseServeArgs(
      {"--base", "udp:127.0.0.1:9000", "--camera", "replay:/tmp/x",
       "--camera-calibration", "/etc/ltnav/ring.json"},
      help);
  ASSERT_TRUE(config.has_value()) << config.error().message;
  EXPECT_EQ(config->camera_calibration, "/etc/ltnav/ring.json");
  EXPECT_TRUE(ParseServeArgs({}, help)->camera_calibration.empty());

  auto bad =
      ParseServeArgs({"--camera-calibration", "/etc/ltnav/ring.json"}, help);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().pointer, "/camera_calibration");
  EXPECT_NE(bad.error().message.find("camera 'sim'"), std::string::npos)
      << bad.error().message;
}

TEST(ServeConfig, LimitsAreValidated) {
  EXPECT_EQ(Parse({"--header-limit-bytes", "100"}).error().pointer,
            "/header_limit_bytes");
  EXPECT_EQ(Parse({"--ws-message-limit-bytes", "0"}).error().pointer,
            "/ws_message_limit_bytes");
  EXPECT_EQ(Parse({"--max-ws-clients", "0"}).error().pointer,
            "/max_ws_clients");
  EXPECT_EQ(Parse({"--auth-required", "yes"}).error().pointer,
            "/auth_required");
}

}  // namespace
}  // namespace ltnav::server

namespace ltnav::server {
namespace {

// The token's lookup order: systemd's credential, auth_token_file, auth_token.
class TokenCredentialTest : public ::testing::Test {
 protected:
  void WriteCredential(const std::string& text) {
    std::ofstream(dir_.File("token"), std::ios::trunc) << text;
  }
  test::TempDir dir_;
  test::ScopedEnv env_{"CREDENTIALS_DIRECTORY", dir_.path()};
};

TEST_F(TokenCredentialTest, TheCredentialWinsOverTheFileAndTheInlineToken) {
  WriteCredential("credential-token-0123456789\n");
  std::ofstream(dir_.File("file-token")) << "file-token-0123456789\n";

  auto over_file = Parse({"--auth-required", "true", "--auth-token-file",
                          dir_.File("file-token")});
  auto over_inline = Parse(
      {"--auth-required", "true", "--auth-token", "inline-token-0123456789"});
  // The configured file is not even opened.
  auto over_missing = Parse(
      {"--auth-required", "true", "--auth-token-file", "/nonexistent/token"});

  ASSERT_TRUE(over_file.has_value()) << over_file.error().message;
  EXPECT_EQ(over_file->auth_token, "credential-token-0123456789");
  EXPECT_EQ(over_file->auth_token_source,
            "the systemd credential " + dir_.File("token") +
                " (auth_token_file " + dir_.File("file-token") + " unused)");
  ASSERT_TRUE(over_inline.has_value()) << over_inline.error().message;
  EXPECT_EQ(over_inline->auth_token, "credential-token-0123456789");
  ASSERT_TRUE(over_missing.has_value()) << over_missing.error().message;
  EXPECT_EQ(over_missing->auth_token, "credential-token-0123456789");
}

TEST_F(TokenCredentialTest,
       ABlankOrAbsentCredentialFallsBackToTheFileThenTheInlineToken) {
  std::ofstream(dir_.File("file-token")) << "file-token-0123456789\n";
  WriteCredential("\n");  // the unit's SetCredential=token:\n default

  auto blank = Parse({"--auth-token-file", dir_.File("file-token")});
  auto blank_inline = Parse({"--auth-token", "inline-token-0123456789"});
  std::filesystem::remove(dir_.File("token"));
  auto absent = Parse({"--auth-token-file", dir_.File("file-token")});
  auto nothing = Parse({});

  ASSERT_TRUE(blank.has_value()) << blank.error().message;
  EXPECT_EQ(blank->auth_token, "file-token-0123456789");
  EXPECT_EQ(blank->auth_token_source,
            "auth_token_file " + dir_.File("file-token"));
  ASSERT_TRUE(blank_inline.has_value()) << blank_inline.error().message;
  EXPECT_EQ(blank_inline->auth_token, "inline-token-0123456789");
  EXPECT_EQ(blank_inline->auth_token_source, "auth_token");
  ASSERT_TRUE(absent.has_value()) << absent.error().message;
  EXPECT_EQ(absent->auth_token, "file-token-0123456789");
  ASSERT_TRUE(nothing.has_value()) << nothing.error().message;
  EXPECT_EQ(nothing->auth_token, "");
  EXPECT_EQ(nothing->auth_token_source, "");
}

TEST_F(TokenCredentialTest, ACredentialWithAnEmptyFirstLineIsNamed) {
  WriteCredential("\ncredential-token-0123456789\n");

  auto config = Parse({});

  ASSERT_FALSE(config.has_value());
  EXPECT_EQ(config.error().message, "the token credential " +
                                        dir_.File("token") +
                                        " has an empty first line");
}

}  // namespace
}  // namespace ltnav::server
