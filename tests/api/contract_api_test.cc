// The contract and the server agree: the routes the running `ltnav serve`
// registered (its route table, logged at debug level when it listens) are
// exactly the paths and methods of proto/openapi.yaml, both ways.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
#include <string>

#include "tests/support/serve_fixture.h"
#include "tests/support/source_dir.h"

namespace ltnav::test {
namespace {

using Route = std::pair<std::string, std::string>;  // method, path pattern

// "GET /api/v1/routes/{id}" pairs from the server's "route GET /x" lines.
std::set<Route> LoggedRoutes(const std::string& log) {
  std::set<Route> routes;
  const std::regex line(R"(http: route ([A-Z]+) (/\S*))");
  for (std::sregex_iterator it(log.begin(), log.end(), line), end; it != end;
       ++it) {
    routes.insert({(*it)[1].str(), (*it)[2].str()});
  }
  return routes;
}

// The paths and operations of openapi.yaml. The file keeps one layout (the
// lint checks it is valid OpenAPI): a path at two spaces ("  /x:"), its
// operations at four ("    get:").
std::set<Route> OpenApiRoutes(const std::string& file) {
  std::ifstream in(file);
  std::set<Route> routes;
  const std::regex path_line(R"(^  (/\S*):\s*$)");
  const std::regex op_line(
      R"(^    (get|put|post|patch|delete|head|options):\s*$)");
  std::string line, path;
  bool in_paths = false;
  while (std::getline(in, line)) {
    std::smatch m;
    if (line == "paths:") {
      in_paths = true;
    } else if (!line.empty() && line[0] != ' ' && line[0] != '#') {
      in_paths = false;
    } else if (in_paths && std::regex_match(line, m, path_line)) {
      path = m[1].str();
    } else if (in_paths && !path.empty() &&
               std::regex_match(line, m, op_line)) {
      std::string method = m[1].str();
      for (char& c : method)
        c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      routes.insert({method, path});
    }
  }
  return routes;
}

std::string Join(const std::set<Route>& routes) {
  std::string out;
  for (const auto& [method, path] : routes)
    out += "  " + method + " " + path + "\n";
  return out;
}

class ContractApiTest : public ServeTest {};

TEST_F(ContractApiTest, RouteTableAndOpenApiListTheSamePaths) {
  // The listening line comes after the route lines; the log is flushed per
  // line.
  const std::set<Route> served =
      LoggedRoutes(ReadFile(dir_.File("stderr.log")));
  const std::set<Route> documented =
      OpenApiRoutes(ltnav::test::SourceDir() + "/proto/openapi.yaml");
  ASSERT_GE(served.size(), 30u)
      << "too few route lines in the server's debug log:\n"
      << ReadFile(dir_.File("stderr.log"));
  ASSERT_GE(documented.size(), 30u)
      << "too few operations parsed from openapi.yaml";

  std::set<Route> undocumented, unserved;
  for (const Route& r : served) {
    if (!documented.count(r)) undocumented.insert(r);
  }
  for (const Route& r : documented) {
    if (!served.count(r)) unserved.insert(r);
  }
  EXPECT_TRUE(undocumented.empty()) << "served but not in proto/openapi.yaml:\n"
                                    << Join(undocumented);
  EXPECT_TRUE(unserved.empty()) << "in proto/openapi.yaml but not served:\n"
                                << Join(unserved);
}

}  // namespace
}  // namespace ltnav::test
