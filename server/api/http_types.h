#pragma once

// Plain HTTP request/response values that the API handlers see. Beast lives
// only in server/http/; it converts to and from these (STYLE §2).

#include <string>
#include <utility>
#include <vector>

namespace ltnav::server::api {

struct Request {
  std::string method;  // "GET", "POST", ... as sent
  std::string target;  // path and query, as sent: "/api/v1/health?x=1"
  std::string content_type;
  std::string body;

  std::string path() const { return target.substr(0, target.find('?')); }
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // extra ones
};

}  // namespace ltnav::server::api
