#include "server/cli/experiment_command.h"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "drivers/opencv_camera/route_plot.h"
#include "drivers/sim/experiment.h"
#include "drivers/sim/world.h"
#include "engine/common/result.h"
#include "server/serve_command.h"

namespace ltnav::server {
namespace {

namespace sim = drivers::sim;

constexpr int kMaxSeeds = 1000;
constexpr int kMaxTrim = 64;

struct ExperimentArgs {
  std::string world;
  std::vector<int> trims;  // levels cut; empty: every level of the map
  engine::RepeatDirection direction = engine::RepeatDirection::kForward;
  int seeds = 1;
  bool json = false;
  std::string plot;
};

// "0,1,2" or "0,-1,-2": the paper writes trims negative; both mean levels
// cut.
engine::Result<std::vector<int>> ParseTrims(const std::string& text) {
  const auto bad = [&] {
    return engine::InvalidArgument(
        "--trims must be a comma-separated list of integers in [-" +
        std::to_string(kMaxTrim) + ", " + std::to_string(kMaxTrim) +
        "] such as 0,1,2 or 0,-2, got '" + text + "'");
  };
  std::vector<int> trims;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || end != item.c_str() + item.size() ||
        std::labs(v) > kMaxTrim) {
      return bad();
    }
    trims.push_back(static_cast<int>(std::labs(v)));
  }
  if (trims.empty() || text.back() == ',') return bad();
  return trims;
}

engine::Result<ExperimentArgs> ParseExperimentArgs(
    const std::vector<std::string>& args, bool& help) {
  ExperimentArgs out;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& flag = args[i];
    if (flag == "--help" || flag == "-h") {
      help = true;
      return out;
    }
    if (flag == "--json") {
      out.json = true;
      continue;
    }
    if (flag != "--world" && flag != "--trims" && flag != "--direction" &&
        flag != "--seeds" && flag != "--plot") {
      return engine::InvalidArgument("unknown flag " + flag);
    }
    if (i + 1 >= args.size())
      return engine::InvalidArgument(flag + " needs a value");
    const std::string& value = args[++i];
    if (flag == "--world") {
      if (value.empty())
        return engine::InvalidArgument("--world must not be empty");
      out.world = value;
    } else if (flag == "--trims") {
      engine::Result<std::vector<int>> trims = ParseTrims(value);
      if (!trims) return trims.error();
      out.trims = std::move(trims).value();
    } else if (flag == "--direction") {
      if (value == "forward") {
        out.direction = engine::RepeatDirection::kForward;
      } else if (value == "reverse") {
        out.direction = engine::RepeatDirection::kReverse;
      } else {
        return engine::InvalidArgument(
            "--direction must be forward or reverse, got '" + value + "'");
      }
    } else if (flag == "--seeds") {
      char* end = nullptr;
      const long v = std::strtol(value.c_str(), &end, 10);
      if (value.empty() || end != value.c_str() + value.size() || v < 1 ||
          v > kMaxSeeds) {
        return engine::InvalidArgument("--seeds must be an integer in [1, " +
                                       std::to_string(kMaxSeeds) + "], got '" +
                                       value + "'");
      }
      out.seeds = static_cast<int>(v);
    } else if (flag == "--plot") {
      const std::string ext = ".png";
      if (value.size() <= ext.size() ||
          value.compare(value.size() - ext.size(), ext.size(), ext) != 0) {
        return engine::InvalidArgument("--plot must name a .png file, got '" +
                                       value + "'");
      }
      out.plot = value;
    }
  }
  if (!help && out.world.empty())
    return engine::InvalidArgument("--world is required");
  return out;
}

const char* DirectionName(engine::RepeatDirection d) {
  return d == engine::RepeatDirection::kForward ? "forward" : "reverse";
}

// One table row: the runs of one trim level over the seeds.
struct Row {
  int trim = 0;
  std::vector<sim::RepeatRun> runs;  // the seeds whose map had the level
  int reached = 0;
  int searched = 0;  // runs that drove the search pattern
  int gave_up = 0;   // runs whose search found nothing: a clean stop
};

double Mean(const std::vector<sim::RepeatRun>& runs,
            double (*field)(const sim::RepeatRun&)) {
  if (runs.empty()) return std::nan("");
  double sum = 0.0;
  for (const sim::RepeatRun& r : runs) sum += field(r);
  return sum / static_cast<double>(runs.size());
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

// The paper writes trims negative: "8 (-2)". (snprintf: g++ 12 warns
// falsely on "-" + std::to_string.)
std::string TrimLabel(int trim) {
  char text[16];
  std::snprintf(text, sizeof(text), trim == 0 ? "%d" : "-%d", trim);
  return text;
}

double Height(const sim::RepeatRun& r) { return r.height; }
double Viewframes(const sim::RepeatRun& r) { return r.viewframes; }
double Landmarks(const sim::RepeatRun& r) {
  return static_cast<double>(r.landmarks);
}
double MemoryPct(const sim::RepeatRun& r) { return r.memory_pct; }
double ViewframeError(const sim::RepeatRun& r) { return r.viewframe_error_m; }
double PathError(const sim::RepeatRun& r) { return r.path_error_m; }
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
  for (int k = 0; k < taught.map.viewframe_count(); ++k) {
    plot.taught_viewframes_m.push_back(
        taught.route.WorldFromRoute(taught.map.viewframe(k).position_in_route));
  }
  for (const sim::RepeatRun& r : runs) {
    char label[96];
    std::snprintf(label, sizeof(label), "repeat, height %d (%s): %s", r.height,
                  TrimLabel(r.trim).c_str(),
                  r.goal_reached ? "goal reached" : "goal NOT reached");
    plot.series.push_back(
        {label, r.repeat_path_in_world, r.viewframes_in_world});
  }
  return plot;
}

}  // namespace

std::string ExperimentUsage() {
  return "usage: ltnav experiment --world NAME|FILE [--trims 0,1,2,...]\n"
         "                        [--direction forward|reverse] [--seeds N] "
         "[--json]\n"
         "                        [--plot FILE.png]\n\n"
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
         "  --direction D           forward: from the start along the route;\n"
         "                          reverse: from its end home to the origin "
         "(default\n"
         "                          forward)\n"
         "  --seeds N               seeds 1..N, one teach each (default 1)\n"
         "  --json                  last line: the table as one JSON object\n"
         "  --plot FILE.png         draw seed 1's taught path, viewframes and "
         "repeat\n"
         "                          paths (Fig. 6/7)\n";
}

int RunExperiment(const std::vector<std::string>& args) {
  bool help = false;
  engine::Result<ExperimentArgs> parsed = ParseExperimentArgs(args, help);
  if (help) {
    std::cout << ExperimentUsage();
    return 0;
  }
  if (!parsed) {
    std::cerr << "ltnav experiment: " << parsed.error().message << "\n";
    return 2;
  }
  const ExperimentArgs& a = *parsed;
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
  const sim::ExperimentOptions options;
  std::vector<Row> rows;
  const auto row_for = [&](int trim) -> Row& {
    for (Row& r : rows) {
      if (r.trim == trim) return r;
    }
    rows.push_back(Row{trim, {}, 0, 0, 0});
    return rows.back();
  };
  for (int trim : a.trims) row_for(trim);
  double sim_time_s = 0.0;
  double teach_sim_time_s = 0.0;
  std::optional<drivers::RoutePlot> plot;
  for (int seed = 1; seed <= a.seeds; ++seed) {
    engine::Result<sim::TeachRun> taught =
        sim::Teach(*world, static_cast<uint64_t>(seed), options);
    if (!taught) {
      std::cerr << "ltnav experiment: seed " << seed << ": "
                << taught.error().message << "\n";
      return 1;
    }
    sim_time_s += taught->sim_time_s;
    teach_sim_time_s += taught->sim_time_s;
    std::vector<int> trims = a.trims;
    if (trims.empty()) {
      for (int t = 0; t < taught->map.height(); ++t) trims.push_back(t);
    }
    std::vector<sim::RepeatRun> seed_runs;
    std::cerr << "seed " << seed << ": taught " << taught->map.viewframe_count()
              << " viewframes, height " << taught->map.height() << " in "
              << Cell(taught->sim_time_s, "%.1f") << " s simulated\n";
    for (int trim : trims) {
      Row& row = row_for(trim);
      if (trim >= taught->map.height()) {
        std::cerr << "seed " << seed << ": trim " << TrimLabel(trim)
                  << " skipped: the map has only " << taught->map.height()
                  << " levels (counted as goal not reached)\n";
        continue;
      }
      // The repeat's own noise: not the teach run's stream.
      engine::Result<sim::RepeatRun> run =
          sim::Repeat(*world, *taught, trim, a.direction,
                      static_cast<uint64_t>(seed) + 1000, options);
      if (!run) {
        std::cerr << "ltnav experiment: seed " << seed << ", trim " << trim
                  << ": " << run.error().message << "\n";
        return 1;
      }
      sim_time_s += run->sim_time_s;
      row.reached += run->goal_reached ? 1 : 0;
      row.searched += run->searched ? 1 : 0;
      row.gave_up += run->final_mode == engine::RepeatMode::kGaveUp ? 1 : 0;
      std::cerr << "seed " << seed << ": trim " << TrimLabel(trim) << " "
                << (run->goal_reached ? "goal reached" : "goal NOT reached")
                << " (" << engine::RepeatModeName(run->final_mode)
                << (run->goal_announced && !run->goal_reached
                        ? ", announced but " + Cell(run->goal_error_m, "%.2f") +
                              " m away"
                        : "")
                << ", " << Cell(run->sim_time_s, "%.1f") << " s simulated)\n";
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

  std::cout << "world " << world->name << ", " << DirectionName(a.direction)
            << ", " << a.seeds << (a.seeds == 1 ? " seed" : " seeds")
            << " (means over seeds)\n";
  std::cout << "height (trim)  viewframes  landmarks  memory [%]  "
               "viewframe error [m]  path error [m]  goal reached\n";
  nlohmann::ordered_json json_rows = nlohmann::ordered_json::array();
  for (const Row& row : rows) {
    const double height = Mean(row.runs, Height);
    const std::string height_trim =
        Cell(height, "%.4g") + " (" + TrimLabel(row.trim) + ")";
    char line[256];
    std::snprintf(
        line, sizeof(line), "%13s  %10s  %9s  %10s  %19s  %14s  %9d/%d\n",
        height_trim.c_str(), Cell(Mean(row.runs, Viewframes), "%.4g").c_str(),
        Cell(Mean(row.runs, Landmarks), "%.0f").c_str(),
        Cell(Mean(row.runs, MemoryPct), "%.1f").c_str(),
        Cell(Mean(row.runs, ViewframeError), "%.3f").c_str(),
        Cell(Mean(row.runs, PathError), "%.3f").c_str(), row.reached, a.seeds);
    std::cout << line;
    json_rows.push_back({
        {"trim", row.trim},
        {"height", Number(height)},
        {"viewframes", Number(Mean(row.runs, Viewframes))},
        {"landmarks", Number(Mean(row.runs, Landmarks))},
        {"memory_pct", Number(Mean(row.runs, MemoryPct))},
        {"viewframe_error_m", Number(Mean(row.runs, ViewframeError))},
        {"path_error_m", Number(Mean(row.runs, PathError))},
        {"success_rate", static_cast<double>(row.reached) / a.seeds},
        {"goal_reached", row.reached},
        {"searched", row.searched},
        {"gave_up", row.gave_up},
        {"runs", row.runs.size()},
        {"repeat_sim_time_s", Number(Mean(row.runs, SimTime))},
        {"repeat_wall_time_s", Number(Mean(row.runs, WallTime))},
    });
  }
  const double speedup = wall_s > 0.0 ? sim_time_s / wall_s : 0.0;
  char line[160];
  std::snprintf(line, sizeof(line),
                "simulated %.1f s (teaching %.1f s) in %.2f s wall: %.0fx real "
                "time\n",
                sim_time_s, teach_sim_time_s, wall_s, speedup);
  std::cout << line;
  if (plot) std::cout << "plot " << a.plot << "\n";
  if (a.json) {
    const nlohmann::ordered_json out = {
        {"world", world->name},     {"direction", DirectionName(a.direction)},
        {"seeds", a.seeds},         {"rows", json_rows},
        {"sim_time_s", sim_time_s}, {"teach_sim_time_s", teach_sim_time_s},
        {"wall_time_s", wall_s},    {"speedup", speedup},
    };
    std::cout << out.dump() << "\n";
  }
  return 0;
}

}  // namespace ltnav::server
