#ltnav_server : the composition root.Beast only in http/*.cc.
ltnav_library(NAME server
  SRCS
    api/auth.cc
    api/camera_handlers.cc
    api/data_handlers.cc
    api/json_body.cc
    api/ops_handlers.cc
    api/library_common.cc
    api/library_handlers.cc
    api/metrics.cc
    api/problem.cc
    api/prune_handlers.cc
    api/request_fields.cc
    api/request_guard.cc
    api/robot_handlers.cc
    api/route_table.cc
    api/router.cc
    api/static_files.cc
    api/version_handlers.cc
    cli/bench_db.cc
    cli/bench_ltmap.cc
    cli/bench_server.cc
    cli/bench_vision.cc
    cli/bench_zinf.cc
    cli/cli.cc
    cli/descriptor_stats.cc
    cli/experiment_args.cc
    cli/experiment_command.cc
    cli/flags.cc
    cli/serve_config.cc
    cli/sim_command.cc
    cli/vision_command.cc
    client/child_process.cc
    client/http_client.cc
    client/websocket_client.cc
    http/foxglove_protocol.cc
    http/foxglove_session.cc
    http/http_server.cc
    http/websocket_session.cc
    check_stop.cc
    log.cc
    runtime/library_service.cc
    runtime/operation.cc
    runtime/operations.cc
    runtime/operations_events.cc
    runtime/operations_teach.cc
    runtime/robot_loop.cc
    runtime/robot_loop_telemetry.cc
    runtime/run_trace.cc
    runtime/telemetry_hub.cc
    serve_command.cc
    sim_rig.cc
    source_tree.cc
    systemd_notify.cc
  PUBLIC_DEPS ltnav::engine ltnav::drivers ltnav::db
  PRIVATE_DEPS Boost::boost CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads
    opencv_core opencv_imgproc opencv_imgcodecs
  PCH <nlohmann/json.hpp> <Eigen/Core> <vector> <string>)
# Only source_tree.cc knows the checkout's path, so every other file compiles
# the same in every checkout and hits a shared compiler cache.
set_source_files_properties(source_tree.cc PROPERTIES
  COMPILE_DEFINITIONS LTNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SKIP_PRECOMPILE_HEADERS ON)

add_executable(ltnav main.cc)
target_link_libraries(ltnav PRIVATE ltnav::server)
set_target_properties(ltnav PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
