#include "db/database.h"

#include <SQLiteCpp/SQLiteCpp.h>
#include <sqlite3.h>

#include <utility>

#include "db/internal/migrations.h"

namespace ltnav::db {
namespace {

using engine::Error;
using engine::ErrorCode;
using engine::Result;

// Writers wait this long for a lock held by another connection before
// reporting kUnavailable.
constexpr int kBusyTimeoutMs = 5000;

}  // namespace

Database::Database(std::unique_ptr<SQLite::Database> connection,
                   std::string path)
    : connection_(std::move(connection)), path_(std::move(path)) {}

Database::~Database() = default;

int Database::LatestSchemaVersion() {
  return internal::Migrations().empty() ? 0
                                        : internal::Migrations().back().version;
}

Result<std::unique_ptr<Database>> Database::Open(const std::string& path) {
  return Open(path, OpenOptions{});
}

Result<std::unique_ptr<Database>> Database::Open(const std::string& path,
                                                 const OpenOptions& options) {
  // SQLiteCpp reports through exceptions; they stop here (db/README.md).
  try {
    auto connection = std::make_unique<SQLite::Database>(
        path, options.read_only ? SQLite::OPEN_READONLY
                                : SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    connection->setBusyTimeout(kBusyTimeoutMs);
    connection->exec("PRAGMA foreign_keys = ON");
    std::unique_ptr<Database> db(new Database(std::move(connection), path));
    SQLite::Database& c = *db->connection_;

    // Reading the header is what detects a file that is not a database.
    const int version = c.execAndGet("PRAGMA user_version").getInt();
    if (version > LatestSchemaVersion()) {
      return Error{ErrorCode::kFailedPrecondition,
                   "database " + path + " has schema version " +
                       std::to_string(version) + ", newer than " +
                       std::to_string(LatestSchemaVersion()) +
                       " that this build knows",
                   {}};
    }
    db->info_.read_only = options.read_only;
    if (options.read_only) {
      if (version < LatestSchemaVersion()) {
        return Error{ErrorCode::kFailedPrecondition,
                     "database " + path +
                         " is opened read-only but has schema "
                         "version " +
                         std::to_string(version) + ", older than " +
                         std::to_string(LatestSchemaVersion()) +
                         "; open it writable once to migrate it",
                     {}};
      }
      db->info_.journal_mode = c.execAndGet("PRAGMA journal_mode").getString();
    } else {
      db->info_.journal_mode =
          c.execAndGet("PRAGMA journal_mode = WAL").getString();
      c.exec("PRAGMA synchronous = FULL");
    }

    db->info_.integrity = c.execAndGet("PRAGMA quick_check").getString();
    if (db->info_.integrity != "ok") {
      return Error{ErrorCode::kFailedPrecondition,
                   "database " + path +
                       " failed its integrity check: " + db->info_.integrity,
                   {}};
    }

    for (const internal::Migration& m : internal::Migrations()) {
      if (m.version <= version) continue;
      SQLite::Transaction transaction(c);
      c.exec(m.sql);
      c.exec("PRAGMA user_version = " + std::to_string(m.version));
      transaction.commit();
    }
    db->info_.schema_version = c.execAndGet("PRAGMA user_version").getInt();
    return db;
  } catch (const SQLite::Exception& e) {
    const int code = e.getErrorCode();
    const ErrorCode error_code = (code == SQLITE_BUSY || code == SQLITE_LOCKED)
                                     ? ErrorCode::kUnavailable
                                     : ErrorCode::kFailedPrecondition;
    return Error{
        error_code, "cannot open database " + path + ": " + e.what(), {}};
  }
}

engine::Status Database::Checkpoint() {
  try {
    SQLite::Statement q(*connection_, "PRAGMA wal_checkpoint(TRUNCATE)");
    // One row: busy (1 when it could not complete), log pages, checkpointed.
    if (q.executeStep() && q.getColumn(0).getInt() != 0) {
      return engine::Unavailable("checkpoint of " + path_ +
                                 " blocked by another connection");
    }
    return engine::OkStatus();
  } catch (const SQLite::Exception& e) {
    return Error{ErrorCode::kFailedPrecondition,
                 "cannot checkpoint " + path_ + ": " + e.what(),
                 {}};
  }
}

}  // namespace ltnav::db
