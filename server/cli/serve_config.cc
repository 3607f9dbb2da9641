#include "server/cli/serve_config.h"

#include <arpa/inet.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "drivers/base_spec.h"
#include "drivers/camera_spec.h"
#include "engine/common/validate.h"
#include "server/cli/flags.h"

namespace ltnav::server {
namespace {

using engine::InvalidArgument;
using engine::Result;
using engine::Status;
using nlohmann::json;

// One configurable field: its JSON key (also the flag: --key with '_' as
// '-'), a line of help, and how to set it from JSON and from a flag value.
struct Field {
  const char* key;
  const char* help;
  std::function<Status(const json&, ServeConfig&)> from_json;
  std::function<Status(const std::string&, ServeConfig&)> from_flag;
};

Status WrongType(const std::string& key, const char* want, const json& got) {
  return InvalidArgument(key + " must be " + want + ", got " + got.dump(),
                         "/" + key);
}

Field StringField(const char* key, const char* help,
                  std::string ServeConfig::*member) {
  return Field{key, help,
               [key, member](const json& v, ServeConfig& c) -> Status {
                 if (!v.is_string()) return WrongType(key, "a string", v);
                 c.*member = v.get<std::string>();
                 return {};
               },
               [member](const std::string& v, ServeConfig& c) -> Status {
                 c.*member = v;
                 return {};
               }};
}

Status SetInteger(const std::string& key, const std::string& text,
                  int64_t& out) {
  try {
    size_t used = 0;
    const long long value = std::stoll(text, &used);
    if (used != text.size()) throw std::invalid_argument(text);
    out = value;
    return {};
  } catch (const std::exception&) {
    return InvalidArgument(key + " must be an integer, got '" + text + "'",
                           "/" + key);
  }
}

template <typename Int>
Field IntegerField(const char* key, const char* help,
                   Int ServeConfig::*member) {
  return Field{key, help,
               [key, member](const json& v, ServeConfig& c) -> Status {
                 if (!v.is_number_integer())
                   return WrongType(key, "an integer", v);
                 c.*member = static_cast<Int>(v.get<int64_t>());
                 return {};
               },
               [key, member](const std::string& v, ServeConfig& c) -> Status {
                 int64_t value = 0;
                 if (Status s = SetInteger(key, v, value); !s) return s;
                 c.*member = static_cast<Int>(value);
                 return {};
               }};
}

Field SecondsField(const char* key, const char* help,
                   double ServeConfig::*member) {
  return Field{key, help,
               [key, member](const json& v, ServeConfig& c) -> Status {
                 if (!v.is_number()) return WrongType(key, "a number", v);
                 c.*member = v.get<double>();
                 return {};
               },
               [key, member](const std::string& v, ServeConfig& c) -> Status {
                 try {
                   size_t used = 0;
                   const double value = std::stod(v, &used);
                   if (used != v.size()) throw std::invalid_argument(v);
                   c.*member = value;
                   return {};
                 } catch (const std::exception&) {
                   return InvalidArgument(
                       std::string(key) + " must be a number, got '" + v + "'",
                       std::string("/") + key);
                 }
               }};
}

Field StringListField(const char* key, const char* help,
                      std::vector<std::string> ServeConfig::*member) {
  return Field{key, help,
               [key, member](const json& v, ServeConfig& c) -> Status {
                 if (!v.is_array())
                   return WrongType(key, "an array of strings", v);
                 std::vector<std::string> out;
                 for (const json& item : v) {
                   if (!item.is_string())
                     return WrongType(key, "an array of strings", v);
                   out.push_back(item.get<std::string>());
                 }
                 c.*member = std::move(out);
                 return {};
               },
               [member](const std::string& v, ServeConfig& c) -> Status {
                 std::vector<std::string> out;
                 std::stringstream in(v);
                 for (std::string item; std::getline(in, item, ',');) {
                   if (!item.empty()) out.push_back(item);
                 }
                 c.*member = std::move(out);
                 return {};
               }};
}

Field BoolField(const char* key, const char* help, bool ServeConfig::*member) {
  return Field{
      key, help,
      [key, member](const json& v, ServeConfig& c) -> Status {
        if (!v.is_boolean()) return WrongType(key, "true or false", v);
        c.*member = v.get<bool>();
        return {};
      },
      [key, member](const std::string& v, ServeConfig& c) -> Status {
        if (v != "true" && v != "false") {
          return InvalidArgument(
              std::string(key) + " must be true or false, got '" + v + "'",
              std::string("/") + key);
        }
        c.*member = v == "true";
        return {};
      }};
}

// Minimum token length: 16 characters (e.g. `openssl rand -hex 16` gives 32).
constexpr size_t kMinTokenChars = 16;

Field LogLevelField() {
  auto set = [](const std::string& v, ServeConfig& c) -> Status {
    Result<LogLevel> level = ParseLogLevel(v);
    if (!level) return InvalidArgument(level.error().message, "/log_level");
    c.log_level = *level;
    return {};
  };
  return Field{"log_level", "trace|debug|info|warn|error|off (default info)",
               [set](const json& v, ServeConfig& c) -> Status {
                 if (!v.is_string())
                   return WrongType("log_level", "a string", v);
                 return set(v.get<std::string>(), c);
               },
               set};
}

// A robot name goes into a Prometheus label and JSON unescaped: a host
// name's characters only.
bool ValidRobotName(const std::string& name) {
  if (name.empty() || name.size() > 63) return false;
  return std::all_of(name.begin(), name.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' ||
           ch == '_' || ch == '-';
  });
}

const std::vector<Field>& Fields() {
  static const std::vector<Field> fields = {
      StringField("address", "address to bind (default 127.0.0.1)",
                  &ServeConfig::address),
      IntegerField("port", "TCP port, 0 picks a free one (default 8080)",
                   &ServeConfig::port),
      StringField("data_dir",
                  "folder of the SQLite route library (default ./ltnav-data)",
                  &ServeConfig::data_dir),
      StringField("web_dir", "dashboard folder (default: found beside ltnav)",
                  &ServeConfig::web_dir),
      LogLevelField(),
      StringField("base",
                  "robot base: sim, p2os:DEVICE, udp:HOST:PORT (default sim)",
                  &ServeConfig::base),
      StringField("camera",
                  "camera: sim, render, none, replay:PATH, capture:DEVICE "
                  "(default sim)",
                  &ServeConfig::camera),
      StringField(
          "camera_calibration",
          "ring calibration file of a replay or capture camera "
          "(ltnav vision calibrate; default: estimated from the first frame)",
          &ServeConfig::camera_calibration),
      StringField("world", "simulated world (default indoor-lab)",
                  &ServeConfig::world),
      SecondsField("sim_speed",
                   "simulated seconds per wall second, (0, 50] (default 1)",
                   &ServeConfig::sim_speed),
      IntegerField("body_limit_bytes", "largest request body (default 1048576)",
                   &ServeConfig::body_limit_bytes),
      SecondsField("read_timeout_s",
                   "idle HTTP connection timeout (default 30)",
                   &ServeConfig::read_timeout_s),
      IntegerField("max_connections",
                   "concurrent HTTP connections (default 64)",
                   &ServeConfig::max_connections),
      SecondsField("shutdown_timeout_s",
                   "longest graceful shutdown (default 1)",
                   &ServeConfig::shutdown_timeout_s),
      StringListField(
          "allowed_origins",
          "browser origins besides the server's own that may change "
          "state and open the streams (default none)",
          &ServeConfig::allowed_origins),
      StringListField(
          "allowed_hosts",
          "host names the Host header may carry besides IP literals "
          "and localhost (default none)",
          &ServeConfig::allowed_hosts),
      StringListField(
          "trusted_proxies",
          "IP addresses of reverse proxies whose forwarding headers "
          "are believed (default none)",
          &ServeConfig::trusted_proxies),
      StringField("public_origin",
                  "the URL operators open through a proxy, e.g. "
                  "https://robot.example (default none)",
                  &ServeConfig::public_origin),
      IntegerField("header_limit_bytes",
                   "largest request line + headers, 431 beyond (default 8192)",
                   &ServeConfig::header_limit_bytes),
      IntegerField("ws_message_limit_bytes",
                   "largest WebSocket message from a client (default 4096)",
                   &ServeConfig::ws_message_limit_bytes),
      IntegerField("max_ws_clients",
                   "concurrent stream + Foxglove clients (default 64)",
                   &ServeConfig::max_ws_clients),
      StringField("auth_token",
                  "bearer token for mutating requests and streams; required "
                  "off loopback (prefer auth_token_file)",
                  &ServeConfig::auth_token),
      StringField("auth_token_file",
                  "file whose first line is the bearer token",
                  &ServeConfig::auth_token_file),
      BoolField("auth_required",
                "true: require the token on loopback too (default false)",
                &ServeConfig::auth_required),
      StringField("robot_name",
                  "this robot's name in health, /metrics and Foxglove "
                  "(default: the host name)",
                  &ServeConfig::robot_name),
  };
  return fields;
}

const Field* FindField(const std::string& key) {
  for (const Field& f : Fields()) {
    if (key == f.key) return &f;
  }
  return nullptr;
}

std::string FlagName(const char* key) {
  std::string flag = std::string("--") + key;
  for (char& ch : flag) {
    if (ch == '_') ch = '-';
  }
  return flag;
}

Status WithSource(Status status, const std::string& source) {
  if (status) return status;
  engine::Error e = status.error();
  e.message = source + ": " + e.message;
  return e;
}

Status ReadFile(const std::string& path, std::string& text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return InvalidArgument("cannot read config file " + path, "/config");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  text = buffer.str();
  return {};
}

}  // namespace

api::RequestGuard::Options ServeConfig::GuardOptions() const {
  return {.allowed_origins = allowed_origins,
          .allowed_hosts = allowed_hosts,
          .trusted_proxies = trusted_proxies,
          .public_origin = public_origin};
}

bool ServeConfig::AuthRequired() const {
  if (auth_required) return true;
  unsigned char v4[4];
  if (inet_pton(AF_INET, address.c_str(), v4) == 1) return v4[0] != 127;
  unsigned char v6[16];
  if (inet_pton(AF_INET6, address.c_str(), v6) == 1) {
    static const unsigned char kLoopback6[16] = {0, 0, 0, 0, 0, 0, 0, 0,
                                                 0, 0, 0, 0, 0, 0, 0, 1};
    return std::memcmp(v6, kLoopback6, 16) != 0;
  }
  return true;
}

namespace {

// The first line of `path`, trimmed; `blank` when the whole file holds
// nothing but white space. nullopt when it cannot be read.
std::optional<std::string> ReadTokenLine(const std::string& path,
                                         bool* blank = nullptr) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  const std::string all((std::istreambuf_iterator<char>(in)),
                        std::istreambuf_iterator<char>());
  if (in.bad()) return std::nullopt;
  if (blank != nullptr)
    *blank = all.find_first_not_of(" \t\r\n") == std::string::npos;
  const std::string line = all.substr(0, all.find('\n'));
  const size_t first = line.find_first_not_of(" \t\r");
  const size_t last = line.find_last_not_of(" \t\r");
  return first == std::string::npos ? "" : line.substr(first, last - first + 1);
}

}  // namespace

Status LoadAuthTokenFile(ServeConfig& config) {
  // 1. systemd's credential (LoadCredential=token:/etc/ltnav/token): the
  // service manager reads the root-only file and hands this process a copy
  // it may read. A blank one is the unit's default for "no token file".
  if (const char* dir = std::getenv("CREDENTIALS_DIRECTORY");
      dir != nullptr && *dir != '\0') {
    const std::string path = std::string(dir) + "/" + kTokenCredential;
    std::error_code ec;
    if (std::filesystem::exists(path, ec)) {
      bool blank = false;
      const std::optional<std::string> token = ReadTokenLine(path, &blank);
      if (!token) {
        return InvalidArgument("cannot read the token credential " + path,
                               "/auth_token_file");
      }
      if (!blank) {
        if (token->empty()) {
          return InvalidArgument(
              "the token credential " + path + " has an empty first line",
              "/auth_token_file");
        }
        config.auth_token = *token;
        config.auth_token_source = "the systemd credential " + path;
        if (!config.auth_token_file.empty()) {
          config.auth_token_source +=
              " (auth_token_file " + config.auth_token_file + " unused)";
        }
        return {};
      }
    }
  }
  // 2. auth_token_file; 3. auth_token, as configured.
  if (config.auth_token_file.empty()) {
    if (!config.auth_token.empty()) config.auth_token_source = "auth_token";
    return {};
  }
  if (!config.auth_token.empty()) {
    return InvalidArgument("set auth_token or auth_token_file, not both",
                           "/auth_token_file");
  }
  const std::optional<std::string> token =
      ReadTokenLine(config.auth_token_file);
  if (!token) {
    return InvalidArgument(
        "cannot read auth_token_file " + config.auth_token_file,
        "/auth_token_file");
  }
  if (token->empty()) {
    return InvalidArgument("auth_token_file " + config.auth_token_file +
                               " has an empty first line",
                           "/auth_token_file");
  }
  config.auth_token = *token;
  config.auth_token_source = "auth_token_file " + config.auth_token_file;
  return {};
}

Status ServeConfig::Validate() const {
  if (address.empty())
    return InvalidArgument("address must not be empty", "/address");
  unsigned char buf[16];
  if (inet_pton(AF_INET, address.c_str(), buf) != 1 &&
      inet_pton(AF_INET6, address.c_str(), buf) != 1) {
    return InvalidArgument(
        "address must be an IPv4 or IPv6 literal, got '" + address + "'",
        "/address");
  }
  if (Status s = engine::RequireInRange("port", port, 0, 65535); !s) return s;
  if (data_dir.empty())
    return InvalidArgument("data_dir must not be empty", "/data_dir");
  if (Result<drivers::BaseSpec> spec = drivers::ParseBaseSpec(base); !spec) {
    return spec.error();
  }
  Result<drivers::CameraSpec> camera_spec = drivers::ParseCameraSpec(camera);
  if (!camera_spec) return camera_spec.error();
  // The simulator is one rig: its camera sees its world, its base moves in it.
  const bool sim_base = base == "sim";
  const bool sim_camera =
      camera_spec->kind == drivers::CameraSpec::Kind::kSim ||
      camera_spec->kind == drivers::CameraSpec::Kind::kRender;
  if (sim_base != sim_camera) {
    return InvalidArgument(
        sim_base
            ? "camera must be sim or render with base sim, got '" + camera + "'"
            : "camera must be none, replay:PATH or capture:DEVICE with base " +
                  base + ", got '" + camera + "'",
        "/camera");
  }
  if (!camera_calibration.empty() &&
      camera_spec->kind != drivers::CameraSpec::Kind::kReplay &&
      camera_spec->kind != drivers::CameraSpec::Kind::kCapture) {
    return InvalidArgument(
        "camera_calibration applies to a replay:PATH or capture:DEVICE camera, "
        "got camera '" +
            camera + "'",
        "/camera_calibration");
  }
  if (world.empty())
    return InvalidArgument("world must not be empty", "/world");
  if (Status s = engine::FirstError({
          engine::RequireInRange("sim_speed", sim_speed,
                                 engine::OpenClosed(0.0, 50.0)),
          engine::RequireInRange("body_limit_bytes", body_limit_bytes, 1024,
                                 int64_t{1} << 30),
          engine::RequirePositive("read_timeout_s", read_timeout_s),
          engine::RequireInRange("max_connections", max_connections, 1, 100000),
          engine::RequireInRange("shutdown_timeout_s", shutdown_timeout_s,
                                 engine::OpenClosed(0.0, 60.0)),
          api::RequestGuard::Validate(GuardOptions()),
          engine::RequireInRange("header_limit_bytes", header_limit_bytes, 1024,
                                 int64_t{1} << 20),
          engine::RequireInRange("ws_message_limit_bytes",
                                 ws_message_limit_bytes, 256, int64_t{1} << 24),
          engine::RequireInRange("max_ws_clients", max_ws_clients, 1, 10000),
      });
      !s) {
    return s;
  }
  if (!robot_name.empty() && !ValidRobotName(robot_name)) {
    return InvalidArgument(
        "robot_name must be 1 to 63 of A-Z a-z 0-9 . _ -, got '" + robot_name +
            "'",
        "/robot_name");
  }
  // The token's value never appears in a message.
  if (!auth_token.empty() && auth_token.size() < kMinTokenChars) {
    return InvalidArgument(
        "auth_token must have at least " + std::to_string(kMinTokenChars) +
            " characters, got " + std::to_string(auth_token.size()),
        "/auth_token");
  }
  if (AuthRequired() && auth_token.empty()) {
    return InvalidArgument(
        auth_required ? "auth_required is true but no auth_token or "
                        "auth_token_file is set"
                      : "address " + address +
                            " is not loopback: set auth_token_file (or "
                            "auth_token) so that remote "
                            "clients need a bearer token, or bind 127.0.0.1",
        "/auth_token");
  }
  return {};
}

Status ApplyConfigJson(const std::string& text, const std::string& source,
                       ServeConfig& config) {
  const json doc = json::parse(text, nullptr, /*allow_exceptions=*/false,
                               /*ignore_comments=*/true);
  if (doc.is_discarded()) {
    return InvalidArgument(source + ": not valid JSON", "");
  }
  if (!doc.is_object()) {
    return InvalidArgument(source + ": must be a JSON object", "");
  }
  for (const auto& [key, value] : doc.items()) {
    const Field* field = FindField(key);
    if (field == nullptr) {
      return InvalidArgument(source + ": unknown key '" + key + "'", "/" + key);
    }
    if (Status s = field->from_json(value, config); !s) {
      return WithSource(s, source);
    }
  }
  return {};
}

Result<ServeConfig> ParseServeArgs(const std::vector<std::string>& args,
                                   bool& help) {
  ServeConfig config;
  // The flags are collected first and applied over the config file, so that
  // they win wherever they stand.
  std::string config_file;
  std::vector<std::pair<const Field*, std::string>> given;
  Flags flags("ltnav serve", "");
  flags.Text("--config", config_file);
  for (const Field& f : Fields()) {
    const std::string flag = FlagName(f.key);
    // --data: the short form of --data-dir.
    flags.Value(flag == "--data-dir" ? flag + ",--data" : flag,
                [&given, &f](const std::string& value) {
                  given.emplace_back(&f, value);
                  return std::string();
                });
  }
  Result<bool> read = flags.Read(args);
  if (!read) return read.error();
  help = *read;
  if (help) return config;
  if (!config_file.empty()) {
    std::string text;
    if (Status s = ReadFile(config_file, text); !s) return s.error();
    if (Status s = ApplyConfigJson(text, config_file, config); !s)
      return s.error();
  }
  for (const auto& [field, value] : given) {
    if (Status s = field->from_flag(value, config); !s) {
      return WithSource(s, FlagName(field->key)).error();
    }
  }
  if (Status s = LoadAuthTokenFile(config); !s) return s.error();
  if (Status s = config.Validate(); !s) return s.error();
  return config;
}

std::string ServeUsage() {
  std::ostringstream out;
  out << "usage: ltnav serve [--config FILE] [flags]\n\n"
         "Runs the navigation server: the robot loop, the REST/WebSocket API\n"
         "under /api/v1 and the dashboard. Flags override the config file,\n"
         "which overrides the defaults. Each flag is also a config key\n"
         "(--read-timeout-s is \"read_timeout_s\").\n\n"
         "  --config FILE              JSON configuration file\n"
         "  --data DIR                 same as --data-dir\n";
  for (const Field& f : Fields()) {
    std::string flag = FlagName(f.key);
    out << "  " << flag
        << std::string(flag.size() < 27 ? 27 - flag.size() : 1, ' ') << f.help
        << "\n";
  }
  return out.str();
}

std::string ResolveRobotName(const ServeConfig& config) {
  if (!config.robot_name.empty()) return config.robot_name;
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) == 0 && ValidRobotName(host))
    return host;
  return "ltnav";
}

}  // namespace ltnav::server
