#include "server/check_stop.h"

#include <atomic>
#include <cstdio>
#include <string>
#include <thread>

#include "engine/common/check.h"

namespace ltnav::server {
namespace {

std::atomic<drivers::RobotBase*> g_base{nullptr};
std::atomic<std::chrono::milliseconds::rep> g_grace_ms{0};

// May run on any thread, possibly one holding a lock of the base's caller;
// EmergencyStop() is the base's thread-safe entry and takes only its own.
void StopTheBase(const std::string& /*message*/) {
  drivers::RobotBase* base = g_base.load();
  if (base == nullptr) return;
  base->EmergencyStop();
  std::fprintf(stderr,
               "ltnav: check failed; emergency stop engaged, aborting\n");
  std::fflush(stderr);
  std::this_thread::sleep_for(std::chrono::milliseconds(g_grace_ms.load()));
}

}  // namespace

CheckFailureStop::CheckFailureStop(drivers::RobotBase& base,
                                   std::chrono::milliseconds grace) {
  g_grace_ms = grace.count();
  g_base = &base;
  engine::SetCheckFailureHandler(&StopTheBase);
}

CheckFailureStop::~CheckFailureStop() {
  engine::SetCheckFailureHandler(nullptr);
  g_base = nullptr;
}

}  // namespace ltnav::server
