#include "server/cli/cli.h"

#include <functional>
#include <iostream>

#include "engine/version.h"
#include "server/cli/bench_db.h"
#include "server/cli/bench_ltmap.h"
#include "server/cli/bench_server.h"
#include "server/cli/bench_vision.h"
#include "server/cli/bench_zinf.h"
#include "server/cli/descriptor_stats.h"
#include "server/cli/experiment_command.h"
#include "server/cli/serve_config.h"
#include "server/cli/sim_command.h"
#include "server/cli/vision_command.h"
#include "server/serve_command.h"

namespace ltnav::server {
namespace {

struct Subcommand {
  const char* name;
  const char* summary;
  std::function<int(const std::vector<std::string>&)> run;
};

int Serve(const std::vector<std::string>& args) {
  bool help = false;
  engine::Result<ServeConfig> config = ParseServeArgs(args, help);
  if (help) {
    std::cout << ServeUsage();
    return 0;
  }
  if (!config) {
    std::cerr << JournalPrefix(LogLevel::kError)
              << "ltnav serve: " << config.error().message << "\n";
    return 2;
  }
  return RunServe(*config);
}

// `ltnav bench <name> ...`: a new benchmark adds a line here.
const std::vector<Subcommand>& Benchmarks() {
  static const std::vector<Subcommand> benchmarks = {
      {"vision", "vision pipeline on ring images, per-stage times",
       RunBenchVision},
      {"zinf", "Z-infinity estimator on a bearing benchmark file",
       RunBenchZinf},
      {"ltmap", "LT-map memory, insertion, pruning and fidelity", BenchLtMap},
      {"db", "route library save, load, list and file size", BenchDb},
      {"server", "REST and WebSocket load on the served simulator",
       BenchServer},
      {"descriptors", "BRISK match distances: real images vs the simulator",
       RunDescriptorStats},
  };
  return benchmarks;
}

std::string BenchUsage() {
  std::string out =
      "usage: ltnav bench <benchmark> [args]\n\n"
      "Runs a benchmark and prints its report; with --json stdout holds only\n"
      "JSON (the report goes to stderr).\n"
      "\nbenchmarks:\n";
  for (const Subcommand& b : Benchmarks()) {
    const std::string name = b.name;
    out += "  " + name +
           std::string(name.size() < 14 ? 14 - name.size() : 1, ' ') +
           b.summary + "\n";
  }
  out += "\n'ltnav bench <benchmark> --help' describes a benchmark.\n";
  return out;
}

int Bench(const std::vector<std::string>& args) {
  if (args.empty()) {
    std::cerr << BenchUsage();
    return 2;
  }
  if (args[0] == "--help" || args[0] == "-h") {
    std::cout << BenchUsage();
    return 0;
  }
  for (const Subcommand& b : Benchmarks()) {
    if (args[0] == b.name) {
      return b.run(std::vector<std::string>(args.begin() + 1, args.end()));
    }
  }
  std::cerr << "ltnav bench: unknown benchmark '" << args[0] << "'\n\n"
            << BenchUsage();
  return 2;
}

// Later subcommands (experiment, sim) add a line here.
const std::vector<Subcommand>& Subcommands() {
  static const std::vector<Subcommand> commands = {
      {"serve", "run the navigation server and dashboard", Serve},
      {"bench", "run a benchmark ('ltnav bench --help' lists them)", Bench},
      {"sim", "drive a simulated world's teach path and record it", RunSim},
      {"vision", "Z-infinity estimate between two camera images", RunVision},
      {"experiment", "teach and repeat a simulated world: the paper's tables",
       RunExperiment},
  };
  return commands;
}

std::string Usage() {
  std::string out =
      "usage: ltnav [--help] [--version] <command> [args]\n\n"
      "ltnav teaches a robot a route with an omnidirectional camera, stores "
      "it\n"
      "as a Landmark-Tree map and drives it again with the Z-infinity motion\n"
      "estimator.\n\ncommands:\n";
  for (const Subcommand& c : Subcommands()) {
    std::string name = c.name;
    out += "  " + name +
           std::string(name.size() < 14 ? 14 - name.size() : 1, ' ') +
           c.summary + "\n";
  }
  out += "\n'ltnav <command> --help' describes a command.\n";
  return out;
}

}  // namespace

int Main(const std::vector<std::string>& args) {
  if (args.empty()) {
    std::cerr << Usage();
    return 2;
  }
  const std::string& first = args[0];
  if (first == "--help" || first == "-h" || first == "help") {
    std::cout << Usage();
    return 0;
  }
  if (first == "--version") {
    std::cout << "ltnav " << kVersion << "\n";
    return 0;
  }
  for (const Subcommand& c : Subcommands()) {
    if (first == c.name) {
      return c.run(std::vector<std::string>(args.begin() + 1, args.end()));
    }
  }
  std::cerr << "ltnav: unknown command '" << first << "'\n\n" << Usage();
  return 2;
}

}  // namespace ltnav::server
