#pragma once

// The simulator's time as a drivers::Clock, for tests that run a robot loop
// on the simulator. Read on the loop thread only (the simulator advances
// there).

#include "drivers/clock.h"
#include "drivers/sim/simulator.h"

namespace ltnav::test {

class SimTimeClock final : public drivers::Clock {
 public:
  explicit SimTimeClock(const drivers::sim::Simulator& simulator)
      : simulator_(simulator) {}
  engine::Timestamp Now() const override { return simulator_.now(); }

 private:
  const drivers::sim::Simulator& simulator_;
};

}  // namespace ltnav::test
