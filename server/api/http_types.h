#pragma once

// Plain HTTP request/response values that the API handlers see. Beast lives
// only in server/http/; it converts to and from these (server/README.md).

#include <algorithm>
#include <cctype>
#include <string>
#include <utility>
#include <vector>

namespace ltnav::server::api {

struct Request {
  std::string method;  // "GET", "POST", ... as sent
  std::string target;  // path and query, as sent: "/api/v1/health?x=1"
  std::string content_type;
  std::string body;
  // Every header field as sent (names as sent; look up with header()).
  std::vector<std::pair<std::string, std::string>> headers;

  std::string path() const { return target.substr(0, target.find('?')); }
  // The query string after '?', or empty.
  std::string query() const {
    const size_t q = target.find('?');
    return q == std::string::npos ? std::string() : target.substr(q + 1);
  }
  // The first field named `name` (case-insensitive), or empty.
  std::string header(const std::string& name) const {
    for (const auto& [key, value] : headers) {
      if (key.size() == name.size() &&
          std::equal(key.begin(), key.end(), name.begin(), [](char a, char b) {
            return std::tolower(static_cast<unsigned char>(a)) ==
                   std::tolower(static_cast<unsigned char>(b));
          })) {
        return value;
      }
    }
    return {};
  }
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // extra ones
};

}  // namespace ltnav::server::api
