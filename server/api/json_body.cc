#include "server/api/json_body.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>

namespace ltnav::server::api {

Response JsonResponse(int status, const nlohmann::json& body) {
  Response r;
  r.status = status;
  r.body = body.dump();
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

engine::Result<nlohmann::json> ParseJsonObject(const Request& request) {
  // A body of another media type never gets here: the route table answers
  // 415 for it (route_table.h).
  if (request.body.empty()) {
    return engine::InvalidArgument(
        "a JSON object body (application/json) is required");
  }
  nlohmann::json body = nlohmann::json::parse(request.body, nullptr,
                                              /*allow_exceptions=*/false);
  if (body.is_discarded())
    return engine::InvalidArgument("body is not valid JSON");
  if (!body.is_object())
    return engine::InvalidArgument("body must be a JSON object");
  return body;
}

engine::Result<double> RequireNumber(const nlohmann::json& object,
                                     const std::string& key, double min,
                                     double max) {
  const std::string pointer = "/" + key;
  if (!object.contains(key))
    return engine::InvalidArgument("is required", pointer);
  const nlohmann::json& v = object[key];
  if (!v.is_number()) {
    return engine::InvalidArgument("must be a number, got " + v.dump(),
                                   pointer);
  }
  const double x = v.get<double>();
  if (!std::isfinite(x) || !(x >= min && x <= max)) {
    std::ostringstream s;
    s << "must be in [" << min << ", " << max << "], got " << v.dump();
    return engine::InvalidArgument(s.str(), pointer);
  }
  return x;
}

engine::Status RejectUnknownKeys(const nlohmann::json& object,
                                 std::initializer_list<const char*> allowed) {
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known)
      return engine::InvalidArgument("is not a known field", "/" + key);
  }
  return {};
}

std::optional<std::string> QueryParam(const std::string& query,
                                      const std::string& key) {
  std::size_t start = 0;
  while (start <= query.size()) {
    std::size_t end = query.find('&', start);
    if (end == std::string::npos) end = query.size();
    const std::string pair = query.substr(start, end - start);
    const std::size_t eq = pair.find('=');
    if (pair.substr(0, eq) == key) {
      const std::string raw =
          eq == std::string::npos ? std::string() : pair.substr(eq + 1);
      std::string out;
      for (std::size_t i = 0; i < raw.size(); ++i) {
        if (raw[i] == '+') {
          out += ' ';
        } else if (raw[i] == '%' && i + 2 < raw.size() &&
                   std::isxdigit(static_cast<unsigned char>(raw[i + 1])) &&
                   std::isxdigit(static_cast<unsigned char>(raw[i + 2]))) {
          out +=
              static_cast<char>(std::stoi(raw.substr(i + 1, 2), nullptr, 16));
          i += 2;
        } else {
          out += raw[i];
        }
      }
      return out;
    }
    start = end + 1;
  }
  return std::nullopt;
}

namespace {

// A whole decimal number in [min, max], or nullopt.
std::optional<int64_t> ParseInteger(const std::string& text, int64_t min,
                                    int64_t max) {
  int64_t v = 0;
  const auto [end, ec] =
      std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() ||
      v < min || v > max) {
    return std::nullopt;
  }
  return v;
}

// Cursors read "after-<id>": opaque to clients, but not a bare number they
// might take for a page index.
constexpr char kCursorPrefix[] = "after-";

}  // namespace

engine::Result<std::optional<int64_t>> QueryInteger(const Request& request,
                                                    const std::string& key,
                                                    int64_t min, int64_t max) {
  const std::optional<std::string> text = QueryParam(request.query(), key);
  if (!text) return std::optional<int64_t>();
  std::optional<int64_t> v = ParseInteger(*text, min, max);
  if (!v) {
    return engine::InvalidArgument(
        "must be an integer in [" + std::to_string(min) + ", " +
            std::to_string(max) + "], got '" + *text + "'",
        "/" + key);
  }
  return v;
}

engine::Result<PageRequest> ParsePageRequest(const Request& request) {
  PageRequest page;
  engine::Result<std::optional<int64_t>> limit =
      QueryInteger(request, "limit", 1, kMaxPageLimit);
  if (!limit) return limit.error();
  if (*limit) page.limit = **limit;
  if (std::optional<std::string> cursor =
          QueryParam(request.query(), "cursor")) {
    const std::string prefix = kCursorPrefix;
    std::optional<int64_t> id;
    if (cursor->rfind(prefix, 0) == 0) {
      id = ParseInteger(cursor->substr(prefix.size()), 1, INT64_MAX);
    }
    if (!id) {
      return engine::InvalidArgument(
          "is not a cursor this server gave (pass the `next` of the previous "
          "page as it is), "
          "got '" +
              *cursor + "'",
          "/cursor");
    }
    page.after_id = *id;
  }
  return page;
}

Page SelectPage(const std::vector<int64_t>& ids, bool descending,
                const PageRequest& page) {
  Page out;
  out.begin = 0;
  if (page.after_id) {
    const int64_t after = *page.after_id;
    while (out.begin < ids.size() &&
           (descending ? ids[out.begin] >= after : ids[out.begin] <= after)) {
      ++out.begin;
    }
  }
  out.end = std::min(ids.size(), out.begin + static_cast<size_t>(page.limit));
  if (out.end < ids.size() && out.end > out.begin)
    out.next_after_id = ids[out.end - 1];
  return out;
}

Response PageResponse(const Request& request, const PageRequest& page,
                      const Page& selected, nlohmann::json body) {
  if (!selected.next_after_id) {
    body["next"] = nullptr;
    return JsonResponse(200, body);
  }
  const std::string url =
      request.path() + "?limit=" + std::to_string(page.limit) +
      "&cursor=" + kCursorPrefix + std::to_string(*selected.next_after_id);
  body["next"] = url;
  Response response = JsonResponse(200, body);
  response.headers.emplace_back("Link", "<" + url + ">; rel=\"next\"");
  return response;
}

}  // namespace ltnav::server::api
