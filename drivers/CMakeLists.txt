# ltnav_drivers: camera sources, robot bases, the simulator. Sees the engine,
# never db/ or server/.
ltnav_library(NAME drivers
  SRCS
    base_factory.cc
    base_spec.cc
    camera/image_source.cc
    camera/jpeg.cc
    camera/panorama_snapshot.cc
    camera/vision_camera.cc
    camera_spec.cc
    clock.cc
    p2os/p2os_base.cc
    p2os/packet.cc
    p2os/sip.cc
    plot/route_plot.cc
    render/rendered_camera.cc
    render/sim_renderer.cc
    sim/change.cc
    sim/descriptor_model.cc
    sim/experiment.cc
    sim/internal/world_fields.cc
    sim/omni_camera.cc
    sim/polygon.cc
    sim/people.cc
    sim/pure_pursuit.cc
    sim/random.cc
    sim/recording.cc
    sim/robot.cc
    sim/sim_drivers.cc
    sim/simulator.cc
    sim/world.cc
    teach_odometry.cc
    udp/udp_base.cc
    vision_tools/image_pair_estimate.cc
    vision_tools/vision_bench.cc
  PUBLIC_DEPS ltnav::engine
  PRIVATE_DEPS Boost::boost Threads::Threads nlohmann_json::nlohmann_json
    opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
  PCH <Eigen/Core> <vector> <string>)
