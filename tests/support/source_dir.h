#pragma once

#include <string>

namespace ltnav::test {

// The repository root the tests were built from (the checkout, not the build
// tree). Only source_dir.cc sees the path, so every other test file compiles
// the same in every checkout and shares a compiler cache between them.
const std::string& SourceDir();

}  // namespace ltnav::test
