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
    {2, "route_library", R"sql(
-- Places routes connect (docks, work cells). Deleting one a route still
-- names is refused (RESTRICT): routes are expensive to teach again.
CREATE TABLE workspaces (
  id              INTEGER PRIMARY KEY,
  name            TEXT NOT NULL UNIQUE,
  created_unix_ms INTEGER NOT NULL
) STRICT;

-- One taught route. Its map lives in route_versions; current_version names
-- the version loads return (pruning adds one, restoring moves the pointer).
CREATE TABLE routes (
  id                INTEGER PRIMARY KEY,
  name              TEXT NOT NULL,
  from_workspace_id INTEGER REFERENCES workspaces(id) ON DELETE RESTRICT,
  to_workspace_id   INTEGER REFERENCES workspaces(id) ON DELETE RESTRICT,
  created_unix_ms   INTEGER NOT NULL,
  length_m          REAL,  -- NULL when unknown
  current_version   INTEGER NOT NULL
) STRICT;
CREATE INDEX routes_from_workspace ON routes(from_workspace_id);
CREATE INDEX routes_to_workspace ON routes(to_workspace_id);

-- One LT-map of a route: its parameters (LtMap::Options) and statistics,
-- so listing never touches landmarks.
CREATE TABLE route_versions (
  id                       INTEGER PRIMARY KEY,
  route_id                 INTEGER NOT NULL
                             REFERENCES routes(id) ON DELETE CASCADE,
  number                   INTEGER NOT NULL,  -- 1, 2, ... per route
  created_unix_ms          INTEGER NOT NULL,
  origin                   TEXT NOT NULL,     -- "saved", "prune levels=1", ...
  alive_fraction           REAL NOT NULL,
  alive_needs_alive_parent INTEGER NOT NULL,
  rehome_tracked           INTEGER NOT NULL,
  min_homing_landmarks     INTEGER NOT NULL,
  budget_bytes             INTEGER NOT NULL,
  complete                 INTEGER NOT NULL,
  viewframe_count          INTEGER NOT NULL,
  landmark_count           INTEGER NOT NULL,
  node_count               INTEGER NOT NULL,
  map_bytes                INTEGER NOT NULL,  -- LtMap::Memory().total_bytes()
  height                   INTEGER NOT NULL,
  UNIQUE (route_id, number)
) STRICT;

-- The tree: one row per node; its landmarks are landmark_count consecutive
-- 72-byte records of the version's landmark blob, in node order.
CREATE TABLE nodes (
  version_id     INTEGER NOT NULL
                   REFERENCES route_versions(id) ON DELETE CASCADE,
  node_index     INTEGER NOT NULL,
  parent_index   INTEGER NOT NULL,  -- -1 for the root
  landmark_count INTEGER NOT NULL,
  has_track_ids  INTEGER NOT NULL,  -- teach state of an unfinished route
  PRIMARY KEY (version_id, node_index)
) STRICT, WITHOUT ROWID;

-- All landmarks of a version packed in one BLOB (64-byte descriptor, then
-- azimuth and elevation as little-endian float32): the file stays close to
-- the 72-byte payload, with no per-row overhead. track_ids: little-endian
-- uint64 for the nodes with has_track_ids, in node order.
CREATE TABLE landmark_blobs (
  version_id INTEGER PRIMARY KEY
               REFERENCES route_versions(id) ON DELETE CASCADE,
  landmarks  BLOB NOT NULL,
  track_ids  BLOB NOT NULL
) STRICT;

CREATE TABLE viewframes (
  version_id      INTEGER NOT NULL
                    REFERENCES route_versions(id) ON DELETE CASCADE,
  viewframe_index INTEGER NOT NULL,
  end_node        INTEGER NOT NULL,
  merged_count    INTEGER NOT NULL,
  has_position    INTEGER NOT NULL,
  x_m             REAL NOT NULL,
  y_m             REAL NOT NULL,
  z_m             REAL NOT NULL,
  PRIMARY KEY (version_id, viewframe_index)
) STRICT, WITHOUT ROWID;

-- One repeat of a route. A run stays when its version is deleted.
CREATE TABLE run_logs (
  id              INTEGER PRIMARY KEY,
  route_id        INTEGER NOT NULL REFERENCES routes(id) ON DELETE CASCADE,
  version_id      INTEGER REFERENCES route_versions(id) ON DELETE SET NULL,
  direction       TEXT NOT NULL CHECK (direction IN ('forward', 'reverse')),
  trim_levels     INTEGER NOT NULL,
  started_unix_ms INTEGER NOT NULL,
  ended_unix_ms   INTEGER,
  outcome         TEXT NOT NULL,
  metrics_json    TEXT NOT NULL,
  trace           BLOB  -- decimated telemetry, NULL when none
) STRICT;
CREATE INDEX run_logs_route ON run_logs(route_id);
CREATE INDEX run_logs_version ON run_logs(version_id);
)sql"},
    {3, "teach_checkpoints", R"sql(
-- A teach in progress, kept so a power cut or crash mid-teach does not
-- lose the route taught so far: rewritten after every viewframe, so a
-- crash loses at most the last one. The partial map is one route-file blob
-- (db/route_file.h, checksummed); NULL until the first checkpoint. The row
-- goes when the teach is finished (saved as a route) or discarded.
-- AUTOINCREMENT: a finished teach's id is never handed to a later one, so
-- a client holding an old id cannot act on another teach.
CREATE TABLE teach_checkpoints (
  id                       INTEGER PRIMARY KEY AUTOINCREMENT,
  name                     TEXT NOT NULL,
  from_workspace_id        INTEGER REFERENCES workspaces(id) ON DELETE RESTRICT,
  to_workspace_id          INTEGER REFERENCES workspaces(id) ON DELETE RESTRICT,
  length_m                 REAL,  -- NULL when unknown
  alive_fraction           REAL NOT NULL,
  alive_needs_alive_parent INTEGER NOT NULL,
  rehome_tracked           INTEGER NOT NULL,
  min_homing_landmarks     INTEGER NOT NULL,
  budget_bytes             INTEGER NOT NULL,
  started_unix_ms          INTEGER NOT NULL,
  updated_unix_ms          INTEGER NOT NULL,
  viewframe_count          INTEGER NOT NULL,
  landmark_count           INTEGER NOT NULL,
  node_count               INTEGER NOT NULL,
  map_bytes                INTEGER NOT NULL,
  height                   INTEGER NOT NULL,
  map                      BLOB
) STRICT;
)sql"},
};

}  // namespace

std::span<const Migration> Migrations() { return kMigrations; }

}  // namespace ltnav::db::internal
