#pragma once

// Which camera to read, as configuration names it: "sim" (the simulator's,
// with base "sim"), "render" (the simulator's world drawn as images and
// seen through the vision pipeline, drivers/render/rendered_camera.h;
// with base "sim" too), "none" (no camera: a hardware base holds still),
// "replay:PATH" (an image folder or video file at the camera rate) or
// "capture:DEVICE" (a V4L2 index such as 0, or a stream URL).

#include <string>

#include "engine/common/result.h"

namespace ltnav::drivers {

struct CameraSpec {
  enum class Kind { kSim, kNone, kReplay, kCapture, kRender };
  Kind kind = Kind::kSim;
  std::string input;  // kReplay: path; kCapture: device
};

// The error names the rule and the value, pointer "/camera".
engine::Result<CameraSpec> ParseCameraSpec(const std::string& text);

}  // namespace ltnav::drivers
