include(GoogleTest)

# The checkout's path, for tests that read its files (worlds, schemas, test
# data). Only source_dir.cc sees it, so the other test files compile the same
# in every checkout and hit a shared compiler cache.
add_library(ltnav_test_source_dir STATIC support/source_dir.cc)
target_include_directories(ltnav_test_source_dir PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(ltnav_test_source_dir PRIVATE
  LTNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

ltnav_test(NAME engine_test LABELS unit engine
  SRCS
    engine/common/angles_test.cc
    engine/common/observation_test.cc
    engine/common/result_test.cc
    engine/common/validate_test.cc
    engine/geometry/bearing_test.cc
    engine/geometry/panorama_test.cc
    engine/geometry/rotation_test.cc
    engine/ltmap/lt_map_fidelity_test.cc
    engine/ltmap/lt_map_gaps_test.cc
    engine/ltmap/lt_map_prune_test.cc
    engine/ltmap/lt_map_snapshot_test.cc
    engine/ltmap/lt_map_test.cc
    engine/ltmap/lt_map_value_test.cc
    engine/ltmap/similarity_test.cc
    engine/teach_repeat/repeater_test.cc
    engine/teach_repeat/route_frame_test.cc
    engine/teach_repeat/route_window_test.cc
    engine/teach_repeat/teacher_test.cc
    engine/teach_repeat/teacher_value_budget_test.cc
    engine/teach_repeat/viewframe_trigger_test.cc
    engine/vision/features_test.cc
    engine/vision/front_end_test.cc
    engine/vision/matcher_test.cc
    engine/vision/real_pipeline_test.cc
    engine/vision/ring_calibration_test.cc
    engine/vision/ring_estimator_test.cc
    engine/vision/unwarper_test.cc
    engine/zinf/zinf_estimator_test.cc
  DEPS ltnav::engine opencv_imgcodecs)

# The vision front-end on the shared images at up to 4x their size (slow:
# images up to 5120 x 4096; not in `unit`, which also runs under ASan).
ltnav_test(NAME vision_any_size_test LABELS vision
  SRCS engine/vision/any_size_test.cc
  DEPS ltnav::engine opencv_imgcodecs)

# The ring estimator on every shared image set and on shifted, cropped and
# scaled copies, against tests/data/rims (slow: some 300 estimates).
ltnav_test(NAME vision_rims_test LABELS vision
  SRCS engine/vision/ring_rims_test.cc
  DEPS ltnav::engine opencv_imgcodecs)

ltnav_test(NAME drivers_test LABELS unit drivers
  SRCS
    drivers/base_spec_test.cc
    drivers/clock_test.cc
    drivers/command_deadman_test.cc
    drivers/p2os/arcos_peer.cc
    drivers/p2os/p2os_base_test.cc
    drivers/p2os/packet_test.cc
    drivers/p2os/sip_test.cc
    drivers/sim/change_test.cc
    drivers/sim/experiment_test.cc
    drivers/sim/omni_camera_test.cc
    drivers/sim/people_test.cc
    drivers/sim/recording_test.cc
    drivers/sim/robot_contact_test.cc
    drivers/sim/robot_test.cc
    drivers/sim/shipped_worlds_test.cc
    drivers/sim/simulator_test.cc
    drivers/sim/world_geometry_test.cc
    drivers/sim/world_test.cc
    drivers/teach_odometry_test.cc
    drivers/udp/udp_base_test.cc
    drivers/camera/image_source_test.cc
    drivers/camera/vision_camera_test.cc
    drivers/plot/route_plot_test.cc
    drivers/render/sim_renderer_test.cc
    drivers/vision_tools/image_pair_estimate_test.cc
  DEPS ltnav::drivers util opencv_imgcodecs opencv_imgproc opencv_videoio)

ltnav_test(NAME db_test LABELS unit db
  SRCS
    db/crash_harness.cc
    db/database_test.cc
    db/route_crash_test.cc
    db/route_failures_test.cc
    db/route_file_test.cc
    db/route_graph_test.cc
    db/route_library_test.cc
    db/route_paging_test.cc
    db/route_versions_test.cc
    db/power_loss_test.cc
    db/teach_checkpoint_test.cc
  DEPS ltnav::db SQLiteCpp sqlite3)

ltnav_test(NAME server_test LABELS unit server
  SRCS
    server/auth_test.cc
    server/check_stop_test.cc
    server/child_process_test.cc
    server/camera_handlers_test.cc
    server/bench_zinf_test.cc
    server/foxglove_protocol_test.cc
    server/log_test.cc
    server/metrics_test.cc
    server/parser_fuzz_test.cc
    server/descriptor_stats_test.cc
    server/experiment_command_test.cc
    server/flags_test.cc
    server/serve_config_test.cc
    server/problem_test.cc
    server/request_fields_test.cc
    server/request_guard_test.cc
    server/route_table_test.cc
    server/router_test.cc
    server/runtime/bounded_queue_test.cc
    server/runtime/operations_test.cc
    server/runtime/robot_loop_test.cc
    server/runtime/telemetry_hub_test.cc
    server/sim_command_test.cc
    server/systemd_notify_test.cc
  DEPS ltnav::server nlohmann_json::nlohmann_json
  PCH <nlohmann/json.hpp>)

# Real processes and sockets: the built ltnav binary on loopback port 0.
# The HTTP/WebSocket client and the child process are the product's
# (server/client/, shared with `ltnav bench server`).
add_library(ltnav_test_support STATIC
  support/json_schema.cc support/process.cc)
add_library(ltnav::test_support ALIAS ltnav_test_support)
target_link_libraries(ltnav_test_support
  PUBLIC ltnav::engine ltnav::server nlohmann_json::nlohmann_json)
target_compile_definitions(ltnav_test_support PRIVATE
  LTNAV_BINARY="$<TARGET_FILE:ltnav>")
target_link_libraries(ltnav_test_support PUBLIC ltnav_test_source_dir)
add_dependencies(ltnav_test_support ltnav)

ltnav_test(NAME api_test LABELS api
  SRCS
    api/serve_smoke_test.cc
    api/contract_api_test.cc
    api/browser_guard_api_test.cc
    api/json_schema_test.cc
    api/platform_api_test.cc
    api/ops_api_test.cc
    api/robot_api_test.cc
    api/camera_api_test.cc
    api/library_api_test.cc
    api/data_api_test.cc
    api/systemd_service_test.cc
  DEPS ltnav::test_support ltnav::server ltnav::drivers nlohmann_json::nlohmann_json
    opencv_imgcodecs
  PCH <nlohmann/json.hpp>)

# The command line: the real ltnav binary, every subcommand's flags, exit
# codes, --help and --json (seconds; not `unit`, which also runs under ASan).
ltnav_test(NAME cli_test LABELS cli
  SRCS cli/cli_test.cc
  DEPS ltnav::test_support ltnav::drivers nlohmann_json::nlohmann_json
    opencv_imgcodecs opencv_imgproc)

# The Foxglove client library (npm @foxglove/ws-protocol) against the server.
add_test(NAME api.foxglove_client
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/api/foxglove_test/foxglove_client_test.sh
          $<TARGET_FILE:ltnav> ${CMAKE_CURRENT_BINARY_DIR}/foxglove_client)
set_tests_properties(api.foxglove_client PROPERTIES LABELS api TIMEOUT 180
  SKIP_RETURN_CODE 77)

# The OpenAPI file linted by @redocly/cli (locked in tests/contract, installed
# by deploy/setup.sh) and every schema file compiled by ajv in strict mode.
add_test(NAME api.openapi_lint
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/contract/lint_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(api.openapi_lint PROPERTIES LABELS api TIMEOUT 120)

# The Python client (proto/python/ltnav_client.py), module and CLI, against the
# server with auth off and on: one ctest test per test class (each starts a
# server of its own), so each has the time limit to itself and ctest -j runs
# them side by side. Whole, the script took 134-227 s at load 15-20 on the
# 2-core machine, against this limit.
foreach(class PlannerTest CliTest AuthTest)
  add_test(NAME api.python_client.${class}
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/ltnav_client_test.py
            $<TARGET_FILE:ltnav> ${class})
  set_tests_properties(api.python_client.${class} PROPERTIES LABELS api
    TIMEOUT 240 COST 25)
endforeach()

# libFuzzer targets for the request and Foxglove parsers (clang only).
option(LTNAV_FUZZ "build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(LTNAV_FUZZ)
  add_subdirectory(fuzz)
endif()

# Dependency direction (cmake/README.md): forbidden #includes fail the build's tests.
add_test(NAME lint.layering
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lint/check_layering_test.sh
          ${PROJECT_SOURCE_DIR}/cmake/check_layering.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(lint.layering PROPERTIES LABELS lint)

# Formatting (.clang-format): every C++ file of the tree as clang-format
# writes it; the check must also catch a misformatted file.
add_test(NAME lint.format
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lint/check_format_test.sh
          ${PROJECT_SOURCE_DIR}/cmake/check_format.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(lint.format PROPERTIES LABELS lint TIMEOUT 300)

# Clang's thread-safety analysis over the lock annotations
# (engine/common/thread_annotations.h); GCC stays the build's compiler. About
# a minute of CPU for the 17 annotated files; the timeout allows for a
# machine shared with other builds (10 minutes of wall time measured at a load
# average of 14 on 2 cores).
add_test(NAME lint.thread_safety
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lint/thread_safety_test.sh
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(lint.thread_safety PROPERTIES LABELS lint TIMEOUT 1500
  COST 44)

# The dashboard in a real browser (Debian's chromium, headless).
add_test(NAME web.first_page
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/web/first_page_test.sh $<TARGET_FILE:ltnav>)
set_tests_properties(web.first_page PROPERTIES LABELS web TIMEOUT 120)
# The dashboard end to end: teach, library, prune, repeat, e-stop (playwright-core);
# screenshots of every view in the build dir's web-artifacts/.
add_test(NAME web.dashboard
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/web/dashboard_test.sh $<TARGET_FILE:ltnav>
          ${PROJECT_BINARY_DIR}/web-artifacts)
set_tests_properties(web.dashboard PROPERTIES LABELS web TIMEOUT 300
  SKIP_RETURN_CODE 77 COST 40)

# The Debian package built by CPack, unpacked into a scratch root.
add_test(NAME deploy.package
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy/package_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(deploy.package PROPERTIES LABELS deploy TIMEOUT 300
  COST 10)
# The unit as systemd parses it (systemd-analyze verify; skipped without it).
add_test(NAME deploy.unit_verify
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/deploy/unit_verify_test.sh
          ${PROJECT_SOURCE_DIR}/deploy/ltnav.service $<TARGET_FILE:ltnav>)
set_tests_properties(deploy.unit_verify PROPERTIES LABELS deploy TIMEOUT 60
  SKIP_RETURN_CODE 77)

# Teach and repeat end to end in the simulator (engine + drivers).
ltnav_test(NAME experiment_test LABELS experiment
  SRCS
    experiment/legacy_map_test.cc
    experiment/realism_test.cc
    experiment/teach_repeat_rendered_test.cc
    experiment/teach_repeat_sim_test.cc
  DEPS ltnav::engine ltnav::drivers ltnav::db)

# The longest tests' COST, so that ctest starts them first on a machine
# without earlier run times (tests/ctest_cost.cmake). Last, after every
# binary's discovered tests.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/ctest_cost.cmake
  "set(ltnav_sanitize ${LTNAV_SANITIZE})\n"
  "include([==[${CMAKE_CURRENT_SOURCE_DIR}/ctest_cost.cmake]==])\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES
  ${CMAKE_CURRENT_BINARY_DIR}/ctest_cost.cmake)
