# ltnav_db: the SQLite route library. Stores engine types; knows nothing of
# HTTP or drivers.
ltnav_library(NAME db
  SRCS
    database.cc
    internal/guarded_call.cc
    internal/library_sql.cc
    internal/map_codec.cc
    internal/migrations.cc
    route_file.cc
    route_graph.cc
    route_library.cc
    run_logs.cc
    teach_checkpoints.cc
  PUBLIC_DEPS ltnav::engine
  PRIVATE_DEPS SQLiteCpp sqlite3)
