#include "db/internal/guarded_call.h"

#include <sqlite3.h>

namespace ltnav::db::internal {

engine::Error FromSqlite(const SQLite::Exception& e, const std::string& doing) {
  const int code = e.getErrorCode() & 0xff;
  std::string message = "cannot " + doing + ": ";
  switch (code) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return engine::Unavailable(message + "the database is busy (" + e.what() +
                                 "); retry later");
    case SQLITE_FULL:
      return engine::FailedPrecondition(message +
                                        "the disk or database is full (" +
                                        e.what() + "); nothing was changed");
    case SQLITE_READONLY:
      return engine::FailedPrecondition(message +
                                        "the database is read-only (" +
                                        e.what() + "); nothing was changed");
    case SQLITE_IOERR:
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
    case SQLITE_CANTOPEN:
      return engine::FailedPrecondition(message + e.what());
    default:
      return engine::Internal(message + e.what());
  }
}

}  // namespace ltnav::db::internal
