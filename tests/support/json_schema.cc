#include "tests/support/json_schema.h"

// One `node tests/contract/validator.mjs SCHEMAS --serve` process per test
// binary answers every call over a pipe (a line of JSON each way), so a test
// may validate thousands of messages. Violations read "#/uptime_s: must be
// number (#/properties/uptime_s/type)". Thread-safe (one lock).

#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <mutex>

#include "tests/support/source_dir.h"

namespace ltnav::test {
namespace {

using nlohmann::json;

// The ajv process: a line of JSON in, a line of JSON out.
class Validator {
 public:
  ~Validator() {
    if (to_ != nullptr) std::fclose(to_);
    if (from_ != nullptr) std::fclose(from_);
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }

  std::vector<std::string> Validate(const json& value, const json& schema) {
    std::lock_guard lock(mu_);
    if (!started_) Start();
    if (!error_.empty()) return {error_};
    const std::string line =
        json{{"schema", schema}, {"value", value}}.dump() + "\n";
    if (std::fwrite(line.data(), 1, line.size(), to_) != line.size() ||
        std::fflush(to_) != 0) {
      error_ = "the ajv validator process is gone (write failed)";
      return {error_};
    }
    std::string answer;
    for (int c = std::fgetc(from_); c != EOF && c != '\n';
         c = std::fgetc(from_)) {
      answer += static_cast<char>(c);
    }
    const json parsed = json::parse(answer, nullptr, false);
    if (parsed.is_discarded() || !parsed.contains("errors")) {
      error_ = "the ajv validator answered no result: '" +
               answer.substr(0, 200) + "'";
      return {error_};
    }
    return parsed["errors"].get<std::vector<std::string>>();
  }

 private:
  void Start() {
    started_ = true;
    const std::string contract = SourceDir() + "/tests/contract";
    const std::string script = contract + "/validator.mjs";
    const std::string schemas = SourceDir() + "/proto/schemas";
    if (std::ifstream(contract + "/node_modules/ajv/package.json").fail()) {
      error_ = "ajv is not installed in " + contract +
               "/node_modules: run deploy/setup.sh (npm ci there)";
      return;
    }
    int in[2], out[2];
    if (pipe(in) != 0 || pipe(out) != 0) {
      error_ = "cannot make pipes for the ajv validator";
      return;
    }
    pid_ = fork();
    if (pid_ == 0) {
      dup2(in[0], 0);
      dup2(out[1], 1);
      close(in[0]);
      close(in[1]);
      close(out[0]);
      close(out[1]);
      execlp("node", "node", script.c_str(), schemas.c_str(), "--serve",
             static_cast<char*>(nullptr));
      _exit(127);
    }
    close(in[0]);
    close(out[1]);
    if (pid_ < 0) {
      error_ = "cannot start node for the ajv validator";
      return;
    }
    // A validator that died (no node) must not kill the test with SIGPIPE.
    signal(SIGPIPE, SIG_IGN);
    to_ = fdopen(in[1], "w");
    from_ = fdopen(out[0], "r");
    // The first answer proves it runs (node present, schemas loaded).
    {
      const std::string line =
          json{{"schema", json::object()}, {"value", 1}}.dump() + "\n";
      std::fwrite(line.data(), 1, line.size(), to_);
      std::fflush(to_);
      std::string answer;
      for (int c = std::fgetc(from_); c != EOF && c != '\n';
           c = std::fgetc(from_)) {
        answer += static_cast<char>(c);
      }
      if (answer.empty()) {
        error_ =
            "node " + script + " " + schemas +
            " --serve did not answer (is node installed? run deploy/setup.sh)";
      }
    }
  }

  std::mutex mu_;
  bool started_ = false;
  std::string error_;
  pid_t pid_ = -1;
  FILE* to_ = nullptr;
  FILE* from_ = nullptr;
};

Validator& TheValidator() {
  static Validator validator;
  return validator;
}

}  // namespace

json LoadSchema(const std::string& name) {
  std::ifstream in(SourceDir() + "/proto/schemas/" + name);
  if (!in) return json(json::value_t::discarded);
  return json::parse(in, nullptr, /*allow_exceptions=*/false);
}

std::vector<std::string> ValidateAgainstSchema(const json& value,
                                               const json& schema) {
  if (schema.is_discarded())
    return {"the schema did not load (no such file, or not JSON)"};
  return TheValidator().Validate(value, schema);
}

}  // namespace ltnav::test
