#pragma once

// Builds the hardware robot base a BaseSpec names. The simulated base is
// built by the composition root, which owns the simulator it drives.

#include <memory>

#include "drivers/base.h"
#include "drivers/base_spec.h"
#include "drivers/clock.h"

namespace ltnav::drivers {

// A started base for kP2os or kUdp (its thread runs and it connects in the
// background); kInvalidArgument for kSim or bad options. `clock` must
// outlive the base.
engine::Result<std::unique_ptr<RobotBase>> StartHardwareBase(
    const BaseSpec& spec, const Clock& clock);

}  // namespace ltnav::drivers
