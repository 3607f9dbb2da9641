#include "server/cli/experiment_command.h"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "db/route_file.h"
#include "drivers/plot/route_plot.h"
#include "drivers/render/rendered_camera.h"
#include "drivers/sim/experiment.h"
#include "drivers/sim/world.h"
#include "engine/common/angles.h"
#include "engine/common/check.h"
#include "engine/common/result.h"
#include "server/cli/experiment_args.h"
#include "server/cli/flags.h"
#include "server/serve_command.h"

namespace ltnav::server {
namespace {

namespace sim = drivers::sim;

// The paper's accuracy: a goal within this counts for success_rate_25cm.
constexpr double kTightGoalM = 0.25;

const char* DirectionName(engine::RepeatDirection d) {
  return d == engine::RepeatDirection::kForward ? "forward" : "reverse";
}

// One table row: the runs of one trim level over the seeds.
struct Row {
  int trim = 0;
  std::optional<double> budget_pct;  // a budget row instead of a trim row
  std::vector<sim::RepeatRun> runs;  // the seeds whose map had the level
  int reached = 0;
  int reached_25cm = 0;  // reached, and within kTightGoalM of the goal
  int searched = 0;      // runs that drove the search pattern
  int gave_up = 0;       // runs whose search found nothing: a clean stop
  int blocked = 0;       // runs the Repeater ended stalled after backing off
  int time_limit = 0;    // runs still going at the harness's time limit
};

// How a repeat ended, one word: the Repeater's final mode when it finished
// (goal_reached, gave_up, blocked), else the harness limit that stopped it
// (time_limit, not_following).
std::string Outcome(const sim::RepeatRun& r) {
  return std::string(r.end == sim::RepeatEnd::kFinished
                         ? engine::RepeatModeName(r.final_mode)
                         : sim::RepeatEndName(r.end));
}

// The mean of `field` over the runs where it is defined (not NaN): a run
// that reached no viewframe has no viewframe error. NaN when none has one.
double TeachDrift(const sim::RepeatRun& r) { return r.teach_drift_deg; }
double TeachEndDrift(const sim::RepeatRun& r) { return r.teach_end_drift_deg; }
double ViewframesPerM(const sim::RepeatRun& r) { return r.viewframes_per_m; }
double RepeatTimeRatio(const sim::RepeatRun& r) { return r.repeat_time_ratio; }

// Contacts with the geometry (the base stalled or its bumper was pressed)
// over the row's runs: repeats, and the teaches they used.
int Collisions(const std::vector<sim::RepeatRun>& runs) {
  int n = 0;
  for (const sim::RepeatRun& r : runs) n += r.collisions;
  return n;
}
int TeachCollisions(const std::vector<sim::RepeatRun>& runs) {
  int n = 0;
  for (const sim::RepeatRun& r : runs) n += r.teach_collisions;
  return n;
}

// The largest `field` over the runs (teach drift: the worst seed).
double Max(const std::vector<sim::RepeatRun>& runs,
           double (*field)(const sim::RepeatRun&)) {
  double best = std::nan("");
  for (const sim::RepeatRun& r : runs) {
    const double v = field(r);
    if (!std::isnan(v) && !(v <= best)) best = v;
  }
  return best;
}

double Mean(const std::vector<sim::RepeatRun>& runs,
            double (*field)(const sim::RepeatRun&)) {
  double sum = 0.0;
  int n = 0;
  for (const sim::RepeatRun& r : runs) {
    const double v = field(r);
    if (std::isnan(v)) continue;
    sum += v;
    ++n;
  }
  return n > 0 ? sum / n : std::nan("");
}

int CountDefined(const std::vector<sim::RepeatRun>& runs,
                 double (*field)(const sim::RepeatRun&)) {
  int n = 0;
  for (const sim::RepeatRun& r : runs) n += std::isnan(field(r)) ? 0 : 1;
  return n;
}

// An integral mean prints as an integer, NaN as null.
nlohmann::ordered_json Number(double v) {
  if (!std::isfinite(v)) return nullptr;
  if (v == std::floor(v) && std::abs(v) < 1e15) return static_cast<int64_t>(v);
  return v;
}

std::string Cell(double v, const char* format) {
  if (!std::isfinite(v)) return "-";
  char text[32];
  std::snprintf(text, sizeof(text), format, v);
  return text;
}

std::string BudgetLabel(double pct) {
  char text[24];
  std::snprintf(text, sizeof(text), "%g%%", pct);
  return text;
}

// The paper writes trims negative: "8 (-2)". (snprintf: g++ 12 warns
// falsely on "-" + std::to_string.)
std::string TrimLabel(int trim) {
  char text[16];
  std::snprintf(text, sizeof(text), trim == 0 ? "%d" : "-%d", trim);
  return text;
}

std::string CutLabel(const sim::MapCut& cut) {
  return cut.budget_pct ? BudgetLabel(*cut.budget_pct)
                        : TrimLabel(cut.trim_levels);
}

std::string RowLabel(const Row& row) {
  return row.budget_pct ? BudgetLabel(*row.budget_pct) : TrimLabel(row.trim);
}

double Height(const sim::RepeatRun& r) { return r.height; }
double Viewframes(const sim::RepeatRun& r) { return r.viewframes; }
double Landmarks(const sim::RepeatRun& r) {
  return static_cast<double>(r.landmarks);
}
double MemoryPct(const sim::RepeatRun& r) { return r.memory_pct; }
double PredictedSuccess(const sim::RepeatRun& r) { return r.predicted_success; }
double MinEffective(const sim::RepeatRun& r) {
  return r.min_effective_landmarks;
}
double MinBranch(const sim::RepeatRun& r) { return r.min_branch_landmarks; }
double PredictedTime(const sim::RepeatRun& r) { return r.predicted_time_ratio; }
double ViewframeError(const sim::RepeatRun& r) { return r.viewframe_error_m; }
double PathError(const sim::RepeatRun& r) { return r.path_error_m; }
double GoalError(const sim::RepeatRun& r) { return r.goal_error_m; }
double Progress(const sim::RepeatRun& r) { return r.progress; }
double LostFrames(const sim::RepeatRun& r) { return r.lost_frames; }
double SimTime(const sim::RepeatRun& r) { return r.sim_time_s; }
double WallTime(const sim::RepeatRun& r) { return r.wall_time_s; }

drivers::RoutePlot MakePlot(const sim::World& world,
                            const sim::TeachRun& taught,
                            const std::vector<sim::RepeatRun>& runs,
                            engine::RepeatDirection direction) {
  drivers::RoutePlot plot;
  plot.title = world.name + ", " + DirectionName(direction) + ", seed " +
               std::to_string(taught.seed);
  for (const sim::WorldLandmark& l : world.landmarks) {
    // The horizon ring is far away: it would shrink the route to a dot.
    if (l.moving_object < 0 && l.kind != sim::LandmarkKind::kHorizon)
      plot.landmarks_m.push_back(l.position_m.head<2>());
  }
  plot.taught_path_m = taught.taught_path_in_world;
  // Where the viewframes truly were (the map's positions are odometry).
  plot.taught_viewframes_m = sim::TrueViewframesInWorld(taught.map, taught);
  for (const sim::RepeatRun& r : runs) {
    char label[96];
    std::snprintf(label, sizeof(label), "repeat, height %d (%s): %s", r.height,
                  r.budget_pct ? BudgetLabel(*r.budget_pct).c_str()
                               : TrimLabel(r.trim).c_str(),
                  r.goal_reached ? "goal reached" : "goal NOT reached");
    plot.series.push_back(
        {label, r.repeat_path_in_world, r.viewframes_in_world});
  }
  return plot;
}

// The rendered camera through the vision pipeline. Its arrival thresholds
// are ten times the repeater's defaults (set for the bearing camera): BRISK
// keypoints on a 474×474 ring are noisier than the simulated bearings, and
// δ_t at a viewframe itself is above the defaults there (measured in
// tests/experiment/teach_repeat_rendered_test.cc).
void UseRenderedCamera(sim::ExperimentOptions& options) {
  options.camera =
      [](sim::Simulator& simulator,
         const drivers::Clock&) -> std::unique_ptr<drivers::CameraSource> {
    engine::Result<std::unique_ptr<drivers::RenderedCamera>> camera =
        drivers::RenderedCamera::Create(simulator,
                                        drivers::RenderedCameraOptions{});
    // The default options are valid; a failure here is a bug.
    LTNAV_CHECK(camera.has_value()) << camera.error().message;
    return std::move(camera).value();
  };
  options.repeater.switch_delta_t *= 10.0;
  options.repeater.goal_delta_t *= 10.0;
}

// A run's legs (sim::RepeatLeg): where it switched, how far from each
// target, what it matched on the way.
nlohmann::ordered_json Legs(const std::vector<sim::RepeatLeg>& legs) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const sim::RepeatLeg& l : legs) {
    out.push_back({
        {"viewframe", l.viewframe},
        {"reason", engine::SwitchReasonName(l.reason)},
        {"reached", l.reached},
        {"error_m", Number(l.error_m)},
        {"frames", l.frames},
        {"lost_frames", l.lost_frames},
        {"matches", Number(l.matches)},
        {"local_matches", Number(l.local_matches)},
    });
  }
  return out;
}

// Each run of a row on its own, with the prediction per viewframe: what
// the predictor's scales are fitted to (engine/README.md).
nlohmann::ordered_json SeedRuns(const std::vector<sim::RepeatRun>& runs) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const sim::RepeatRun& r : runs) {
    const engine::Followability& f = r.followability;
    out.push_back({
        {"seed", r.seed},
        {"goal_reached", r.goal_reached},
        {"goal_error_m", Number(r.goal_error_m)},
        {"path_error_m", Number(r.path_error_m)},
        {"progress", Number(r.progress)},
        {"memory_pct", Number(r.memory_pct)},
        {"viewframes", r.viewframes},
        {"predicted_success", Number(r.predicted_success)},
        {"predicted_time_ratio", Number(r.predicted_time_ratio)},
        {"repeat_time_ratio", Number(r.repeat_time_ratio)},
        {"final_mode", engine::RepeatModeName(r.final_mode)},
        {"outcome", Outcome(r)},
        {"collisions", r.collisions},
        {"teach_collisions", r.teach_collisions},
        {"stall_yields", r.stall_yields},
        {"stall_back_offs", r.stall_back_offs},
        {"effective_landmarks", f.effective_landmarks},
        {"effective_unseen", f.effective_unseen},
        {"branch_landmarks", f.branch_landmarks},
        {"branch_unseen", f.branch_unseen},
        {"effective_measured", f.effective_measured},
        {"legs", Legs(r.legs)},
    });
  }
  return out;
}

// A repeat's outcome, null when the repeats were not run (--predict-only).
nlohmann::ordered_json Observed(const ExperimentArgs& a, double v) {
  return a.predict_only ? nlohmann::ordered_json(nullptr)
                        : nlohmann::ordered_json(v);
}

std::string SeedRange(int64_t base, int count) {
  return count == 1
             ? std::to_string(base)
             : std::to_string(base) + ".." + std::to_string(base + count - 1);
}

}  // namespace

int RunExperiment(const std::vector<std::string>& args) {
  ExperimentArgs a;
  if (const std::optional<int> code = ParseExperimentArgs(args, a))
    return *code;
  // With --json, stdout holds the JSON object only; the table goes to stderr.
  std::ostream& report = a.json ? std::cerr : std::cout;
  engine::Result<std::string> file =
      sim::FindWorldFile(a.world, WorldSearchDirs());
  if (!file) {
    std::cerr << "ltnav experiment: --world: " << file.error().message << "\n";
    return 2;
  }
  engine::Result<sim::World> world = sim::LoadWorldFile(*file);
  if (!world) {
    std::cerr << "ltnav experiment: --world: " << world.error().message
              << (world.error().pointer.empty()
                      ? ""
                      : " (at " + world.error().pointer + ")")
              << "\n";
    return 2;
  }

  const auto wall_start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  sim::ExperimentOptions options;
  options.start_offset_m = a.start_offset_m;
  options.start_yaw_rad = engine::DegToRad(a.start_yaw_deg);
  options.change = sim::ChangeFor(a.change);
  options.repeater.stall_timeout = engine::FromSeconds(a.stall_timeout_s);
  options.repeater.stall_retries = a.stall_retries;
  options.repeater.stall_yield = engine::FromSeconds(a.stall_yield_s);
  options.repeater.stall_slide_m = a.stall_slide_m;
  options.simulator.people.patience_s = a.people_patience_s;
  for (const std::string& part : a.without) {
    SwitchOff(part, options.change);
    if (part == "yielding") options.simulator.people.give_way = false;
    if (part == "recovery") options.operator_options.recover = false;
    if (part == "stall") options.report_stalls = false;
  }
  if (a.camera == CameraKind::kRender) UseRenderedCamera(options);
  // Percent of the map's bytes as the export format (the route file)
  // writes them, for the memory column and the budgets.
  options.map_cost = db::RouteFileByteCost(world->name.size());
  options.value.homing_value_floor = a.homing_value_floor;
  options.value.branch_floor = a.branch_floor;
  options.value.floor_share = a.floor_share;
  options.max_level_cuts = a.max_level_cuts;
  const bool by_budget = !a.budgets_pct.empty();
  std::vector<Row> rows;
  const auto row_for = [&](int trim, std::optional<double> budget) -> Row& {
    for (Row& r : rows) {
      if (r.trim == trim && r.budget_pct == budget) return r;
    }
    rows.push_back(Row{trim, budget, {}, 0, 0, 0, 0, 0, 0});
    return rows.back();
  };
  for (int trim : a.trims) row_for(trim, std::nullopt);
  for (double pct : a.budgets_pct) row_for(0, pct);
  double sim_time_s = 0.0;
  double teach_sim_time_s = 0.0;
  std::optional<drivers::RoutePlot> plot;
  for (int64_t seed = a.seed_base; seed < a.seed_base + a.seeds; ++seed) {
    engine::Result<sim::TeachRun> taught =
        sim::Teach(*world, static_cast<uint64_t>(seed), options);
    if (!taught) {
      std::cerr << "ltnav experiment: seed " << seed << ": "
                << taught.error().message << "\n";
      return 1;
    }
    sim_time_s += taught->sim_time_s;
    teach_sim_time_s += taught->sim_time_s;
    std::vector<sim::MapCut> cuts;
    for (double pct : a.budgets_pct) cuts.push_back({0, pct, a.prune});
    for (int trim : a.trims) cuts.push_back({trim, std::nullopt, a.prune});
    if (cuts.empty()) {
      for (int t = 0; t < taught->map.height(); ++t)
        cuts.push_back({t, std::nullopt, a.prune});
    }
    std::vector<sim::RepeatRun> seed_runs;
    std::cerr << "seed " << seed << ": taught " << taught->map.viewframe_count()
              << " viewframes, height " << taught->map.height() << ", "
              << options.map_cost.Of(taught->map) << " bytes, in "
              << Cell(taught->sim_time_s, "%.1f") << " s simulated, "
              << taught->collisions << " collisions\n";
    for (const sim::MapCut& cut : cuts) {
      Row& row = row_for(cut.trim_levels, cut.budget_pct);
      const std::string label = CutLabel(cut);
      if (!cut.budget_pct && cut.trim_levels >= taught->map.height()) {
        std::cerr << "seed " << seed << ": trim " << label
                  << " skipped: the map has only " << taught->map.height()
                  << " levels (counted as goal not reached)\n";
        continue;
      }
      if (cut.budget_pct) {
        // A budget the pruner cannot reach is a result like a missing level.
        engine::Result<engine::LtMap> cut_map =
            sim::CutMap(*taught, cut, options);
        if (!cut_map) {
          std::cerr << "seed " << seed << ": budget " << label
                    << " skipped: " << cut_map.error().message
                    << " (counted as goal not reached)\n";
          continue;
        }
      }
      // The repeat's own noise and start offset: a stream of its own, the
      // same for every cut of this seed (the cuts differ by the map only).
      engine::Result<sim::RepeatRun> run =
          a.predict_only
              ? sim::Predict(*taught, cut, a.direction,
                             static_cast<uint64_t>(seed), options)
              : sim::Repeat(*world, *taught, cut, a.direction,
                            sim::RepeatSeed(static_cast<uint64_t>(seed)),
                            options);
      if (!run) {
        std::cerr << "ltnav experiment: seed " << seed << ", " << label << ": "
                  << run.error().message << "\n";
        return 1;
      }
      sim_time_s += run->sim_time_s;
      row.reached += run->goal_reached ? 1 : 0;
      row.reached_25cm +=
          run->goal_reached && run->goal_error_m <= kTightGoalM ? 1 : 0;
      row.searched += run->searched ? 1 : 0;
      row.gave_up += run->final_mode == engine::RepeatMode::kGaveUp ? 1 : 0;
      row.blocked += run->final_mode == engine::RepeatMode::kBlocked ? 1 : 0;
      row.time_limit += run->end == sim::RepeatEnd::kTimeLimit ? 1 : 0;
      if (a.predict_only) {
        std::cerr << "seed " << seed << ": budget " << label << " memory "
                  << Cell(run->memory_pct, "%.1f") << " %, predicted "
                  << Cell(100.0 * run->predicted_success, "%.0f")
                  << " % (fewest effective landmarks "
                  << Cell(run->min_effective_landmarks, "%.1f") << ", branch "
                  << Cell(run->min_branch_landmarks, "%.0f") << ", time ratio "
                  << Cell(run->predicted_time_ratio, "%.2f") << ")\n";
        row.runs.push_back(std::move(*run));
        continue;
      }
      std::cerr << "seed " << seed << ": "
                << (cut.budget_pct ? "budget " : "trim ") << label << " "
                << (run->goal_reached ? "goal reached" : "goal NOT reached")
                << " (" << Outcome(*run)
                << (run->goal_announced && !run->goal_reached
                        ? ", announced but " + Cell(run->goal_error_m, "%.2f") +
                              " m away"
                        : "")
                << ", goal error " << Cell(run->goal_error_m, "%.2f")
                << " m, progress " << Cell(100.0 * run->progress, "%.0f")
                << " %, memory " << Cell(run->memory_pct, "%.1f")
                << " %, predicted "
                << Cell(100.0 * run->predicted_success, "%.0f")
                << " % (fewest effective landmarks "
                << Cell(run->min_effective_landmarks, "%.1f") << ", branch "
                << Cell(run->min_branch_landmarks, "%.0f") << ", time ratio "
                << Cell(run->predicted_time_ratio, "%.2f") << " observed "
                << Cell(run->repeat_time_ratio, "%.2f") << "), "
                << run->lost_frames << " lost frames, " << run->collisions
                << " collisions, " << Cell(run->sim_time_s, "%.1f")
                << " s simulated)\n";
      row.runs.push_back(*run);
      seed_runs.push_back(std::move(*run));
    }
    if (!a.plot.empty() && !plot)
      plot = MakePlot(*world, *taught, seed_runs, a.direction);
  }
  const double wall_s = std::chrono::duration<double>(
                            std::chrono::steady_clock::now() - wall_start)
                            .count();

  if (plot) {
    if (engine::Status s = drivers::WriteRoutePlot(*plot, a.plot); !s) {
      std::cerr << "ltnav experiment: --plot: " << s.error().message << "\n";
      return 1;
    }
  }

  std::string without_text;
  for (const std::string& part : a.without)
    without_text += (without_text.empty() ? " without " : ",") + part;
  const char* camera_name =
      a.camera == CameraKind::kRender ? "render" : "bearing";
  char start_text[96];
  std::snprintf(start_text, sizeof(start_text),
                "start offset %.2f m, yaw ±%.0f°", a.start_offset_m,
                a.start_yaw_deg);
  report << "world " << world->name << ", " << DirectionName(a.direction)
         << ", " << a.seeds << (a.seeds == 1 ? " seed " : " seeds ")
         << SeedRange(a.seed_base, a.seeds) << ", camera " << camera_name
         << ", " << start_text << ", change " << sim::ChangeLevelName(a.change)
         << " (means over seeds; viewframe error "
         << "over the runs that reached a viewframe, '-' when none did)\n";
  if (by_budget) {
    report << "memory budget: percent of the untrimmed map's exported bytes, "
              "pruned by "
           << sim::PruneMethodName(a.prune);
    if (a.prune == sim::PruneMethod::kValue) {
      report << " (floors per viewframe: homing value "
             << Cell(a.homing_value_floor, "%.3g") << ", branch "
             << a.branch_floor << ", floor share "
             << Cell(a.floor_share, "%.3g") << ")";
    }
    report << "\n";
  }
  report << (by_budget ? "height (budget)" : "  height (trim)")
         << "  viewframes  landmarks  memory [%]  "
            "viewframe error [m]  path error [m]  goal error [m]  "
            "progress [%]  lost frames  goal reached (0.5 m)  "
            "(0.25 m)\n";
  nlohmann::ordered_json json_rows = nlohmann::ordered_json::array();
  for (const Row& row : rows) {
    const double height = Mean(row.runs, Height);
    const std::string height_trim =
        Cell(height, "%.4g") + " (" + RowLabel(row) + ")";
    char line[320];
    std::snprintf(
        line, sizeof(line),
        "%15s  %10s  %9s  %10s  %19s  %14s  %14s  %12s  %11s  %17d/%d  "
        "%6d/%d\n",
        height_trim.c_str(), Cell(Mean(row.runs, Viewframes), "%.4g").c_str(),
        Cell(Mean(row.runs, Landmarks), "%.0f").c_str(),
        Cell(Mean(row.runs, MemoryPct), "%.1f").c_str(),
        Cell(Mean(row.runs, ViewframeError), "%.3f").c_str(),
        Cell(Mean(row.runs, PathError), "%.3f").c_str(),
        Cell(Mean(row.runs, GoalError), "%.3f").c_str(),
        Cell(100.0 * Mean(row.runs, Progress), "%.0f").c_str(),
        Cell(Mean(row.runs, LostFrames), "%.1f").c_str(), row.reached, a.seeds,
        row.reached_25cm, a.seeds);
    report << line;
    json_rows.push_back({
        {"trim", row.budget_pct ? nlohmann::ordered_json(nullptr)
                                : nlohmann::ordered_json(row.trim)},
        {"budget_pct", row.budget_pct ? nlohmann::ordered_json(*row.budget_pct)
                                      : nlohmann::ordered_json(nullptr)},
        {"prune", row.budget_pct ? sim::PruneMethodName(a.prune) : "levels"},
        {"height", Number(height)},
        {"viewframes", Number(Mean(row.runs, Viewframes))},
        {"landmarks", Number(Mean(row.runs, Landmarks))},
        {"memory_pct", Number(Mean(row.runs, MemoryPct))},
        {"viewframe_error_m", Number(Mean(row.runs, ViewframeError))},
        {"viewframe_error_runs", CountDefined(row.runs, ViewframeError)},
        {"path_error_m", Number(Mean(row.runs, PathError))},
        {"goal_error_m", Number(Mean(row.runs, GoalError))},
        {"success_rate",
         Observed(a, static_cast<double>(row.reached) / a.seeds)},
        {"success_rate_25cm",
         Observed(a, static_cast<double>(row.reached_25cm) / a.seeds)},
        {"predicted_success", Number(Mean(row.runs, PredictedSuccess))},
        {"min_effective_landmarks", Number(Mean(row.runs, MinEffective))},
        {"min_branch_landmarks", Number(Mean(row.runs, MinBranch))},
        {"predicted_time_ratio", Number(Mean(row.runs, PredictedTime))},
        {"progress", Number(Mean(row.runs, Progress))},
        {"lost_frames", Number(Mean(row.runs, LostFrames))},
        {"goal_reached", row.reached},
        {"searched", row.searched},
        {"gave_up", row.gave_up},
        {"blocked", row.blocked},
        {"time_limit", row.time_limit},
        {"runs", row.runs.size()},
        {"repeat_sim_time_s", Number(Mean(row.runs, SimTime))},
        {"repeat_wall_time_s", Number(Mean(row.runs, WallTime))},
        {"teach_drift_deg", Number(Max(row.runs, TeachDrift))},
        {"teach_end_drift_deg", Number(Max(row.runs, TeachEndDrift))},
        {"viewframes_per_m", Number(Mean(row.runs, ViewframesPerM))},
        {"repeat_time_ratio", Number(Mean(row.runs, RepeatTimeRatio))},
        {"collisions", Collisions(row.runs)},
        {"teach_collisions", TeachCollisions(row.runs)},
        {"seed_runs", SeedRuns(row.runs)},
    });
  }
  // The teach's route-frame yaw error against the truth (worst seed), the
  // map's density and the repeat's duration against the teach's.
  report << (by_budget ? "budget" : "  trim")
         << "  teach drift [deg]  viewframes/m  repeat time / teach  "
            "collisions (teach)\n";
  for (const Row& row : rows) {
    char line[160];
    std::snprintf(line, sizeof(line), "%6s  %17s  %12s  %19s  %10d (%d)\n",
                  RowLabel(row).c_str(),
                  Cell(Max(row.runs, TeachDrift), "%.2f").c_str(),
                  Cell(Mean(row.runs, ViewframesPerM), "%.2f").c_str(),
                  Cell(Mean(row.runs, RepeatTimeRatio), "%.2f").c_str(),
                  Collisions(row.runs), TeachCollisions(row.runs));
    report << line;
  }
  const double speedup = wall_s > 0.0 ? sim_time_s / wall_s : 0.0;
  // CPU time as well: on a shared machine the wall clock is the load's.
  const double cpu_s =
      static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  const double cpu_speedup = cpu_s > 0.0 ? sim_time_s / cpu_s : 0.0;
  char line[200];
  std::snprintf(line, sizeof(line),
                "simulated %.1f s (teaching %.1f s) in %.2f s wall: %.0fx real "
                "time (%.2f s CPU: %.0fx)\n",
                sim_time_s, teach_sim_time_s, wall_s, speedup, cpu_s,
                cpu_speedup);
  report << line;
  if (plot) report << "plot " << a.plot << "\n";
  if (a.json) {
    const nlohmann::ordered_json out = {
        {"world", world->name},
        {"direction", DirectionName(a.direction)},
        {"seeds", a.seeds},
        {"seed_base", a.seed_base},
        {"camera", camera_name},
        {"start_offset_m", a.start_offset_m},
        {"start_yaw_deg", a.start_yaw_deg},
        {"change", std::string(sim::ChangeLevelName(a.change))},
        {"without", a.without},
        {"stall_timeout_s", a.stall_timeout_s},
        {"stall_retries", a.stall_retries},
        {"stall_yield_s", a.stall_yield_s},
        {"stall_slide_m", a.stall_slide_m},
        {"people_patience_s", a.people_patience_s},
        {"predict_only", a.predict_only},
        {"homing_value_floor", a.homing_value_floor},
        {"branch_floor", a.branch_floor},
        {"floor_share", a.floor_share},
        {"max_level_cuts", a.max_level_cuts},
        {"rows", json_rows},
        {"sim_time_s", sim_time_s},
        {"teach_sim_time_s", teach_sim_time_s},
        {"wall_time_s", wall_s},
        {"speedup", speedup},
        {"cpu_time_s", cpu_s},
        {"cpu_speedup", cpu_speedup},
    };
    std::cout << out.dump() << "\n";
  }
  return 0;
}

}  // namespace ltnav::server
