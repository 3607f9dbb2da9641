#include "server/cli/sim_command.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

#include "drivers/clock.h"
#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/recording.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/world.h"
#include "server/cli/flags.h"
#include "server/serve_command.h"

namespace ltnav::server {
namespace {

namespace fs = std::filesystem;
namespace sim = drivers::sim;

constexpr engine::Duration kFrameTimeout = std::chrono::seconds(1);
// Descriptor matching for the report: mutual nearest neighbours within this
// Hamming distance (a usual BRISK threshold on 512 bits).
constexpr int kMatchMaxBits = 80;

struct SimArgs {
  std::string world = "indoor-lab";
  uint64_t seed = 1;
  std::string path;  // teach path name, "" = the first
  std::string record;
  double max_duration_s = 600.0;
  double real_time_factor = 0.0;  // 0: as fast as possible
};

// Reads the flags into `out`: nullopt to run, else the exit code.
std::optional<int> ParseSimArgs(const std::vector<std::string>& args,
                                SimArgs& out) {
  Flags flags("ltnav sim", SimUsage());
  flags.Text("--world", out.world);
  flags.Text("--path", out.path);
  flags.Text("--record", out.record);
  flags.Integer("--seed", out.seed, 0, std::numeric_limits<int64_t>::max());
  flags.Number("--max-duration-s", out.max_duration_s, 0.0, 1e6,
               /*above=*/true);
  flags.Number("--real-time-factor", out.real_time_factor, 0.0, 1000.0);
  return flags.Parse(args);
}

// Mutual nearest neighbours by Hamming distance within kMatchMaxBits;
// counts those whose detections belong to the same world landmark.
struct MatchCount {
  int correct = 0;
  int wrong = 0;
};

MatchCount MatchFrames(const sim::RecordedFrame& a,
                       const sim::RecordedFrame& b) {
  const auto& la = a.observation.landmarks;
  const auto& lb = b.observation.landmarks;
  std::vector<int> best_b(la.size(), -1);
  std::vector<int> best_a(lb.size(), -1);
  std::vector<int> dist_a(lb.size(), kMatchMaxBits + 1);
  for (size_t i = 0; i < la.size(); ++i) {
    int best = kMatchMaxBits + 1;
    for (size_t j = 0; j < lb.size(); ++j) {
      const int d = engine::HammingDistance(la[i].descriptor, lb[j].descriptor);
      if (d < best) {
        best = d;
        best_b[i] = static_cast<int>(j);
      }
      if (d < dist_a[j]) {
        dist_a[j] = d;
        best_a[j] = static_cast<int>(i);
      }
    }
  }
  MatchCount count;
  for (size_t i = 0; i < la.size(); ++i) {
    const int j = best_b[i];
    if (j < 0 || best_a[static_cast<size_t>(j)] != static_cast<int>(i))
      continue;
    const int32_t id_a = a.truth.landmarks[i].landmark_id;
    const int32_t id_b = b.truth.landmarks[static_cast<size_t>(j)].landmark_id;
    (id_a >= 0 && id_a == id_b ? count.correct : count.wrong) += 1;
  }
  return count;
}

int TrackedLandmarks(const sim::FrameTruth& a, const sim::FrameTruth& b) {
  std::vector<int32_t> ids_a;
  std::vector<int32_t> ids_b;
  for (const sim::LandmarkTruth& t : a.landmarks) {
    if (t.landmark_id >= 0) ids_a.push_back(t.landmark_id);
  }
  for (const sim::LandmarkTruth& t : b.landmarks) {
    if (t.landmark_id >= 0) ids_b.push_back(t.landmark_id);
  }
  std::sort(ids_a.begin(), ids_a.end());
  std::sort(ids_b.begin(), ids_b.end());
  std::vector<int32_t> both;
  std::set_intersection(ids_a.begin(), ids_a.end(), ids_b.begin(), ids_b.end(),
                        std::back_inserter(both));
  return static_cast<int>(both.size());
}

std::string Summary(std::vector<int> values) {
  if (values.empty()) return "none";
  std::sort(values.begin(), values.end());
  std::ostringstream out;
  out << "median " << values[values.size() / 2] << ", min " << values.front()
      << ", max " << values.back();
  return out.str();
}

}  // namespace

std::string SimUsage() {
  return "usage: ltnav sim [--world NAME|FILE] [--seed N] [--path NAME] "
         "[--record FILE]\n"
         "                 [--max-duration-s S] [--real-time-factor X]\n\n"
         "Drives a teach path of a simulated world with the scripted operator "
         "(pure\n"
         "pursuit), prints landmark counts per frame and, with --record, "
         "writes the\n"
         "observation stream (format: drivers/sim/README.md).\n\n"
         "  --world NAME|FILE        shipped world name or JSON file (default "
         "indoor-lab)\n"
         "  --seed N                 run seed; same seed, same run (default "
         "1)\n"
         "  --path NAME              teach path (default: the world's first)\n"
         "  --record FILE            write the observation record here\n"
         "  --max-duration-s S       give up after S simulated seconds "
         "(default 600)\n"
         "  --real-time-factor X     pace to the wall clock, X x real time "
         "(default 0:\n"
         "                           as fast as possible)\n";
}

int RunSim(const std::vector<std::string>& args) {
  SimArgs a;
  if (const std::optional<int> code = ParseSimArgs(args, a)) return *code;
  engine::Result<std::string> file =
      sim::FindWorldFile(a.world, WorldSearchDirs());
  if (!file) {
    std::cerr << "ltnav sim: --world: " << file.error().message << "\n";
    return 2;
  }
  engine::Result<sim::World> world = sim::LoadWorldFile(*file);
  if (!world) {
    std::cerr << "ltnav sim: --world: " << world.error().message
              << (world.error().pointer.empty()
                      ? ""
                      : " (at " + world.error().pointer + ")")
              << "\n";
    return 2;
  }
  engine::Result<const sim::TeachPath*> path = world->FindTeachPath(a.path);
  if (!path) {
    std::cerr << "ltnav sim: --path: " << path.error().message << "\n";
    return 2;
  }

  const auto wall_start = std::chrono::steady_clock::now();
  sim::Simulator simulator(*world, sim::SimulatorOptions{}, a.seed);
  drivers::SteadyClock wall;
  std::optional<sim::Pacer> pacer;
  if (a.real_time_factor > 0.0) pacer.emplace(wall, a.real_time_factor);
  sim::SimCamera camera(simulator, pacer ? &*pacer : nullptr);
  sim::SimBase base(simulator);
  sim::PurePursuitOperator op(**path);
  std::optional<sim::RecordingWriter> writer;
  if (!a.record.empty()) {
    engine::Result<sim::RecordingWriter> w = sim::RecordingWriter::Create(
        a.record, {world->name, a.seed, (*path)->name, camera.rate_hz()});
    if (!w) {
      std::cerr << "ltnav sim: " << w.error().message << "\n";
      return 1;
    }
    writer.emplace(std::move(*w));
  }

  std::vector<int> detections;
  std::vector<int> visible;
  std::vector<int> tracked;
  std::vector<int> matched;
  std::vector<int> wrong;
  sim::RecordedFrame previous;
  sim::RecordedFrame frame;
  double driven_m = 0.0;
  const engine::Duration limit = engine::FromSeconds(a.max_duration_s);
  while (!op.done() && simulator.now().time_since_epoch() < limit) {
    engine::Result<engine::Observation> observation =
        camera.Next(kFrameTimeout);
    if (!observation) {
      std::cerr << "ltnav sim: camera: " << observation.error().message << "\n";
      return 1;
    }
    frame.observation = std::move(*observation);
    frame.truth = camera.last_truth();
    if (writer) {
      if (engine::Status s = writer->Write(frame.observation, frame.truth);
          !s) {
        std::cerr << "ltnav sim: " << s.error().message << "\n";
        return 1;
      }
    }
    int real = 0;
    for (const sim::LandmarkTruth& t : frame.truth.landmarks)
      real += t.landmark_id >= 0 ? 1 : 0;
    detections.push_back(static_cast<int>(frame.observation.landmarks.size()));
    visible.push_back(real);
    if (detections.size() > 1) {
      tracked.push_back(TrackedLandmarks(previous.truth, frame.truth));
      const MatchCount m = MatchFrames(previous, frame);
      matched.push_back(m.correct);
      wrong.push_back(m.wrong);
      driven_m += std::hypot(
          frame.truth.world_from_body.x_m - previous.truth.world_from_body.x_m,
          frame.truth.world_from_body.y_m - previous.truth.world_from_body.y_m);
    }
    if (engine::Status s = base.Send(op.Command(frame.truth.world_from_body));
        !s) {
      std::cerr << "ltnav sim: base: " << s.error().message << "\n";
      return 1;
    }
    std::swap(previous, frame);
  }
  if (writer) {
    if (engine::Status s = writer->Close(); !s) {
      std::cerr << "ltnav sim: " << s.error().message << "\n";
      return 1;
    }
  }
  const double wall_s = std::chrono::duration<double>(
                            std::chrono::steady_clock::now() - wall_start)
                            .count();
  const Eigen::Vector2d goal = (*path)->waypoints_m.back();
  const drivers::PlanarPose& end = simulator.robot().world_from_body();
  char line[256];
  std::cout << "world " << world->name << " (" << world->landmarks.size()
            << " landmarks, " << world->obstacles.size() << " obstacles), path "
            << (*path)->name << ", seed " << a.seed << "\n";
  std::snprintf(
      line, sizeof(line),
      "drove %.2f m of %.2f m in %.1f s simulated (%zu frames, %.2f s wall), "
      "ended %.3f m from the goal%s\n",
      driven_m, op.length_m(),
      engine::ToSeconds(simulator.now().time_since_epoch()), detections.size(),
      wall_s, std::hypot(end.x_m - goal.x(), end.y_m - goal.y()),
      op.done() ? "" : " (NOT reached: time limit)");
  std::cout << line;
  std::cout << "detections per frame (with clutter): " << Summary(detections)
            << "\n"
            << "visible landmarks per frame:         " << Summary(visible)
            << "\n"
            << "same landmark in consecutive frames: " << Summary(tracked)
            << "\n"
            << "matched frame to frame (mutual NN, <= " << kMatchMaxBits
            << " bits), correct: " << Summary(matched) << "\n"
            << "matched frame to frame, wrong:       " << Summary(wrong)
            << "\n";
  if (writer) {
    std::cout << "record " << a.record << ": " << writer->frames_written()
              << " frames\n";
  }
  return op.done() ? 0 : 1;
}

}  // namespace ltnav::server
