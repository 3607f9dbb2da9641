#include "server/serve_command.h"

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "db/database.h"
#include "drivers/base_factory.h"
#include "drivers/clock.h"
#include "server/api/router.h"
#include "server/http/http_server.h"
#include "server/log.h"

namespace ltnav::server {
namespace {

namespace fs = std::filesystem;

constexpr char kDatabaseFile[] = "ltnav.db";

std::chrono::milliseconds Millis(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000.0));
}

}  // namespace

std::string FindWebDir(const std::string& configured) {
  if (!configured.empty()) return configured;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates;
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / "share" / "ltnav" / "web");
    candidates.push_back(exe.parent_path() / "web");
  }
#ifdef LTNAV_SOURCE_WEB_DIR
  candidates.push_back(LTNAV_SOURCE_WEB_DIR);
#endif
  for (const fs::path& dir : candidates) {
    if (fs::is_regular_file(dir / "index.html", ec)) {
      return fs::weakly_canonical(dir, ec).string();
    }
  }
  return {};
}

int RunServe(const ServeConfig& config) {
  SetLogLevel(config.log_level);

  std::error_code ec;
  fs::create_directories(config.data_dir, ec);
  if (ec) {
    std::cerr << "ltnav serve: cannot create data_dir " << config.data_dir
              << ": " << ec.message() << "\n";
    return 1;
  }
  const std::string db_path = (fs::path(config.data_dir) / kDatabaseFile).string();
  engine::Result<std::unique_ptr<db::Database>> database =
      db::Database::Open(db_path);
  if (!database) {
    std::cerr << "ltnav serve: " << database.error().message << "\n";
    return 1;
  }
  LTNAV_LOG(kInfo, "db") << "route library " << db_path << " (schema v"
                         << (*database)->info().schema_version << ", journal "
                         << (*database)->info().journal_mode << ")";

  const std::string web_dir = FindWebDir(config.web_dir);
  if (web_dir.empty()) {
    LTNAV_LOG(kWarn, "serve") << "no dashboard folder found; set web_dir";
  } else {
    LTNAV_LOG(kInfo, "serve") << "dashboard from " << web_dir;
  }

  drivers::SteadyClock clock;
  // A hardware base connects now and holds zero velocity (its deadman) until
  // the robot loop drives it; the simulator is the default.
  const drivers::BaseSpec base_spec = *drivers::ParseBaseSpec(config.base);
  std::unique_ptr<drivers::RobotBase> hardware_base;
  if (base_spec.kind != drivers::BaseSpec::Kind::kSim) {
    auto base = drivers::StartHardwareBase(base_spec, clock);
    if (!base) {
      std::cerr << "ltnav serve: " << base.error().message << "\n";
      return 1;
    }
    hardware_base = std::move(*base);
  }
  api::Router router(clock, web_dir);
  http::HttpServer::Options options;
  options.address = config.address;
  options.port = config.port;
  options.body_limit_bytes = config.body_limit_bytes;
  options.read_timeout = Millis(config.read_timeout_s);
  options.max_connections = config.max_connections;
  options.shutdown_timeout = Millis(config.shutdown_timeout_s);
  http::HttpServer server(options, router);
  if (engine::Status s = server.Listen(); !s) {
    std::cerr << "ltnav serve: " << s.error().message << "\n";
    return 1;
  }
  LTNAV_LOG(kInfo, "serve") << "robot base " << config.base << ", camera "
                            << config.camera << ", world " << config.world;
  // The one line tests and scripts read to find the server.
  std::cout << "listening on " << server.url() << std::endl;
  LTNAV_LOG(kInfo, "serve") << "dashboard: open " << server.url()
                            << "/ in a browser";

  server.Run(/*handle_signals=*/true);
  LTNAV_LOG(kInfo, "serve") << "stopped";
  return 0;
}

}  // namespace ltnav::server
