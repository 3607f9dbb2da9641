#pragma once

#include <span>

namespace ltnav::db::internal {

// Migration i (1-based) moves the schema from version i-1 to i. Never edit a
// released migration: append a new one.
struct Migration {
  int version;
  const char* name;
  const char* sql;
};

std::span<const Migration> Migrations();

}  // namespace ltnav::db::internal
