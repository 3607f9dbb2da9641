#include "server/cli/bench_vision.h"

#include <time.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "drivers/clock.h"
#include "drivers/opencv_camera/vision_bench.h"
#include "drivers/sim/world.h"
#include "server/serve_command.h"

namespace ltnav::server {
namespace {

// CPU time of the calling thread: what one frame costs on one core, immune
// to other processes taking the core away (the wall clock is not, on a
// shared machine).
class ThreadCpuClock final : public drivers::Clock {
 public:
  engine::Timestamp Now() const override {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return engine::Timestamp(std::chrono::seconds(t.tv_sec) +
                             std::chrono::nanoseconds(t.tv_nsec));
  }
};

bool ParseInt(const std::string& text, int& out) {
  std::istringstream in(text);
  return (in >> out) && in.eof();
}

}  // namespace

std::string BenchVisionUsage() {
  return "usage: ltnav bench vision --input DIR|--render WORLD [--json]\n"
         "                          [--frames N]\n"
         "                          [--features N] [--calibration FILE|auto]\n"
         "                          [--ring-size-px PX] [--clock cpu|wall]\n\n"
         "Times the vision pipeline on one thread (OpenCV's too; decoding is\n"
         "not timed): unwarp, BRISK detect,\n"
         "U-BRISK describe, frame-to-frame matching and Z-infinity, on the\n"
         "images of DIR (preloaded, cycled in name order) or of WORLD.\n\n"
         "  --input DIR            catadioptric ring images\n"
         "  --render WORLD         instead: drive WORLD's teach path in the\n"
         "                         simulator and render each frame as a\n"
         "                         474x474 ring image (a world name or file;\n"
         "                         rendered before timing)\n"
         "  --json                 the summary line only\n"
         "  --frames N             timed frames (default 200)\n"
         "  --features N           BRISK target count (default 500)\n"
         "  --calibration FILE     ring calibration JSON; auto (default):\n"
         "                         estimated from the first image\n"
         "  --ring-size-px PX      with auto, crop each image to its ring and\n"
         "                         resize to PX x PX (default 474, the paper's;\n"
         "                         0: as is, and the unwarper's own working-\n"
         "                         resolution averaging is timed in unwarp)\n"
         "  --clock cpu|wall       time with this thread's CPU clock (default:\n"
         "                         one core's cost, whatever else runs) or the\n"
         "                         wall clock\n\n"
         "The last line is one JSON object: fps, unwarp_ms, detect_ms,\n"
         "describe_ms, match_ms, zinf_ms (medians over the frames).\n";
}

int RunBenchVision(const std::vector<std::string>& args) {
  drivers::VisionBenchOptions options;
  bool json = false;
  bool cpu_clock = true;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has_value = i + 1 < args.size();
    if (a == "--help" || a == "-h") {
      std::cout << BenchVisionUsage();
      return 0;
    }
    if (a == "--json") {
      json = true;
    } else if (a == "--input" && has_value) {
      options.input_dir = args[++i];
    } else if (a == "--frames" && has_value && ParseInt(args[i + 1], options.frames)) {
      ++i;
    } else if (a == "--features" && has_value &&
               ParseInt(args[i + 1], options.target_features)) {
      ++i;
    } else if (a == "--ring-size-px" && has_value &&
               ParseInt(args[i + 1], options.ring_size_px)) {
      ++i;
    } else if (a == "--calibration" && has_value) {
      const std::string file = args[++i];
      if (file == "auto") continue;
      std::ifstream in(file);
      if (!in) {
        std::cerr << "ltnav bench vision: cannot read " << file << "\n";
        return 1;
      }
      options.calibration_json.assign(std::istreambuf_iterator<char>(in), {});
    } else if (a == "--clock" && has_value &&
               (args[i + 1] == "cpu" || args[i + 1] == "wall")) {
      cpu_clock = args[++i] == "cpu";
    } else if (a == "--render" && has_value) {
      const std::string world = args[++i];
      const engine::Result<std::string> file =
          drivers::sim::FindWorldFile(world, WorldSearchDirs());
      if (!file) {
        std::cerr << "ltnav bench vision: " << file.error().message << "\n";
        return 1;
      }
      options.render_world = *file;
    } else {
      std::cerr << "ltnav bench vision: bad argument '" << a << "'\n\n"
                << BenchVisionUsage();
      return 2;
    }
  }
  if (options.input_dir.empty() == options.render_world.empty()) {
    std::cerr << "ltnav bench vision: give one of --input and --render\n\n"
              << BenchVisionUsage();
    return 2;
  }
  const ThreadCpuClock cpu;
  const drivers::SteadyClock wall;
  const engine::Result<drivers::VisionBenchReport> report =
      drivers::RunVisionBench(options, cpu_clock ? static_cast<const drivers::Clock&>(cpu) : wall);
  if (!report) {
    std::cerr << "ltnav bench vision: " << report.error().message << "\n";
    return 1;
  }
  const drivers::VisionBenchReport& r = *report;
  if (!json) {
    std::cout << "input " << r.image_width_px << "x" << r.image_height_px
              << " -> panorama " << r.panorama_width_px << "x"
              << r.panorama_height_px << ", " << r.frames << " frames ("
              << r.distinct_images << " distinct images), one thread, " << (cpu_clock ? "thread CPU" : "wall")
              << " time; medians:\n"
              << "  unwarp    " << r.median.unwarp_ms << " ms\n"
              << "  detect    " << r.median.detect_ms << " ms\n"
              << "  describe  " << r.median.describe_ms << " ms\n"
              << "  match     " << r.median.match_ms << " ms\n"
              << "  zinf      " << r.median.zinf_ms << " ms\n"
              << "  total     " << r.median.total_ms << " ms (" << r.fps
              << " frames/s)\n"
              << "  features " << r.median_features << ", matches "
              << r.median_matches << ", far inliers " << r.median_far_inliers
              << ", final BRISK threshold " << r.final_threshold << "\n";
    if (!options.render_world.empty()) {
      std::cout << "  render    " << r.median_render_ms
                << " ms per ring image (not in the total)\n";
    }
  }
  const nlohmann::ordered_json summary = {
      {"fps", r.fps},
      {"unwarp_ms", r.median.unwarp_ms},
      {"detect_ms", r.median.detect_ms},
      {"describe_ms", r.median.describe_ms},
      {"match_ms", r.median.match_ms},
      {"zinf_ms", r.median.zinf_ms},
  };
  std::cout << summary.dump() << "\n";
  return 0;
}

}  // namespace ltnav::server
