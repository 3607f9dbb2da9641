include(GoogleTest)

ltnav_test(NAME engine_test LABELS unit engine
  SRCS
    engine/common/angles_test.cc
    engine/common/observation_test.cc
    engine/common/result_test.cc
    engine/geometry/bearing_test.cc
    engine/geometry/panorama_test.cc
    engine/geometry/rotation_test.cc
    engine/vision/features_test.cc
    engine/vision/front_end_test.cc
    engine/vision/matcher_test.cc
    engine/vision/real_pipeline_test.cc
    engine/vision/ring_calibration_test.cc
    engine/vision/ring_estimator_test.cc
    engine/vision/unwarper_test.cc
    engine/zinf/zinf_estimator_test.cc
  DEPS ltnav::engine opencv_imgcodecs)

ltnav_test(NAME drivers_test LABELS unit drivers
  SRCS
    drivers/clock_test.cc
    drivers/opencv_camera/image_pair_estimate_test.cc
    drivers/opencv_camera/image_source_test.cc
    drivers/opencv_camera/vision_camera_test.cc
  DEPS ltnav::drivers opencv_imgcodecs opencv_imgproc opencv_videoio)

ltnav_test(NAME db_test LABELS unit db
  SRCS
    db/database_test.cc
  DEPS ltnav::db SQLiteCpp)

ltnav_test(NAME server_test LABELS unit server
  SRCS
    server/bench_zinf_test.cc
    server/serve_config_test.cc
    server/problem_test.cc
    server/router_test.cc
  DEPS ltnav::server nlohmann_json::nlohmann_json)
