#include "server/source_tree.h"

namespace ltnav::server {

std::filesystem::path SourceTreeDir() { return LTNAV_SOURCE_DIR; }

}  // namespace ltnav::server
