#include "drivers/camera_spec.h"

namespace ltnav::drivers {

engine::Result<CameraSpec> ParseCameraSpec(const std::string& text) {
  CameraSpec spec;
  if (text == "sim") return spec;
  if (text == "render") {
    spec.kind = CameraSpec::Kind::kRender;
    return spec;
  }
  if (text == "none") {
    spec.kind = CameraSpec::Kind::kNone;
    return spec;
  }
  for (const auto& [prefix, kind] :
       {std::pair{"replay:", CameraSpec::Kind::kReplay},
        std::pair{"capture:", CameraSpec::Kind::kCapture}}) {
    const std::string p = prefix;
    if (text.rfind(p, 0) == 0 && text.size() > p.size()) {
      spec.kind = kind;
      spec.input = text.substr(p.size());
      return spec;
    }
  }
  return engine::InvalidArgument(
      "camera must be sim, render, none, replay:PATH or capture:DEVICE, got '" +
          text + "'",
      "/camera");
}

}  // namespace ltnav::drivers
