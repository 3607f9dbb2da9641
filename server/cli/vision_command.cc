#include "server/cli/vision_command.h"

#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "drivers/vision_tools/image_pair_estimate.h"
#include "engine/common/angles.h"
#include "engine/vision/ring_calibration.h"
#include "server/cli/flags.h"

namespace ltnav::server {

void AddCalibrationFlag(Flags& flags, std::string& calibration_json) {
  flags.Value("--calibration",
              [&calibration_json](const std::string& file) -> std::string {
                if (file == "auto") return "";
                std::ifstream in(file);
                if (!in) return "cannot read " + file;
                calibration_json.assign(std::istreambuf_iterator<char>(in), {});
                return "";
              });
}

std::string VisionUsage() {
  return "usage: ltnav vision estimate REFERENCE CURRENT\n"
         "                             [--calibration FILE|auto] [--panorama]\n"
         "                             [--json]\n"
         "       ltnav vision calibrate IMAGE [--out FILE] [--preview PNG]\n\n"
         "estimate: runs the vision front-end on two images, matches their\n"
         "landmarks and prints the Z-infinity estimate of the current view\n"
         "against the reference view.\n\n"
         "calibrate: estimates the ring calibration (mirror centre, outer and\n"
         "inner radius) from one ring image and prints it as JSON (the file\n"
         "format of --calibration and of serve's camera_calibration), or\n"
         "explains why it found none (exit 1). The elevation range is the\n"
         "default -30..56 deg: edit the file for another mirror.\n"
         "  --out FILE           write the calibration to FILE instead\n"
         "  --preview PNG        draw the rim circles on the image and the\n"
         "                       unwarped panorama below it, for a person to\n"
         "                       check\n\n"
         "  --calibration FILE   ring calibration JSON; auto (default):\n"
         "                       estimated from the reference image\n"
         "  --panorama           the images are panoramas already\n"
         "  --json               one JSON object: status, yaw_deg, rotation,\n"
         "                       homing, far_inliers, near_inliers, matches\n";
}

namespace {

// `args` after the subcommand word (estimate, calibrate).
std::vector<std::string> AfterWord(const std::vector<std::string>& args) {
  return std::vector<std::string>(args.begin() + 1, args.end());
}

int RunCalibrate(const std::vector<std::string>& args) {
  std::string out, preview;
  std::vector<std::string> images;
  Flags flags("ltnav vision calibrate", VisionUsage());
  flags.Text("--out", out);
  flags.Text("--preview", preview);
  flags.Positionals(images);
  if (const std::optional<int> code = flags.Parse(AfterWord(args)))
    return *code;
  if (images.size() != 1) return flags.Fail("needs one IMAGE");
  const std::string& image = images[0];
  const engine::Result<engine::RingCalibration> ring =
      drivers::CalibrateRingImage(image, preview);
  if (!ring) {
    std::cerr << "ltnav vision calibrate: " << image << ": "
              << ring.error().message << "\n";
    return 1;
  }
  const std::string text = engine::FormatRingCalibration(*ring);
  if (out.empty()) {
    std::cout << text << (text.ends_with('\n') ? "" : "\n");
    return 0;
  }
  std::ofstream file(out);
  file << text << (text.ends_with('\n') ? "" : "\n");
  if (!file.flush()) {
    std::cerr << "ltnav vision calibrate: cannot write " << out << "\n";
    return 1;
  }
  std::cerr << "ltnav vision calibrate: wrote " << out << "\n";
  return 0;
}

}  // namespace

int RunVision(const std::vector<std::string>& args) {
  if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    std::cout << VisionUsage();
    return 0;
  }
  if (!args.empty() && args[0] == "calibrate") return RunCalibrate(args);
  if (args.empty() || args[0] != "estimate") {
    std::cerr << "ltnav vision: "
              << (args.empty() ? "needs a subcommand"
                               : "unknown subcommand '" + args[0] + "'")
              << ", estimate or calibrate\n\n"
              << VisionUsage();
    return 2;
  }
  drivers::ImagePairOptions options;
  std::vector<std::string> paths;
  bool json = false;
  Flags flags("ltnav vision estimate", VisionUsage());
  flags.Switch("--json", json);
  flags.Switch("--panorama", options.panorama_input);
  AddCalibrationFlag(flags, options.calibration_json);
  flags.Positionals(paths);
  if (const std::optional<int> code = flags.Parse(AfterWord(args)))
    return *code;
  if (paths.size() != 2) return flags.Fail("needs REFERENCE and CURRENT");
  options.reference_path = paths[0];
  options.current_path = paths[1];
  const engine::Result<drivers::ImagePairEstimate> result =
      drivers::EstimateImagePair(options);
  if (!result) {
    std::cerr << "ltnav vision estimate: " << result.error().message << "\n";
    return 1;
  }
  const engine::ZinfEstimate& e = result->estimate;
  const Eigen::Matrix3d& r = e.reference_from_current;
  const double yaw_deg = engine::RadToDeg(std::atan2(r(1, 0), r(0, 0)));
  nlohmann::ordered_json rotation = nlohmann::ordered_json::array();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rotation.push_back(r(i, j));
  }
  nlohmann::ordered_json homing = nullptr;
  if (e.has_homing_direction()) {
    const Eigen::Vector3d& t = e.homing_direction_in_reference;
    homing = {t.x(), t.y(), t.z()};
  }
  const std::string status(engine::ZinfStatusName(e.status));
  if (json) {
    const nlohmann::ordered_json out = {
        {"status", status},
        {"yaw_deg", e.has_rotation() ? nlohmann::ordered_json(yaw_deg)
                                     : nlohmann::ordered_json(nullptr)},
        {"rotation", rotation},
        {"homing", homing},
        {"far_inliers", e.far_inliers.size()},
        {"near_inliers", e.near_inliers.size()},
        {"matches", result->matches},
    };
    std::cout << out.dump() << "\n";
    return 0;
  }
  std::cout << "status        " << status << "\n"
            << "landmarks     " << result->reference_landmarks << " / "
            << result->current_landmarks << ", matches " << result->matches
            << "\n"
            << "yaw           " << yaw_deg << " deg\n"
            << "far inliers   " << e.far_inliers.size() << "\n"
            << "near inliers  " << e.near_inliers.size() << "\n"
            << "homing        "
            << (e.has_homing_direction() ? homing.dump() : "none") << "\n";
  return 0;
}

}  // namespace ltnav::server
