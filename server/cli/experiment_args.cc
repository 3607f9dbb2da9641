#include "server/cli/experiment_args.h"

#include <cstdlib>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "engine/common/validate.h"
#include "server/cli/experiment_command.h"
#include "server/cli/flags.h"

namespace ltnav::server {
namespace {

namespace sim = drivers::sim;

constexpr int kMaxSeeds = 1000;
constexpr int kMaxTrim = 64;
constexpr int64_t kMaxSeedBase = int64_t{1} << 40;
// Far above what any viewframe holds: a floor that high keeps everything.
constexpr double kMaxHomingValueFloor = 1000.0;
constexpr int kMaxBranchFloor = 100000;

// What --without can switch off of a --change level, to find which part
// of it a failure comes from.
// "yielding", "recovery" and "stall" are the simulator's, at every level:
// people who give way to the robot, the teach operator's recovery from a
// block, the base's stall handed to the Repeater.
constexpr const char* kRealismParts[] = {
    "descriptors", "relight", "furniture", "people",   "noise", "mirror",
    "tilt",        "latency", "yielding",  "recovery", "stall"};

// "0,1,2" or "0,-1,-2": the paper writes trims negative; both mean levels
// cut.
std::string ParseTrims(const std::string& text, std::vector<int>& out) {
  const std::string bad = "must be a comma-separated list of integers in [-" +
                          engine::FormatNumber(kMaxTrim) + ", " +
                          engine::FormatNumber(kMaxTrim) +
                          "] such as 0,1,2 or 0,-2, got '" + text + "'";
  std::vector<int> trims;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || end != item.c_str() + item.size() ||
        std::labs(v) > kMaxTrim) {
      return bad;
    }
    trims.push_back(static_cast<int>(std::labs(v)));
  }
  if (trims.empty() || text.back() == ',') return bad;
  out = std::move(trims);
  return "";
}

// "100,60,40,25": percents of the untrimmed map's bytes.
std::string ParseBudgets(const std::string& text, std::vector<double>& out) {
  const engine::Range range = engine::OpenClosed(0.0, 100.0);
  const std::string bad = "must be a comma-separated list of numbers in " +
                          range.Text() + " such as 100,60,40,25, got '" + text +
                          "'";
  std::vector<double> budgets;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() ||
        !range.Contains(v)) {
      return bad;
    }
    budgets.push_back(v);
  }
  if (budgets.empty() || text.back() == ',') return bad;
  out = std::move(budgets);
  return "";
}

std::string ParseWithout(const std::string& text,
                         std::vector<std::string>& out) {
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    bool known = false;
    for (const char* part : kRealismParts) known = known || item == part;
    if (!known) {
      std::string parts;
      for (const char* part : kRealismParts)
        parts += std::string(parts.empty() ? "" : ", ") + part;
      return "must be a comma-separated list of " + parts + ", got '" + text +
             "'";
    }
    out.push_back(item);
  }
  return "";
}

}  // namespace

void SwitchOff(const std::string& part, sim::ChangeOptions& c) {
  const sim::ChangeOptions off;
  if (part == "descriptors") c.calibrated_descriptors = false;
  if (part == "relight") c.relit_share = off.relit_share;
  if (part == "furniture") {
    c.cluster_moved_share = off.cluster_moved_share;
    c.cluster_removed_share = off.cluster_removed_share;
  }
  if (part == "people") {
    c.people_timetable_per_run = false;
    c.people_occlude = false;
  }
  if (part == "noise") {
    c.bearing_noise_min_factor = off.bearing_noise_min_factor;
    c.bearing_noise_max_factor = off.bearing_noise_max_factor;
  }
  if (part == "mirror") {
    c.mirror_centre_offset_max_px = off.mirror_centre_offset_max_px;
    c.elevation_scale_error_max = off.elevation_scale_error_max;
  }
  if (part == "tilt") c.floor_tilt_max_rad = off.floor_tilt_max_rad;
  if (part == "latency") c.command_latency_frames = off.command_latency_frames;
}

// Reads the flags into `out`: nullopt to run, else the exit code.
std::optional<int> ParseExperimentArgs(const std::vector<std::string>& args,
                                       ExperimentArgs& out) {
  Flags flags("ltnav experiment", ExperimentUsage());
  flags.Text("--world", out.world).Required();
  bool trims_given = false;
  bool budgets_given = false;
  flags.Value("--trims", [&out, &trims_given](const std::string& v) {
    trims_given = true;
    return ParseTrims(v, out.trims);
  });
  flags.Value("--budget-pct", [&out, &budgets_given](const std::string& v) {
    budgets_given = true;
    return ParseBudgets(v, out.budgets_pct);
  });
  flags.Value("--prune", [&out](const std::string& v) -> std::string {
    out.prune_given = true;
    if (v == "value") {
      out.prune = sim::PruneMethod::kValue;
    } else if (v == "levels") {
      out.prune = sim::PruneMethod::kLevels;
    } else {
      return MustBeOneOf({"value", "levels"}, v);
    }
    return "";
  });
  // Below the flags' ranges: not given.
  double homing_value_floor = -1.0;
  int branch_floor = -1;
  double floor_share = -1.0;
  flags.Number("--homing-value-floor", homing_value_floor, 0.0,
               kMaxHomingValueFloor);
  flags.Integer("--branch-floor", branch_floor, 0, kMaxBranchFloor);
  flags.Number("--floor-share", floor_share, 0.0, 1.0);
  int max_level_cuts = -1;
  flags.Integer("--max-level-cuts", max_level_cuts, 0, kMaxTrim);
  flags.Choice<engine::RepeatDirection>(
      "--direction", out.direction,
      {{"forward", engine::RepeatDirection::kForward},
       {"reverse", engine::RepeatDirection::kReverse}});
  flags.Integer("--seeds", out.seeds, 1, kMaxSeeds);
  flags.Integer("--seed-base", out.seed_base, 0, kMaxSeedBase);
  flags.Choice<CameraKind>(
      "--camera", out.camera,
      {{"bearing", CameraKind::kBearing}, {"render", CameraKind::kRender}});
  flags.Number("--start-offset-m", out.start_offset_m, 0.0, 10.0);
  flags.Number("--stall-timeout-s", out.stall_timeout_s, 0.0, 60.0,
               /*above=*/true);
  flags.Integer("--stall-retries", out.stall_retries, 0, 10);
  flags.Number("--stall-yield-s", out.stall_yield_s, 0.0, 60.0);
  flags.Number("--stall-slide-m", out.stall_slide_m, 0.0, 1.0);
  flags.Number("--people-patience-s", out.people_patience_s, 0.0, 600.0,
               /*above=*/true);
  flags.Number("--start-yaw-deg", out.start_yaw_deg, 0.0, 180.0);
  flags.Value("--change", [&out](const std::string& v) -> std::string {
    engine::Result<sim::ChangeLevel> level = sim::ParseChangeLevel(v);
    if (!level) return "must be none, mild or strong, got '" + v + "'";
    out.change = *level;
    return "";
  });
  flags.Value("--without", [&out](const std::string& v) {
    return ParseWithout(v, out.without);
  });
  flags.Switch("--json", out.json);
  flags.Switch("--predict-only", out.predict_only);
  flags.Value("--plot", [&out](const std::string& v) -> std::string {
    if (!v.ends_with(".png") || v.size() <= 4) {
      return "must name a .png file, got '" + v + "'";
    }
    out.plot = v;
    return "";
  });
  if (const std::optional<int> code = flags.Parse(args)) return code;
  if (homing_value_floor >= 0.0) out.homing_value_floor = homing_value_floor;
  if (branch_floor >= 0) out.branch_floor = branch_floor;
  if (floor_share >= 0.0) out.floor_share = floor_share;
  out.floors_given =
      homing_value_floor >= 0.0 || branch_floor >= 0 || floor_share >= 0.0;
  if (max_level_cuts >= 0) out.max_level_cuts = max_level_cuts;
  if (max_level_cuts >= 0 &&
      (!budgets_given || out.prune != sim::PruneMethod::kValue)) {
    return flags.Fail(
        "--max-level-cuts: applies to --budget-pct with --prune value only");
  }
  if (trims_given && budgets_given) {
    return flags.Fail(
        "--budget-pct: cannot be combined with --trims (a row is a trim level "
        "or a memory budget, not both)");
  }
  if (out.predict_only && !out.plot.empty()) {
    return flags.Fail(
        "--plot: draws the repeat paths, and --predict-only runs no repeat");
  }
  if (out.floors_given &&
      (!budgets_given || out.prune != sim::PruneMethod::kValue)) {
    return flags.Fail(
        "--homing-value-floor, --branch-floor, --floor-share: apply to "
        "--budget-pct with --prune value only");
  }
  if (out.prune_given && !budgets_given) {
    return flags.Fail(
        "--prune: applies to --budget-pct only (--trims cuts whole levels)");
  }
  return std::nullopt;
}

std::string ExperimentUsage() {
  return "usage: ltnav experiment --world NAME|FILE [--trims 0,1,2,...]\n"
         "                        [--budget-pct 100,60,40,25 [--prune "
         "value|levels]\n"
         "                         [--homing-value-floor H] "
         "[--branch-floor B]\n"
         "                         [--floor-share S] [--max-level-cuts N]]\n"
         "                        [--direction forward|reverse] [--seeds N] "
         "[--seed-base N]\n"
         "                        [--camera bearing|render] "
         "[--start-offset-m D] [--start-yaw-deg A]\n"
         "                        [--change none|mild|strong] "
         "[--stall-timeout-s S]\n"
         "                        [--stall-retries N] [--stall-yield-s S]\n"
         "                        [--stall-slide-m D] "
         "[--people-patience-s S]\n"
         "                        [--json] [--plot FILE.png] "
         "[--predict-only]\n\n"
         "Teaches a simulated world's route once per seed (the scripted "
         "operator\n"
         "drives it), then repeats it once per trim level with the pruned "
         "map, as\n"
         "fast as the CPU allows, and prints the paper's Table I/II.\n\n"
         "  --world NAME|FILE       shipped world name or JSON file "
         "(required)\n"
         "  --trims LIST            levels to cut, e.g. 0,1,2 or 0,-2 (same "
         "meaning);\n"
         "                          default: every level of the taught map\n"
         "  --budget-pct LIST       instead of --trims: one row per memory "
         "budget, in\n"
         "                          percent of the untrimmed map's bytes as "
         "the route\n"
         "                          file (export) writes them, e.g. "
         "100,60,40,25\n"
         "  --prune M               how a budget is reached: value (least "
         "valuable\n"
         "                          landmarks first, every viewframe kept; "
         "default) or\n"
         "                          levels (as few whole levels as reach it)\n"
         "  --homing-value-floor H  value pruning keeps, in every viewframe's "
         "end node,\n"
         "                          landmarks whose homing values sum to H "
         "until\n"
         "                          nothing else is left to remove (default "
         "the\n"
         "                          engine's; 0: no floor)\n"
         "  --branch-floor B        and B valid landmarks on every "
         "viewframe's branch\n"
         "                          (the rotation's; default the engine's; 0: "
         "none)\n"
         "  --floor-share S         where the homing floors do not fit, they "
         "give way\n"
         "                          down to S of each viewframe's and of the "
         "budget, so\n"
         "                          the rest goes by value (default the "
         "engine's; 1:\n"
         "                          the floors may take the whole budget)\n"
         "  --max-level-cuts N      value pruning may first merge viewframes "
         "by cutting\n"
         "                          up to N whole levels, where the prediction "
         "rates\n"
         "                          that better (default 2; 0: never)\n"
         "  --direction D           forward: from the start along the route;\n"
         "                          reverse: from its end home to the origin "
         "(default\n"
         "                          forward)\n"
         "  --seeds N               N seeds, one teach each (default 1)\n"
         "  --seed-base N           the first seed: seeds N..N+count-1 "
         "(default 1);\n"
         "                          each seed's repeats draw from a stream "
         "derived\n"
         "                          from it, shared with no other seed\n"
         "  --camera C              bearing: the simulator's feature model "
         "(default);\n"
         "                          render: rendered ring images through the "
         "vision\n"
         "                          pipeline (slow)\n"
         "  --start-offset-m D      a repeat starts off the taught pose, "
         "uniform in a\n"
         "                          disc of radius D (default 0.3)\n"
         "  --start-yaw-deg A       and turned uniformly within ±A (default "
         "15);\n"
         "                          0 and 0: exactly the taught pose\n"
         "  --change L              what differs between teach and repeat "
         "and from\n"
         "                          the nominal sensor: none (default), mild, "
         "strong\n"
         "                          (drivers/sim/README.md)\n"
         "  --without LIST          switch parts of the level off: "
         "descriptors, relight,\n"
         "                          furniture, people, noise, mirror, tilt, "
         "latency,\n"
         "                          and at any level yielding (people walk "
         "their\n"
         "                          timetables into the robot), recovery (the "
         "teach\n"
         "                          operator never backs off a block), "
         "stall (the\n"
         "                          repeat never hears of the base's stall "
         "and pushes\n"
         "                          on)\n"
         "  --stall-timeout-s S     a repeat whose base stays stalled S "
         "seconds stops\n"
         "                          and waits, then retries gently, then "
         "backs off\n"
         "                          (default 1)\n"
         "  --stall-retries N       backs off that many times per leg, then "
         "ends\n"
         "                          blocked (default 1)\n"
         "  --stall-yield-s S       waits S seconds before the gentle retry "
         "(default\n"
         "                          4; 0: backs off at once)\n"
         "  --stall-slide-m D       a stall the wheels drove D metres along "
         "is a\n"
         "                          graze, its count starts again (default "
         "0.05)\n"
         "  --people-patience-s S   a simulated person who cannot pass the "
         "robot\n"
         "                          holds its ground S seconds, then turns "
         "back\n"
         "                          (default 4)\n"
         "  --json                  print the table as one JSON object, alone "
         "on\n"
         "                          stdout (the text table goes to stderr)\n"
         "  --plot FILE.png         draw the first seed's taught path, "
         "viewframes and\n"
         "                          repeat paths (Fig. 6/7)\n"
         "  --predict-only          teach and cut the maps and print what the\n"
         "                          followability prediction says of each, "
         "without\n"
         "                          repeating them (goal columns null)\n";
}

}  // namespace ltnav::server
