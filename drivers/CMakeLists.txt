# ltnav_drivers: camera sources, robot bases, the simulator. Sees the engine,
# never db/ or server/.
ltnav_library(NAME drivers
  SRCS
    clock.cc
    opencv_camera/image_pair_estimate.cc
    opencv_camera/image_source.cc
    opencv_camera/vision_bench.cc
    opencv_camera/vision_camera.cc
  PUBLIC_DEPS ltnav::engine
  PRIVATE_DEPS Threads::Threads opencv_core opencv_imgproc opencv_imgcodecs
    opencv_videoio)
