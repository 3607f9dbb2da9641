#include "tests/support/source_dir.h"

namespace ltnav::test {

const std::string& SourceDir() {
  static const std::string dir = LTNAV_SOURCE_DIR;
  return dir;
}

}  // namespace ltnav::test
