#include "server/cli/bench_vision.h"

#include <time.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "drivers/clock.h"
#include "drivers/sim/world.h"
#include "drivers/vision_tools/vision_bench.h"
#include "server/cli/flags.h"
#include "server/cli/vision_command.h"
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
         "  --json                 the summary line only (stdout holds JSON "
         "only)\n"
         "  --frames N             timed frames (default 200)\n"
         "  --features N           BRISK target count (default 500)\n"
         "  --calibration FILE     ring calibration JSON; auto (default):\n"
         "                         estimated from the first image\n"
         "  --ring-size-px PX      with auto, crop each image to its ring and\n"
         "                         resize to PX x PX (default 474, the "
         "paper's;\n"
         "                         0: as is, and the unwarper's own working-\n"
         "                         resolution averaging is timed in unwarp)\n"
         "  --clock cpu|wall       time with this thread's CPU clock "
         "(default:\n"
         "                         one core's cost, whatever else runs) or "
         "the\n"
         "                         wall clock\n\n"
         "The last line is one JSON object: fps, unwarp_ms, detect_ms,\n"
         "describe_ms, match_ms, zinf_ms (medians over the frames).\n";
}

int RunBenchVision(const std::vector<std::string>& args) {
  drivers::VisionBenchOptions options;
  bool json = false;
  bool cpu_clock = true;
  Flags flags("ltnav bench vision", BenchVisionUsage());
  flags.Text("--input", options.input_dir);
  flags.Value("--render", [&options](const std::string& world) -> std::string {
    const engine::Result<std::string> file =
        drivers::sim::FindWorldFile(world, WorldSearchDirs());
    if (!file) return file.error().message;
    options.render_world = *file;
    return "";
  });
  flags.Switch("--json", json);
  flags.Integer("--frames", options.frames, 1, 1000000);
  flags.Integer("--features", options.target_features, 1, 100000);
  flags.Integer("--ring-size-px", options.ring_size_px, 0, 8192);
  AddCalibrationFlag(flags, options.calibration_json);
  flags.Choice<bool>("--clock", cpu_clock, {{"cpu", true}, {"wall", false}});
  if (const std::optional<int> code = flags.Parse(args)) return *code;
  if (options.input_dir.empty() == options.render_world.empty()) {
    return flags.Fail("give one of --input and --render");
  }
  const ThreadCpuClock cpu;
  const drivers::SteadyClock wall;
  const engine::Result<drivers::VisionBenchReport> report =
      drivers::RunVisionBench(
          options, cpu_clock ? static_cast<const drivers::Clock&>(cpu) : wall);
  if (!report) {
    std::cerr << "ltnav bench vision: " << report.error().message << "\n";
    return 1;
  }
  const drivers::VisionBenchReport& r = *report;
  if (!json) {
    std::cout << "input " << r.image_width_px << "x" << r.image_height_px
              << " -> panorama " << r.panorama_width_px << "x"
              << r.panorama_height_px << ", " << r.frames << " frames ("
              << r.distinct_images << " distinct images), one thread, "
              << (cpu_clock ? "thread CPU" : "wall") << " time; medians:\n"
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
