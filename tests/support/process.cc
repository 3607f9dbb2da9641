#include "tests/support/process.h"

namespace ltnav::test {

std::string LtnavBinary() { return LTNAV_BINARY; }

}  // namespace ltnav::test
