#pragma once

// The one way the route library calls SQLite. SQLiteCpp throws; no exception
// may cross the library's API (db/README.md), so every public method runs
// its SQL through GuardedCall, which catches SQLite::Exception and turns it
// into the library's error, saying what was being done.

#include <SQLiteCpp/SQLiteCpp.h>

#include <string>
#include <type_traits>
#include <utility>

#include "db/database.h"
#include "engine/common/result.h"

namespace ltnav::db::internal {

// An SQLite failure as the library's error: "cannot <doing>: ...". Busy or
// locked (another writer; retry may help) → kUnavailable; full, read-only,
// I/O error, corrupt or not a database (the disk or file must be fixed
// first) → kFailedPrecondition; anything else → kInternal.
engine::Error FromSqlite(const SQLite::Exception& e, const std::string& doing);

// What GuardedCall wraps `body` in.
enum class Transaction {
  kNone,   // none: one statement, or reads that need no common snapshot
  kRead,   // DEFERRED: every read of `body` sees one snapshot
  kWrite,  // IMMEDIATE: the write lock first, committed when `body` succeeds
};

// body(connection), an engine::Result<T> or Status, run in `transaction`.
// A write is committed only when `body` returns a value; on an error (its
// own or SQLite's) it is rolled back, so nothing was changed. An
// SQLite::Exception thrown by `body` or the commit becomes
// FromSqlite(e, doing).
template <typename F>
auto GuardedCall(Database& database, Transaction transaction,
                 const std::string& doing, F&& body)
    -> std::invoke_result_t<F, SQLite::Database&> {
  try {
    SQLite::Database& c = database.connection();
    if (transaction == Transaction::kNone) return std::forward<F>(body)(c);
    SQLite::Transaction t(c, transaction == Transaction::kWrite
                                 ? SQLite::TransactionBehavior::IMMEDIATE
                                 : SQLite::TransactionBehavior::DEFERRED);
    auto result = std::forward<F>(body)(c);
    // A read ends with the rollback of `t` going out of scope.
    if (transaction == Transaction::kWrite && result) t.commit();
    return result;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, doing);
  }
}

}  // namespace ltnav::db::internal
