#include "server/cli/serve_config.h"

#include <fstream>

#include <gtest/gtest.h>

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
  EXPECT_NE(config.error().message.find("port must be an integer, got 'eighty'"),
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
  EXPECT_EQ(s.error().message, "my.json: port must be an integer, got \"8080\"");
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
  for (const char* name : {"ltnav.example.json", "ltnav.service.json",
                           "pioneer.example.json"}) {
    const std::string file =
        std::string(LTNAV_SOURCE_DIR) + "/deploy/config/" + name;
    auto config = Parse({"--config", file});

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
  auto config = ParseServeArgs({"--base", "p2os:/dev/ttyUSB0", "--camera", "capture:0"}, help);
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
  ASSERT_TRUE(ApplyConfigJson(R"({"allowed_origins": ["http://a.local:5173"]})", "f.json",
                              config)
                  .has_value());
  EXPECT_EQ(config.allowed_origins, std::vector<std::string>{"http://a.local:5173"});

  bool help = false;
  auto flagged = ParseServeArgs({"--allowed-origins", "http://a:1,https://b"}, help);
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

TEST(ServeConfig, TheSimulatorsCameraGoesOnlyWithTheSimulatorsBase) {
  bool help = false;

  auto real_base_sim_camera = ParseServeArgs({"--base", "udp:192.0.2.1:9000"}, help);
  auto sim_base_real_camera = ParseServeArgs({"--camera", "capture:0"}, help);

  ASSERT_FALSE(real_base_sim_camera.has_value());
  EXPECT_EQ(real_base_sim_camera.error().pointer, "/camera");
  ASSERT_FALSE(sim_base_real_camera.has_value());
  EXPECT_EQ(sim_base_real_camera.error().message,
            "camera must be sim with base sim, got 'capture:0'");
}

}  // namespace
}  // namespace ltnav::server
