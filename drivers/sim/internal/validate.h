#pragma once

// Private to drivers/sim: the options of a nested struct validate with the
// parent's JSON Pointer before theirs ("/robot" + "/max_linear_mps"); the
// message keeps the field's own name, as the world file and the flags say it.

#include <string>
#include <utility>

#include "engine/common/result.h"
#include "engine/common/validate.h"

namespace ltnav::drivers::sim::internal {

inline engine::Status UnderPointer(const std::string& prefix,
                                   engine::Status status) {
  if (status || prefix.empty()) return status;
  engine::Error error = status.error();
  error.pointer = prefix + error.pointer;
  return error;
}

}  // namespace ltnav::drivers::sim::internal
