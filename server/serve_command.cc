#include "server/serve_command.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <string>

#include "drivers/base_factory.h"
#include "drivers/camera/panorama_snapshot.h"
#include "drivers/camera/vision_camera.h"
#include "drivers/camera_spec.h"
#include "drivers/clock.h"
#include "engine/vision/ring_calibration.h"
#include "server/api/auth.h"
#include "server/api/camera_handlers.h"
#include "server/api/data_handlers.h"
#include "server/api/library_handlers.h"
#include "server/api/metrics.h"
#include "server/api/ops_handlers.h"
#include "server/api/router.h"
#include "server/check_stop.h"
#include "server/http/http_server.h"
#include "server/log.h"
#include "server/runtime/library_service.h"
#include "server/runtime/operations.h"
#include "server/runtime/robot_loop.h"
#include "server/runtime/telemetry_hub.h"
#include "server/sim_rig.h"
#include "server/source_tree.h"
#include "server/systemd_notify.h"

namespace ltnav::server {
namespace {

namespace fs = std::filesystem;

constexpr char kDatabaseFile[] = "ltnav.db";
// The served simulation is the same run every time.
constexpr uint64_t kSimSeed = 1;

std::chrono::milliseconds Millis(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000.0));
}

// An error that ends `serve`, on stderr (an error in the journal).
std::ostream& ServeError() {
  return std::cerr << JournalPrefix(LogLevel::kError) << "ltnav serve: ";
}

int64_t UnixMillis() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

namespace {

std::vector<fs::path> ShareCandidates(const std::string& name,
                                      const std::string& source_relative) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates;
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / "share" / "ltnav" / name);
    candidates.push_back(exe.parent_path() / name);
  }
  candidates.push_back(SourceTreeDir() / source_relative);
  return candidates;
}

}  // namespace

std::string FindWebDir(const std::string& configured) {
  if (!configured.empty()) return configured;
  std::error_code ec;
  for (const fs::path& dir : ShareCandidates("web", "web")) {
    if (fs::is_regular_file(dir / "index.html", ec)) {
      return fs::weakly_canonical(dir, ec).string();
    }
  }
  return {};
}

std::vector<std::string> WorldSearchDirs() {
  std::vector<std::string> dirs;
  std::error_code ec;
  for (const fs::path& dir : ShareCandidates("worlds", "drivers/sim/worlds")) {
    if (fs::is_directory(dir, ec))
      dirs.push_back(fs::weakly_canonical(dir, ec).string());
  }
  return dirs;
}

int RunServe(const ServeConfig& config) {
  SetLogLevel(config.log_level);
  if (!config.auth_token_source.empty()) {
    LTNAV_LOG(kInfo, "serve")
        << "auth: the token from " << config.auth_token_source;
  }

  std::error_code ec;
  fs::create_directories(config.data_dir, ec);
  if (ec) {
    ServeError() << "cannot create data_dir " << config.data_dir << ": "
                 << ec.message() << "\n";
    return 1;
  }
  const std::string db_path =
      (fs::path(config.data_dir) / kDatabaseFile).string();
  engine::Result<std::unique_ptr<runtime::LibraryService>> library =
      runtime::LibraryService::Open(db_path, UnixMillis);
  if (!library) {
    ServeError() << library.error().message << "\n";
    return 1;
  }
  LTNAV_LOG(kInfo, "db") << "route library " << db_path << " (schema v"
                         << (*library)->info().schema_version << ", journal "
                         << (*library)->info().journal_mode << ")";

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
      ServeError() << base.error().message << "\n";
      return 1;
    }
    hardware_base = std::move(*base);
  }
  // The robot loop runs on the simulator; a hardware base waits for a real
  // camera source (the vision pipeline) before it gets one.
  runtime::TelemetryHub hub(UnixMillis);
  const drivers::CameraSpec camera_spec =
      *drivers::ParseCameraSpec(config.camera);
  std::unique_ptr<SimRig> rig;
  std::unique_ptr<drivers::VisionCameraSource> hardware_camera;
  std::unique_ptr<runtime::RobotLoop> loop;
  if (base_spec.kind == drivers::BaseSpec::Kind::kSim) {
    auto created = SimRig::Create(
        config.world, WorldSearchDirs(), clock, kSimSeed, config.sim_speed,
        camera_spec.kind == drivers::CameraSpec::Kind::kRender);
    if (!created) {
      ServeError() << "world " << config.world << ": "
                   << created.error().message << "\n";
      return 1;
    }
    rig = std::move(*created);
    LTNAV_LOG(kInfo, "serve") << "simulated world " << rig->world_file();
    loop = std::make_unique<runtime::RobotLoop>(
        rig->camera(), rig->base(), hub, clock, runtime::RobotLoop::Options{},
        [r = rig.get()] { return r->truth(); });
  } else if (camera_spec.kind == drivers::CameraSpec::Kind::kNone) {
    LTNAV_LOG(kWarn, "serve")
        << "camera none: the robot loop is not running; base " << config.base
        << " holds zero velocity";
  } else {
    drivers::VisionCameraOptions camera_options;
    camera_options.input = camera_spec.input;
    camera_options.capture =
        camera_spec.kind == drivers::CameraSpec::Kind::kCapture;
    if (!config.camera_calibration.empty()) {
      std::ifstream in(config.camera_calibration);
      std::string text((std::istreambuf_iterator<char>(in)), {});
      const auto ring = engine::ParseRingCalibration(text);
      if (!in || !ring) {
        std::cerr << "ltnav serve: camera_calibration "
                  << config.camera_calibration << ": "
                  << (in ? ring.error().message : "cannot read the file")
                  << "\n";
        return 2;
      }
      camera_options.calibration_json = std::move(text);
    }
    auto opened = drivers::OpenVisionCamera(camera_options, clock);
    if (!opened) {
      ServeError() << "camera " << config.camera << ": "
                   << opened.error().message << "\n";
      return 1;
    }
    hardware_camera = std::move(*opened);
    loop = std::make_unique<runtime::RobotLoop>(*hardware_camera,
                                                *hardware_base, hub, clock,
                                                runtime::RobotLoop::Options{});
  }
  // A failed check (a bug) engages the e-stop before the process aborts.
  std::optional<CheckFailureStop> check_stop;
  if (hardware_base) {
    check_stop.emplace(*hardware_base);
  } else if (rig) {
    check_stop.emplace(rig->base());
  }
  // Teach, repeat and missions: a worker between the loop and the library.
  std::unique_ptr<runtime::Operations> operations;
  if (loop) {
    operations = std::make_unique<runtime::Operations>(
        *loop, **library, hub, UnixMillis, runtime::Operations::Options{});
    operations->AttachTo(*loop);
    loop->Start();
  }
  // The Camera view's panorama: the simulated world drawn at the last true
  // pose, or the vision pipeline's last unwarped panorama of a replay or
  // capture camera; none with camera none (503).
  std::unique_ptr<drivers::PanoramaSnapshot> snapshot;
  api::PanoramaSource panorama_source;
  if (hardware_camera && loop) {
    panorama_source = [c = hardware_camera.get()] {
      return c->LatestPanoramaJpeg();
    };
  } else if (rig && loop) {
    auto created =
        drivers::PanoramaSnapshot::Create(rig->world(), rig->camera_options());
    if (created) {
      snapshot = std::move(*created);
      panorama_source =
          [s = snapshot.get(),
           l = loop.get()]() -> engine::Result<drivers::EncodedImage> {
        const std::optional<drivers::PlanarPose> truth = l->status().truth;
        if (!truth) return engine::Unavailable("no camera frame yet");
        return s->RenderJpeg(*truth, 0.0);
      };
    } else {
      LTNAV_LOG(kWarn, "serve")
          << "no camera panorama: " << created.error().message;
    }
  }
  api::Router router(clock, web_dir, loop.get(),
                     {.camera_panorama = static_cast<bool>(panorama_source)});
  // Health tells the truth: base link, camera frames, loop rhythm, storage.
  const std::string robot_name = ResolveRobotName(config);
  router.set_health({.robot_name = robot_name,
                     .base = hardware_base ? hardware_base.get()
                             : rig         ? &rig->base()
                                           : nullptr,
                     .library = library->get(),
                     .data_dir = config.data_dir});
  api::AddLibraryRoutes(router.routes(), **library);
  api::AddDataRoutes(router.routes(), **library);
  api::Authenticator::Options auth_options;
  auth_options.required = config.AuthRequired();
  auth_options.token = config.auth_token;
  api::Authenticator auth(auth_options, clock);
  router.set_authenticator(&auth);
  api::AddAuthRoutes(router.routes(), auth);
  api::ServerMetrics metrics(clock);
  metrics.set_robot_name(robot_name);
  api::AddMetricsRoutes(router.routes(), metrics, loop.get(), &hub, &auth);
  LTNAV_LOG(kInfo, "serve")
      << (auth.required() ? "auth: a bearer token is required for mutating "
                            "requests and streams"
                          : "auth: not required (loopback)");
  // Handler modules register their routes here, before the server starts.
  api::AddOpsRoutes(router.routes(), operations.get(), loop.get());
  api::AddCameraRoutes(router.routes(), clock, panorama_source);
  http::HttpServer::Options options;
  options.address = config.address;
  options.port = config.port;
  options.body_limit_bytes = config.body_limit_bytes;
  options.read_timeout = Millis(config.read_timeout_s);
  options.max_connections = config.max_connections;
  options.shutdown_timeout = Millis(config.shutdown_timeout_s);
  options.guard = config.GuardOptions();
  options.header_limit_bytes = config.header_limit_bytes;
  options.ws_message_limit_bytes = config.ws_message_limit_bytes;
  options.max_ws_clients = config.max_ws_clients;
  options.metrics = &metrics;
  http::HttpServer server(options, router, &hub);
  if (engine::Status s = server.Listen(); !s) {
    ServeError() << s.error().message << "\n";
    if (loop) loop->Stop();
    return 1;
  }
  LTNAV_LOG(kInfo, "serve") << "robot base " << config.base << ", camera "
                            << config.camera << ", world " << config.world;
  server.CatchSignals();
  // The one line tests and scripts read to find the server.
  std::cout << "listening on " << server.url() << std::endl;
  LTNAV_LOG(kInfo, "serve")
      << "dashboard: open " << server.url() << "/ in a browser";
  // Under systemd (Type=notify): ready now, and the watchdog fed while the
  // robot loop (or, without one, the io thread) beats.
  ServeNotifications systemd(loop.get(), [&server](std::function<void()> task) {
    server.Post(std::move(task));
  });
  systemd.Ready("serving " + server.url() + ", robot base " + config.base +
                ", camera " + config.camera);

  server.Run();
  systemd.Stopping();
  if (loop) loop->Stop();  // sends zero velocity last
  if (operations)
    operations->Shutdown();  // writes the run log of a repeat cut short
  LTNAV_LOG(kInfo, "serve") << "stopped";
  return 0;
}

}  // namespace ltnav::server
