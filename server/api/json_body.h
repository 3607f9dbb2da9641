#pragma once

// Reading request bodies at the API edge (server/README.md): JSON is parsed
// without exceptions and every field read with its type and range checked;
// errors carry the JSON pointer of the field for the problem's "errors" list.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/common/result.h"
#include "server/api/http_types.h"

namespace ltnav::server::api {

// A JSON answer that no cache keeps (every API answer describes live state).
Response JsonResponse(int status, const nlohmann::json& body);

// The body as a JSON object. kInvalidArgument when the body is empty, not
// JSON, or not an object. The Content-Type was checked before (the route
// table answers 415 for a body that is not application/json).
engine::Result<nlohmann::json> ParseJsonObject(const Request& request);

// A finite number in [min, max] at `key` (required).
engine::Result<double> RequireNumber(const nlohmann::json& object,
                                     const std::string& key, double min,
                                     double max);

// Refuses keys not in `allowed` (a typo must not be silently ignored).
engine::Status RejectUnknownKeys(const nlohmann::json& object,
                                 std::initializer_list<const char*> allowed);

// "a=1&b=x" → the decoded value of `key` ('%XX' and '+' decoded), or nullopt.
std::optional<std::string> QueryParam(const std::string& query,
                                      const std::string& key);

// The one reader of an integer in the query: `?key=` as a whole decimal
// number in [min, max]; nullopt when absent. Anything else (empty, a sign
// or fraction it cannot hold, out of range, past 64 bits) is kInvalidArgument
// naming "/<key>": "must be an integer in [min, max], got '<text>'", as the
// body's integer fields (request_fields.h) say it.
engine::Result<std::optional<int64_t>> QueryInteger(const Request& request,
                                                    const std::string& key,
                                                    int64_t min, int64_t max);

// Pagination of a list (routes, runs, operations): `?limit=` items per page
// (default kDefaultPageLimit, 1..kMaxPageLimit) and `?cursor=` from the
// previous page's `next`. A cursor is opaque to clients; it names the last
// item of the page before, so a page never repeats or skips an item that
// existed when the first page was read, even while items are added.
inline constexpr int64_t kDefaultPageLimit = 100;
inline constexpr int64_t kMaxPageLimit = 1000;
struct PageRequest {
  int64_t limit = kDefaultPageLimit;
  std::optional<int64_t> after_id;  // the cursor: the last id already given
};
// kInvalidArgument naming /limit or /cursor when malformed or out of range.
engine::Result<PageRequest> ParsePageRequest(const Request& request);

// The page of `ids` (in list order; `descending` when the list is newest
// first) after the cursor: [begin, end) indices into `ids`, and the cursor of
// the next page (nullopt on the last page).
struct Page {
  size_t begin = 0;
  size_t end = 0;
  std::optional<int64_t> next_after_id;
};
Page SelectPage(const std::vector<int64_t>& ids, bool descending,
                const PageRequest& page);

// A 200 JSON answer of one page: `body` with "next" set to the next page's
// URL (path?limit=&cursor=) or null, and a `Link: <url>; rel="next"` header
// when there is one.
Response PageResponse(const Request& request, const PageRequest& page,
                      const Page& selected, nlohmann::json body);

}  // namespace ltnav::server::api
