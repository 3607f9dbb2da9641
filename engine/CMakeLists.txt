# ltnav_engine: geometry, Z∞, LT-map, teach/repeat, vision. No I/O, no
# clocks, no threads; depends on the standard library, Eigen and OpenCV only.
ltnav_library(NAME engine
  SRCS
    common/angles.cc
    common/check.cc
    common/observation.cc
    common/result.cc
    common/validate.cc
    geometry/bearing.cc
    geometry/panorama.cc
    geometry/rotation.cc
    ltmap/lt_map.cc
    ltmap/lt_map_gaps.cc
    ltmap/lt_map_prune.cc
    ltmap/lt_map_value.cc
    ltmap/lt_map_snapshot.cc
    ltmap/similarity.cc
    ltmap/synthetic_route.cc
    teach_repeat/repeater.cc
    teach_repeat/repeater_arrival.cc
    teach_repeat/repeater_estimate.cc
    teach_repeat/repeater_motion.cc
    teach_repeat/route_frame.cc
    teach_repeat/route_window.cc
    teach_repeat/teacher.cc
    teach_repeat/viewframe_trigger.cc
    vision/features.cc
    vision/front_end.cc
    vision/internal/rim_circle.cc
    vision/internal/texture_rim.cc
    vision/matcher.cc
    vision/ring_calibration.cc
    vision/ring_estimator.cc
    vision/unwarper.cc
    zinf/zinf_estimator.cc
    zinf/zinf_refinement.cc
    zinf/zinf_rotation.cc
    zinf/zinf_translation.cc
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_features2d
  PCH <Eigen/Core> <Eigen/Geometry> <vector> <string>)
