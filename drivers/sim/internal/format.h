#pragma once

// Private to drivers/sim: how validation messages print numbers.

#include <sstream>
#include <string>

namespace ltnav::drivers::sim::internal {

// A number as an error message shows it: "-0.2", "1e+06".
inline std::string FormatNumber(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

}  // namespace ltnav::drivers::sim::internal
