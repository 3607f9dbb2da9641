#pragma once

namespace ltnav {

// The product version, reported by `ltnav --version` and GET /api/v1/health.
inline constexpr const char kVersion[] = "0.1.0";

}  // namespace ltnav
