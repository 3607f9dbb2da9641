#include "db/internal/migrations.h"

namespace ltnav::db::internal {
namespace {

constexpr Migration kMigrations[] = {
    {1, "meta", R"sql(
CREATE TABLE meta (
  key   TEXT PRIMARY KEY NOT NULL,
  value TEXT NOT NULL
) STRICT;
INSERT INTO meta (key, value) VALUES ('created_by', 'ltnav');
)sql"},
};

}  // namespace

std::span<const Migration> Migrations() { return kMigrations; }

}  // namespace ltnav::db::internal
