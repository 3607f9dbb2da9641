#pragma once

// The shared, never-committed data sets (../shared/data relative to the
// repository root). Tests that need them call GTEST_SKIP with a plain message
// when the folder is absent.

#include <filesystem>
#include <string>

#include "tests/support/source_dir.h"

namespace ltnav::test {

// The catadioptric sample images (see ../shared/data/.../SOURCE.md).
inline std::filesystem::path CatadioptricSamplesDir() {
  return std::filesystem::path(SourceDir()) / ".." / "shared" / "data" /
         "ocamcalib-catadioptric-samples";
}

inline bool HaveCatadioptricSamples() {
  return std::filesystem::is_directory(CatadioptricSamplesDir());
}

inline constexpr const char* kNoSamplesMessage =
    "../shared/data/ocamcalib-catadioptric-samples not found: the real-image "
    "test needs the shared sample images, which are not in the repository";

}  // namespace ltnav::test
