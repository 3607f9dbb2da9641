#pragma once

// The embedded SQLite file of the route library (db/README.md): opened once by
// the server, in WAL mode with foreign keys on, migrated to the newest schema
// on open. The route-library API builds on this connection.

#include <memory>
#include <string>

#include "engine/common/result.h"

namespace SQLite {
class Database;
}  // namespace SQLite

namespace ltnav::db {

// One connection. Thread-compatible: one thread at a time. In the server every
// use goes through runtime::LibraryService::Run, which holds its mutex.
class Database {
 public:
  struct Info {
    int schema_version = 0;    // PRAGMA user_version after migration
    std::string journal_mode;  // "wal" unless the file system refused it
    std::string integrity;     // "ok", or the first problem reported
    bool read_only = false;    // opened with OpenOptions::read_only
  };

  // Opens or creates the file at `path` (its folder must exist), applies the
  // pending migrations in one transaction each and runs a quick integrity
  // check. A file that is not a database, or has a schema newer than this
  // build knows, fails with kFailedPrecondition and is left untouched.
  static engine::Result<std::unique_ptr<Database>> Open(
      const std::string& path);

  struct OpenOptions {
    // SQLITE_OPEN_READONLY: nothing is ever written (no migration, no
    // journal-mode change), e.g. a library on a read-only medium or one
    // being inspected. Every write then fails with kFailedPrecondition
    // saying "read-only"; opening a file of an older schema fails the same
    // way, since it would need a migration. The file must exist.
    bool read_only = false;
  };
  static engine::Result<std::unique_ptr<Database>> Open(
      const std::string& path, const OpenOptions& options);

  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  const Info& info() const { return info_; }
  const std::string& path() const { return path_; }

  // Copies every committed page of the write-ahead log into the database
  // file and truncates the log (PRAGMA wal_checkpoint(TRUNCATE)), so the
  // file alone holds the data. kUnavailable when a reader or writer on
  // another connection keeps it from completing.
  engine::Status Checkpoint();

  // The open connection, for the route library in this folder and for tests
  // that need raw SQL. Owned by this object.
  SQLite::Database& connection() { return *connection_; }

  // The newest schema version this build can migrate to.
  static int LatestSchemaVersion();

 private:
  Database(std::unique_ptr<SQLite::Database> connection, std::string path);

  std::unique_ptr<SQLite::Database> connection_;
  std::string path_;
  Info info_;
};

}  // namespace ltnav::db
