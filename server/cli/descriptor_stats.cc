#include "server/cli/descriptor_stats.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "drivers/render/rendered_camera.h"
#include "drivers/render/sim_renderer.h"
#include "drivers/sim/descriptor_model.h"
#include "drivers/sim/omni_camera.h"
#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "engine/common/angles.h"
#include "engine/common/time.h"
#include "engine/geometry/bearing.h"
#include "engine/vision/front_end.h"
#include "engine/vision/matcher.h"
#include "engine/vision/ring_estimator.h"
#include "server/cli/flags.h"
#include "server/serve_command.h"

namespace ltnav::server {
namespace {

namespace fs = std::filesystem;
namespace sim = drivers::sim;

// A copy's feature is the original's when their bearings agree this well
// (after the copy's azimuth shift): a few panorama pixels.
constexpr double kSameBearingRad = engine::DegToRad(1.5);
constexpr int kMaxImagesPerSet = 6;
constexpr uint64_t kSimSeed = 1;
// 1 s of driving between the simulated frames compared.
constexpr int kSimFrameGap = 5;

// The matcher after its ratio test and mutual check, with no distance
// threshold: the distances a threshold would then cut.
engine::MatchOptions RatioOnly() {
  engine::MatchOptions m;
  m.max_distance_bits = 512;
  return m;
}

struct Distances {
  std::vector<int> true_bits;
  std::vector<int> false_bits;
  std::map<std::string, std::vector<int>> true_by_copy;
};

struct Features {
  std::vector<engine::LandmarkObservation> landmarks;
};

// The vision front-end on a ring image with `calibration`.
engine::Result<Features> Describe(const cv::Mat& grey,
                                  const engine::RingCalibration& calibration) {
  engine::FrontEndOptions options;
  options.ring = calibration;
  engine::Result<engine::VisionFrontEnd> front =
      engine::VisionFrontEnd::Create(options);
  if (!front) return front.error();
  engine::Result<engine::Observation> o = front->Process(grey, {});
  if (!o) return o.error();
  return Features{std::move(o->landmarks)};
}

struct Copy {
  std::string name;
  cv::Mat image;
  engine::RingCalibration calibration;
  bool azimuth_shifts = false;  // rotated: the shift is measured
};

// Rotated, rescaled, blurred and re-exposed copies of `grey`.
std::vector<Copy> MakeCopies(const cv::Mat& grey,
                             const engine::RingCalibration& c) {
  std::vector<Copy> copies;
  {
    const cv::Mat r =
        cv::getRotationMatrix2D(cv::Point2f(static_cast<float>(c.centre_x_px),
                                            static_cast<float>(c.centre_y_px)),
                                7.0, 1.0);
    cv::Mat out;
    cv::warpAffine(grey, out, r, grey.size(), cv::INTER_LINEAR);
    copies.push_back({"rotated 7°", out, c, true});
  }
  {
    const double s = 0.8;
    cv::Mat out;
    cv::resize(grey, out, cv::Size(), s, s, cv::INTER_AREA);
    engine::RingCalibration k = c;
    k.image_width_px = out.cols;
    k.image_height_px = out.rows;
    k.centre_x_px *= s;
    k.centre_y_px *= s;
    k.inner_radius_px *= s;
    k.outer_radius_px *= s;
    for (size_t i = 1; i < k.ocam_polynomial.size(); ++i)
      k.ocam_polynomial[i] /= std::pow(s, static_cast<double>(i));
    copies.push_back({"rescaled 0.8", out, k, false});
  }
  {
    cv::Mat out;
    cv::GaussianBlur(grey, out, cv::Size(0, 0), 1.2);
    copies.push_back({"blurred 1.2 px", out, c, false});
  }
  {
    cv::Mat lut(1, 256, CV_8U);
    for (int i = 0; i < 256; ++i) {
      lut.at<uint8_t>(i) = cv::saturate_cast<uint8_t>(
          255.0 * 0.75 * std::pow(i / 255.0, 1.3) + 10.0);
    }
    cv::Mat out;
    cv::LUT(grey, lut, out);
    copies.push_back({"re-exposed", out, c, false});
  }
  return copies;
}

double AzimuthDifference(const engine::Bearing& a, const engine::Bearing& b) {
  return engine::WrapToPi(engine::AzElFromBearing(b).azimuth_rad -
                          engine::AzElFromBearing(a).azimuth_rad);
}

// Original against one copy: a match is true when the bearings agree
// after the copy's azimuth shift (the median of the close matches').
void MatchCopy(const Features& original, const Features& copy,
               bool azimuth_shifts, const std::string& name, Distances& out) {
  const std::vector<engine::DescriptorMatch> matches =
      engine::MatchLandmarks(original.landmarks, copy.landmarks, RatioOnly());
  double shift = 0.0;
  if (azimuth_shifts) {
    std::vector<double> close;
    for (const engine::DescriptorMatch& m : matches) {
      if (m.distance_bits < 60) {
        close.push_back(AzimuthDifference(
            original.landmarks[static_cast<size_t>(m.reference_index)]
                .bearing_in_body,
            copy.landmarks[static_cast<size_t>(m.current_index)]
                .bearing_in_body));
      }
    }
    if (!close.empty()) {
      std::nth_element(close.begin(), close.begin() + close.size() / 2,
                       close.end());
      shift = close[close.size() / 2];
    }
  }
  for (const engine::DescriptorMatch& m : matches) {
    const engine::Bearing& a =
        original.landmarks[static_cast<size_t>(m.reference_index)]
            .bearing_in_body;
    const engine::Bearing& b =
        copy.landmarks[static_cast<size_t>(m.current_index)].bearing_in_body;
    const double daz = engine::WrapToPi(AzimuthDifference(a, b) - shift);
    const double del = engine::AzElFromBearing(b).elevation_rad -
                       engine::AzElFromBearing(a).elevation_rad;
    if (std::abs(daz) < kSameBearingRad && std::abs(del) < kSameBearingRad) {
      out.true_bits.push_back(m.distance_bits);
      out.true_by_copy[name].push_back(m.distance_bits);
    }
  }
}

// The rendered camera driving a route: ring images of the simulated world
// through the engine's vision front-end, so the view really changes between
// frames. Its features carry no labels; the truth is geometry. A feature
// belongs to the world landmark whose drawn patch contains its bearing (the
// nearest such patch: nearer patches are painted over farther ones), and
// its point in the world is on its ray at that landmark's range. A match
// between two frames is true when both features belong to one landmark and
// the first one's point, seen from the second pose, lies within
// kSameBearingRad of the second one's bearing; false when that bearing
// check fails. Matches with a feature on no patch (wall and obstacle edges,
// whose depth the truth does not know) and matches that pass the bearing
// check between two different landmarks' patches (neighbours) are counted
// as unlabelled and left out.
struct RenderedFrame {
  std::vector<engine::LandmarkObservation> landmarks;
  drivers::PlanarPose pose;
  Eigen::Vector3d camera_m;
  std::vector<int32_t> landmark;  // per feature, -1: on no patch
  std::vector<double> range_m;    // per feature: its landmark's range
};

Eigen::Vector3d BodyToWorld(const drivers::PlanarPose& p,
                            const Eigen::Vector3d& b) {
  const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
  return {c * b.x() - s * b.y(), s * b.x() + c * b.y(), b.z()};
}

Eigen::Vector3d WorldToBody(const drivers::PlanarPose& p,
                            const Eigen::Vector3d& w) {
  const double c = std::cos(p.yaw_rad), s = std::sin(p.yaw_rad);
  return {c * w.x() + s * w.y(), -s * w.x() + c * w.y(), w.z()};
}

// Labels each feature of `frame` with the landmark patch it lies on.
void LabelFeatures(const sim::World& world, const sim::OmniCameraModel& model,
                   const drivers::SimRendererOptions& render, double t_s,
                   RenderedFrame& frame) {
  struct Patch {
    int32_t id;
    double azimuth_rad, elevation_rad, half_rad, range_m;
  };
  const double res = render.panorama.resolution_rad;
  std::vector<Patch> patches;
  for (int32_t id = 0; id < static_cast<int32_t>(world.landmarks.size());
       ++id) {
    const Eigen::Vector3d position = model.LandmarkPosition(id, t_s);
    const sim::WorldLandmark& l = world.landmarks[static_cast<size_t>(id)];
    if (!model.Visible(l, position, frame.camera_m)) continue;
    const Eigen::Vector3d d = position - frame.camera_m;
    const double range = d.norm();
    const double side_px =
        std::clamp(render.patch_scale * l.size_m / range / res,
                   render.min_patch_px, render.max_patch_px);
    const engine::AzEl ae = engine::AzElFromBearing(WorldToBody(frame.pose, d));
    // Half the side, and a pixel for the optical blur and the corner
    // detector's reach beyond the patch's edge.
    patches.push_back({id, ae.azimuth_rad, ae.elevation_rad,
                       (0.5 * side_px + 1.0) * res, range});
  }
  frame.landmark.assign(frame.landmarks.size(), -1);
  frame.range_m.assign(frame.landmarks.size(), 0.0);
  for (size_t i = 0; i < frame.landmarks.size(); ++i) {
    const engine::AzEl f =
        engine::AzElFromBearing(frame.landmarks[i].bearing_in_body);
    double nearest = std::numeric_limits<double>::infinity();
    for (const Patch& p : patches) {
      if (p.range_m >= nearest) continue;
      const double daz = engine::WrapToPi(f.azimuth_rad - p.azimuth_rad) *
                         std::cos(p.elevation_rad);
      if (std::abs(daz) > p.half_rad ||
          std::abs(f.elevation_rad - p.elevation_rad) > p.half_rad)
        continue;
      nearest = p.range_m;
      frame.landmark[i] = p.id;
      frame.range_m[i] = p.range_m;
    }
  }
}

void MatchRendered(const RenderedFrame& a, const RenderedFrame& b,
                   RenderedMatchDistances& out) {
  for (const engine::DescriptorMatch& m :
       engine::MatchLandmarks(a.landmarks, b.landmarks, RatioOnly())) {
    const size_t i = static_cast<size_t>(m.reference_index);
    const size_t j = static_cast<size_t>(m.current_index);
    if (a.landmark[i] < 0 || b.landmark[j] < 0) {
      ++out.unlabelled;
      continue;
    }
    const Eigen::Vector3d point =
        a.camera_m +
        a.range_m[i] * BodyToWorld(a.pose, a.landmarks[i].bearing_in_body);
    const Eigen::Vector3d predicted = WorldToBody(b.pose, point - b.camera_m);
    const bool agrees =
        engine::AngleBetween(predicted, b.landmarks[j].bearing_in_body) <
        kSameBearingRad;
    if (agrees && a.landmark[i] == b.landmark[j]) {
      out.true_bits.push_back(m.distance_bits);
    } else if (agrees) {
      ++out.unlabelled;  // next to each other: the truth cannot tell
    } else {
      out.false_bits.push_back(m.distance_bits);
    }
  }
  ++out.frame_pairs;
}

}  // namespace

engine::Result<std::vector<RenderedMatchDistances>> MeasureRenderedMatches(
    const sim::World& world, uint64_t seed, const std::vector<int>& gaps,
    int max_frames) {
  for (int gap : gaps) {
    if (gap < 1) return engine::InvalidArgument("gaps must be >= 1", "/gaps");
  }
  engine::Result<const sim::TeachPath*> path = world.FindTeachPath("");
  if (!path) return path.error();
  const sim::SimulatorOptions options;
  sim::Simulator simulator(world, options, seed);
  engine::Result<std::unique_ptr<drivers::RenderedCamera>> camera =
      drivers::RenderedCamera::Create(simulator,
                                      drivers::RenderedCameraOptions{});
  if (!camera) return camera.error();
  sim::SimBase base(simulator);
  sim::PurePursuitOperator op(**path, sim::PurePursuitOptions{});
  const sim::OmniCameraModel model(options.camera, simulator.world());
  // The renderer's defaults, which RenderedCamera draws with.
  const drivers::SimRendererOptions render;
  std::vector<RenderedFrame> frames;
  const engine::Duration limit = engine::FromSeconds(600.0);
  while (!op.done() && simulator.now().time_since_epoch() < limit &&
         (max_frames <= 0 || static_cast<int>(frames.size()) < max_frames)) {
    engine::Result<engine::Observation> o =
        (*camera)->Next(std::chrono::seconds(1));
    if (!o) return o.error();
    const sim::FrameTruth& truth = (*camera)->last_truth();
    RenderedFrame f;
    f.landmarks = std::move(o->landmarks);
    f.pose = truth.world_from_body;
    f.camera_m = model.CameraPosition(f.pose);
    LabelFeatures(simulator.world(), model, render,
                  engine::ToSeconds(truth.stamp.time_since_epoch()), f);
    frames.push_back(std::move(f));
    if (engine::Status s =
            base.Send(op.Command(simulator.robot().world_from_body()));
        !s) {
      return s.error();
    }
  }
  std::vector<RenderedMatchDistances> out(gaps.size());
  for (size_t g = 0; g < gaps.size(); ++g) {
    const size_t gap = static_cast<size_t>(gaps[g]);
    for (size_t k = 0; k + gap < frames.size(); k += gap)
      MatchRendered(frames[k], frames[k + gap], out[g]);
    out[g].frames = static_cast<int>(frames.size());
    for (const RenderedFrame& f : frames) {
      out[g].features += static_cast<int>(f.landmarks.size());
      for (int32_t id : f.landmark) out[g].labelled_features += id >= 0;
    }
  }
  return out;
}

namespace {

bool IsImage(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return std::tolower(ch); });
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp";
}

// Image sets: the sub-folders of `dir` that hold images, and `dir` itself
// when it holds images directly.
std::map<std::string, std::vector<fs::path>> FindSets(const fs::path& dir) {
  std::map<std::string, std::vector<fs::path>> sets;
  std::error_code ec;
  for (const fs::directory_entry& e :
       fs::recursive_directory_iterator(dir, ec)) {
    if (e.is_regular_file() && IsImage(e.path()))
      sets[e.path().parent_path().string()].push_back(e.path());
  }
  for (auto& [name, files] : sets) std::sort(files.begin(), files.end());
  return sets;
}

std::string Row(const char* what, const std::vector<int>& bits) {
  char line[160];
  std::snprintf(line, sizeof(line), "%-34s %7zu  %5d  %5d  %5d\n", what,
                bits.size(), sim::Percentile(bits, 0.1),
                sim::Percentile(bits, 0.5), sim::Percentile(bits, 0.9));
  return line;
}

nlohmann::ordered_json Json(const std::vector<int>& bits) {
  return {{"count", bits.size()},
          {"p10", sim::Percentile(bits, 0.1)},
          {"p50", sim::Percentile(bits, 0.5)},
          {"p90", sim::Percentile(bits, 0.9)}};
}

}  // namespace

std::string DescriptorStatsUsage() {
  return "usage: ltnav bench descriptors --input DIR [--sim WORLD] "
         "[--uniform] [--render] [--json]\n\n"
         "Hamming distances of true and false BRISK matches after the "
         "matcher's ratio\n"
         "test (0.8, mutual, no distance threshold): on the ring images "
         "under DIR\n"
         "(each sub-folder is one set; true: each image against rotated, "
         "rescaled,\n"
         "blurred and re-exposed copies of itself; false: against the first "
         "image of\n"
         "every other set) and on the simulator's feature model driving "
         "WORLD's route\n"
         "(frames 1 s apart; default indoor-lab); with --render also on the "
         "rendered\n"
         "camera driving that route (ring images through the vision "
         "front-end; frames\n"
         "0.2 s and 1 s apart; the truth from the world's geometry). Prints "
         "the\n"
         "10/50/90 % points.\n\n"
         "  --input DIR     folder of ring images (sub-folders: sets)\n"
         "  --sim WORLD     the simulated world (default indoor-lab)\n"
         "  --uniform       the simulator without its calibrated descriptor "
         "model\n"
         "  --render        also the rendered camera driving WORLD's route "
         "(slower)\n"
         "  --json          the numbers as one JSON object, alone on stdout\n"
         "                  (the table on stderr)\n";
}

int RunDescriptorStats(const std::vector<std::string>& args) {
  std::string input;
  std::string world_name = "indoor-lab";
  bool json = false;
  bool uniform = false;
  bool render = false;
  Flags flags("ltnav bench descriptors", DescriptorStatsUsage());
  flags.Text("--input", input).Required();
  flags.Text("--sim", world_name);
  flags.Switch("--uniform", uniform);
  flags.Switch("--render", render);
  flags.Switch("--json", json);
  if (const std::optional<int> code = flags.Parse(args)) return *code;
  std::error_code ec;
  if (!fs::is_directory(input, ec)) {
    return flags.Fail("--input: " + input + " is not a folder");
  }
  // With --json, stdout holds the JSON object only.
  std::ostream& report = json ? std::cerr : std::cout;

  // Real images.
  const auto sets = FindSets(input);
  std::map<std::string, std::vector<Features>> described;
  Distances real;
  int images = 0;
  for (const auto& [set, files] : sets) {
    for (size_t i = 0; i < files.size() && i < kMaxImagesPerSet; ++i) {
      const cv::Mat grey = cv::imread(files[i].string(), cv::IMREAD_GRAYSCALE);
      if (grey.empty()) {
        std::cerr << files[i].string() << ": unreadable, skipped\n";
        continue;
      }
      engine::Result<engine::RingCalibration> ring =
          engine::EstimateRingCalibration(grey);
      if (!ring) {
        std::cerr << files[i].string() << ": no ring (" << ring.error().message
                  << "), skipped\n";
        continue;
      }
      engine::Result<Features> original = Describe(grey, *ring);
      if (!original) {
        std::cerr << files[i].string() << ": " << original.error().message
                  << ", skipped\n";
        continue;
      }
      for (const Copy& c : MakeCopies(grey, *ring)) {
        engine::Result<Features> copy = Describe(c.image, c.calibration);
        if (!copy) continue;
        MatchCopy(*original, *copy, c.azimuth_shifts, c.name, real);
      }
      described[set].push_back(std::move(original).value());
      ++images;
    }
  }
  if (images == 0) {
    std::cerr << "ltnav bench descriptors: no usable ring image under " << input
              << "\n";
    return 1;
  }
  for (const auto& [set, features] : described) {
    for (const auto& [other, other_features] : described) {
      if (other == set) continue;
      for (const Features& f : features) {
        for (const engine::DescriptorMatch& m : engine::MatchLandmarks(
                 f.landmarks, other_features.front().landmarks, RatioOnly()))
          real.false_bits.push_back(m.distance_bits);
      }
    }
  }

  // The simulator's feature model.
  engine::Result<std::string> file =
      sim::FindWorldFile(world_name, WorldSearchDirs());
  if (!file) {
    std::cerr << "ltnav bench descriptors: --sim: " << file.error().message
              << "\n";
    return 2;
  }
  engine::Result<sim::World> world = sim::LoadWorldFile(*file);
  if (!world) {
    std::cerr << "ltnav bench descriptors: --sim: " << world.error().message
              << "\n";
    return 2;
  }
  const sim::DescriptorModel model =
      uniform ? sim::DescriptorModel{} : sim::CalibratedDescriptorModel();
  sim::SimulatorOptions options;
  options.camera = sim::WithDescriptorModel(options.camera, model);
  engine::Result<sim::MatchDistances> simulated = sim::MeasureSimMatches(
      sim::WithDescriptorFamilies(*world, model.families), options, kSimSeed,
      kSimFrameGap, RatioOnly());
  if (!simulated) {
    std::cerr << "ltnav bench descriptors: --sim: " << simulated.error().message
              << "\n";
    return 1;
  }

  // The rendered camera, consecutive frames and 1 s apart.
  const std::vector<int> render_gaps = {1, kSimFrameGap};
  std::vector<RenderedMatchDistances> rendered;
  if (render) {
    engine::Result<std::vector<RenderedMatchDistances>> r =
        MeasureRenderedMatches(*world, kSimSeed, render_gaps);
    if (!r) {
      std::cerr << "ltnav bench descriptors: --render: " << r.error().message
                << "\n";
      return 1;
    }
    rendered = std::move(r).value();
  }

  report << "Hamming distance [bits] of matches after the ratio test: "
         << images << " real images in " << described.size()
         << " sets; simulator " << world->name << " ("
         << (uniform ? "uniform" : "calibrated") << " descriptors), "
         << simulated->frame_pairs << " frame pairs 1 s apart\n";
  report << "matches                              count    10 %   50 %   "
            "90 %\n";
  report << Row("real, true (copies)", real.true_bits);
  for (const auto& [name, bits] : real.true_by_copy)
    report << Row(("  " + name).c_str(), bits);
  report << Row("real, false (other sets)", real.false_bits);
  report << Row("simulated, true", simulated->true_bits);
  report << Row("simulated, false (all)", simulated->false_bits);
  report << Row("simulated, false (own looks)", simulated->false_distinct_bits);
  for (size_t g = 0; g < rendered.size(); ++g) {
    const RenderedMatchDistances& r = rendered[g];
    const std::string apart = render_gaps[g] == 1 ? "0.2 s" : "1 s";
    report << Row(("rendered, true (" + apart + ")").c_str(), r.true_bits);
    report << Row(("rendered, false (" + apart + ")").c_str(), r.false_bits);
    report << "  " << apart << ": " << r.frame_pairs << " frame pairs, "
           << r.unlabelled << " matches unlabelled (left out); "
           << r.labelled_features << " of " << r.features
           << " features on a landmark's patch in " << r.frames << " frames\n";
  }
  if (json) {
    nlohmann::ordered_json by_copy = nlohmann::ordered_json::object();
    for (const auto& [name, bits] : real.true_by_copy)
      by_copy[name] = Json(bits);
    nlohmann::ordered_json out = {
        {"images", images},
        {"sets", described.size()},
        {"real_true", Json(real.true_bits)},
        {"real_true_by_copy", by_copy},
        {"real_false", Json(real.false_bits)},
        {"world", world->name},
        {"descriptors", uniform ? "uniform" : "calibrated"},
        {"sim_true", Json(simulated->true_bits)},
        {"sim_false", Json(simulated->false_bits)},
        {"sim_false_own_looks", Json(simulated->false_distinct_bits)},
    };
    for (size_t g = 0; g < rendered.size(); ++g) {
      const RenderedMatchDistances& r = rendered[g];
      const std::string key =
          render_gaps[g] == 1 ? "render_consecutive" : "render_1s";
      out[key] = {{"true", Json(r.true_bits)},
                  {"false", Json(r.false_bits)},
                  {"unlabelled", r.unlabelled},
                  {"frame_pairs", r.frame_pairs},
                  {"frames", r.frames},
                  {"features", r.features},
                  {"labelled_features", r.labelled_features}};
    }
    std::cout << out.dump() << "\n";
  }
  return 0;
}

}  // namespace ltnav::server
