// `ltnav bench ltmap [--json]`: fidelity of the LT-map on the synthetic
// route (alive-rule comparison, level distances, prune preview) and memory
// and timing on a 1,000-viewframe, ~300,000-landmark map. Prints; asserts
// nothing. Timings are medians of kRepeats runs (the machine is shared).

#include "server/cli/bench_ltmap.h"

#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/synthetic_route.h"
#include "server/cli/flags.h"

namespace ltnav::server {
namespace {

using engine::LtMap;
using engine::MemoryUsage;
using engine::RouteFidelity;
using engine::SyntheticRoute;
using engine::SyntheticRouteOptions;

constexpr int kRepeats = 5;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double Mean(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return v.empty() ? 0.0 : sum / static_cast<double>(v.size());
}

int64_t HeapInUseBytes() {
  const struct mallinfo2 info = mallinfo2();
  return static_cast<int64_t>(info.uordblks + info.hblkhd);
}

double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now() - start)
      .count();
}

// The route the fidelity tests use
// (tests/engine/ltmap/lt_map_fidelity_test.cc).
SyntheticRouteOptions FidelityRoute() { return SyntheticRouteOptions{}; }

// Long and dense: ~1,000 viewframes, ~300,000 stored landmarks.
SyntheticRouteOptions LargeRoute() {
  SyntheticRouteOptions o;
  o.length_m = 2000.0;
  o.step_m = 0.1;
  o.landmark_count = 100000;
  o.min_distance_m = 0.3;
  o.max_distance_m = 20.0;
  o.wiggle_period_m = 80.0;
  o.delta_t_threshold = 5e-4;
  o.seed = 2;
  return o;
}

struct Rule {
  const char* name;
  double alive_fraction;
  bool rehome;
  bool needs_parent;
};

struct Figures {
  double bytes_per_landmark = 0;
  double heap_bytes_per_landmark = 0;
  double insert_us_per_landmark = 0;
  double prune_level_ms = 0;
  double prune_budget_ms = 0;
  double prune_budget_exact_ms = 0;
  double recall_median = 0;
  double precision_median = 0;
};

void PrintFidelity(std::FILE* out, Figures& figures) {
  const SyntheticRoute route = engine::MakeSyntheticRoute(FidelityRoute());
  std::fprintf(out, "synthetic route: %zu viewframes, %zu world landmarks\n",
               route.viewframes.size(), route.landmarks.size());
  std::fprintf(out, "%-32s %8s %9s %8s %8s %8s %7s\n", "alive rule", "recall",
               "precision", "mean rec", "mean pre", "stored", "height");
  const Rule rules[] = {
      {"deepest alive, parent ignored", 0.75, true, false},
      {"alive prefix, any tracked", 0.0, true, true},
      {"alive prefix, 0.5", 0.5, true, true},
      {"alive prefix, 0.5, no rehome", 0.5, false, true},
      {"alive prefix, 0.67", 0.67, true, true},
      {"alive prefix, 0.75 (default)", 0.75, true, true},
      {"alive prefix, 0.75, no rehome", 0.75, false, true},
      {"alive prefix, 0.9", 0.9, true, true},
  };
  for (const Rule& rule : rules) {
    LtMap::Options options;
    options.alive_fraction = rule.alive_fraction;
    options.rehome_tracked = rule.rehome;
    options.alive_needs_alive_parent = rule.needs_parent;
    const engine::Result<LtMap> map =
        engine::TeachSyntheticRoute(route, options);
    if (!map) {
      std::fprintf(out, "%-32s failed: %s\n", rule.name,
                   map.error().message.c_str());
      continue;
    }
    const engine::Result<RouteFidelity> f =
        engine::MeasureFidelity(*map, route);
    if (!f) {
      std::fprintf(out, "%-32s failed: %s\n", rule.name,
                   f.error().message.c_str());
      continue;
    }
    const MemoryUsage usage = map->Memory();
    std::fprintf(out, "%-32s %8.3f %9.3f %8.3f %8.3f %8lld %7d\n", rule.name,
                 f->recall_median, f->precision_median, Mean(f->recall),
                 Mean(f->precision),
                 static_cast<long long>(usage.landmark_count), map->height());
    if (rule.alive_fraction == LtMap::Options{}.alive_fraction &&
        rule.rehome == LtMap::Options{}.rehome_tracked &&
        rule.needs_parent == LtMap::Options{}.alive_needs_alive_parent) {
      figures.recall_median = f->recall_median;
      figures.precision_median = f->precision_median;
    }
  }

  const engine::Result<LtMap> map = engine::TeachSyntheticRoute(route, {});
  const engine::Result<RouteFidelity> f = engine::MeasureFidelity(*map, route);
  std::fprintf(out, "\nmean landmark distance per level (default rule):\n");
  for (std::size_t d = 0; d < f->level_landmarks.size(); ++d) {
    std::fprintf(out, "  level %2zu: %6lld landmarks, %8.2f m\n", d,
                 static_cast<long long>(f->level_landmarks[d]),
                 f->level_mean_distance_m[d]);
  }
  std::fprintf(out, "\nprune preview (default rule):\n");
  std::fprintf(out, "  %4s %6s %10s %9s %10s %8s %14s\n", "trim", "height",
               "viewframes", "landmarks", "bytes", "memory%", "min landmarks");
  for (const LtMap::PrunePreviewRow& row : map->PreviewPrune()) {
    std::fprintf(out, "  %4d %6d %10lld %9lld %10lld %8.1f %14lld\n", row.trim,
                 row.height, static_cast<long long>(row.viewframe_count),
                 static_cast<long long>(row.landmark_count),
                 static_cast<long long>(row.bytes), row.memory_percent,
                 static_cast<long long>(row.min_viewframe_landmarks));
  }
}

void PrintLarge(std::FILE* out, Figures& figures) {
  const SyntheticRoute route = engine::MakeSyntheticRoute(LargeRoute());
  int64_t tracked_total = 0;
  for (const auto& v : route.viewframes) {
    tracked_total += static_cast<int64_t>(v.tracked.size());
  }
  std::fprintf(
      out, "\nlarge route: %zu viewframes, %lld tracked landmarks handed in\n",
      route.viewframes.size(), static_cast<long long>(tracked_total));

  std::vector<double> insert_us;
  int64_t heap_growth = 0;
  int64_t teach_heap_growth = 0;  // with the teach-time track ids
  LtMap kept = *LtMap::Create({});
  for (int r = 0; r < kRepeats; ++r) {
    const int64_t heap_before = HeapInUseBytes();
    LtMap map = *LtMap::Create({});
    double insert_ms = 0;
    for (const auto& v : route.viewframes) {
      const auto start = std::chrono::steady_clock::now();
      const engine::Status added =
          map.AddViewframe(v.tracked, v.position_in_route);
      insert_ms += MillisecondsSince(start);
      if (!added)
        std::fprintf(out, "insertion failed: %s\n",
                     added.error().message.c_str());
    }
    teach_heap_growth = HeapInUseBytes() - heap_before;
    map.FinishTeach();
    heap_growth = HeapInUseBytes() - heap_before;
    insert_us.push_back(1000.0 * insert_ms /
                        static_cast<double>(map.Memory().landmark_count));
    if (r == kRepeats - 1) kept = std::move(map);
  }
  const MemoryUsage usage = kept.Memory();
  figures.bytes_per_landmark = static_cast<double>(usage.total_bytes()) /
                               static_cast<double>(usage.landmark_count);
  figures.heap_bytes_per_landmark = static_cast<double>(heap_growth) /
                                    static_cast<double>(usage.landmark_count);
  figures.insert_us_per_landmark = Median(insert_us);
  std::fprintf(
      out,
      "map: %lld landmarks, %lld nodes, %lld viewframes, height %d, %lld "
      "bytes\n",
      static_cast<long long>(usage.landmark_count),
      static_cast<long long>(usage.node_count),
      static_cast<long long>(usage.viewframe_count), kept.height(),
      static_cast<long long>(usage.total_bytes()));
  std::fprintf(out, "bytes per landmark: accounting %.2f, heap growth %.2f\n",
               figures.bytes_per_landmark, figures.heap_bytes_per_landmark);
  std::fprintf(out, "heap growth per landmark before FinishTeach: %.2f\n",
               static_cast<double>(teach_heap_growth) /
                   static_cast<double>(usage.landmark_count));
  std::fprintf(
      out,
      "insertion: %.3f us per stored landmark (median of %d, %.3f us per "
      "tracked)\n",
      figures.insert_us_per_landmark, kRepeats,
      figures.insert_us_per_landmark *
          static_cast<double>(usage.landmark_count) /
          static_cast<double>(tracked_total));

  std::vector<double> level_ms, budget_ms, exact_ms;
  int64_t after_level = 0, after_budget = 0, after_exact = 0;
  for (int r = 0; r < kRepeats; ++r) {
    LtMap a = kept;
    auto start = std::chrono::steady_clock::now();
    const engine::Status pruned = a.PruneLevels(1);
    level_ms.push_back(MillisecondsSince(start));
    after_level = a.Memory().total_bytes();
    if (!pruned)
      std::fprintf(out, "prune failed: %s\n", pruned.error().message.c_str());

    LtMap b = kept;
    const int64_t budget = usage.total_bytes() / 2;
    start = std::chrono::steady_clock::now();
    const engine::Status fitted = b.PruneToBudget(budget);
    budget_ms.push_back(MillisecondsSince(start));
    after_budget = b.Memory().total_bytes();
    if (!fitted)
      std::fprintf(out, "budget failed: %s\n", fitted.error().message.c_str());

    LtMap c = kept;
    start = std::chrono::steady_clock::now();
    const engine::Status exact =
        c.PruneToBudget(budget, LtMap::PruneMode::kExact);
    exact_ms.push_back(MillisecondsSince(start));
    after_exact = c.Memory().total_bytes();
    if (!exact)
      std::fprintf(out, "exact budget failed: %s\n",
                   exact.error().message.c_str());
  }
  figures.prune_budget_exact_ms = Median(exact_ms);
  figures.prune_level_ms = Median(level_ms);
  figures.prune_budget_ms = Median(budget_ms);
  std::fprintf(out,
               "prune one level: %.3f ms (median of %d), %lld -> %lld bytes\n",
               figures.prune_level_ms, kRepeats,
               static_cast<long long>(usage.total_bytes()),
               static_cast<long long>(after_level));
  std::fprintf(
      out,
      "PruneToBudget 50%% whole levels: %.3f ms (median of %d), %lld bytes "
      "(budget %lld)\n",
      figures.prune_budget_ms, kRepeats, static_cast<long long>(after_budget),
      static_cast<long long>(usage.total_bytes() / 2));
  std::fprintf(
      out,
      "PruneToBudget 50%% exact: %.3f ms (median of %d), %lld bytes (budget "
      "%lld)\n",
      figures.prune_budget_exact_ms, kRepeats,
      static_cast<long long>(after_exact),
      static_cast<long long>(usage.total_bytes() / 2));
}

}  // namespace

int BenchLtMap(const std::vector<std::string>& args) {
  bool json = false;
  bool quick = false;
  Flags flags(
      "ltnav bench ltmap",
      "usage: ltnav bench ltmap [--json] [--quick]\n"
      "LT-map fidelity on the synthetic route, memory and timing\n"
      "on a 1,000-viewframe map; --json prints one JSON object on\n"
      "stdout (the text report on stderr); --quick skips the large map.\n");
  flags.Switch("--json", json);
  flags.Switch("--quick", quick);
  if (const std::optional<int> code = flags.Parse(args)) return *code;
  // With --json, stdout holds the JSON object only.
  std::FILE* out = json ? stderr : stdout;
  Figures figures;
  PrintFidelity(out, figures);
  if (!quick) PrintLarge(out, figures);
  if (json) {
    std::printf(
        "{\"bytes_per_landmark\": %.3f, \"heap_bytes_per_landmark\": %.3f, "
        "\"insert_us_per_landmark\": %.4f, \"prune_level_ms\": %.4f, "
        "\"prune_budget_ms\": %.4f, \"prune_budget_exact_ms\": %.4f, "
        "\"recall_median\": %.4f, \"precision_median\": %.4f}\n",
        figures.bytes_per_landmark, figures.heap_bytes_per_landmark,
        figures.insert_us_per_landmark, figures.prune_level_ms,
        figures.prune_budget_ms, figures.prune_budget_exact_ms,
        figures.recall_median, figures.precision_median);
  }
  return 0;
}

}  // namespace ltnav::server
