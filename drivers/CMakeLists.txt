# ltnav_drivers: camera sources, robot bases, the simulator. Sees the engine,
# never db/ or server/.
ltnav_library(NAME drivers
  SRCS
    base_factory.cc
    base_spec.cc
    camera_spec.cc
    clock.cc
    opencv_camera/image_pair_estimate.cc
    opencv_camera/image_source.cc
    opencv_camera/jpeg.cc
    opencv_camera/panorama_snapshot.cc
    opencv_camera/rendered_camera.cc
    opencv_camera/route_plot.cc
    opencv_camera/sim_renderer.cc
    opencv_camera/vision_bench.cc
    opencv_camera/vision_camera.cc
    p2os/p2os_base.cc
    p2os/packet.cc
    p2os/sip.cc
    sim/change.cc
    sim/descriptor_model.cc
    sim/experiment.cc
    sim/omni_camera.cc
    sim/polygon.cc
    sim/pure_pursuit.cc
    sim/random.cc
    sim/recording.cc
    sim/robot.cc
    sim/sim_drivers.cc
    sim/simulator.cc
    sim/world.cc
    teach_odometry.cc
    udp/udp_base.cc
  PUBLIC_DEPS ltnav::engine
  PRIVATE_DEPS Boost::boost Threads::Threads nlohmann_json::nlohmann_json
    opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
  PCH <Eigen/Core> <vector> <string>)
