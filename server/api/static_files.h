#pragma once

// Serves the dashboard's files from one folder. Thread-safe (reads only).

#include <optional>
#include <string>

#include "server/api/http_types.h"

namespace ltnav::server::api {

class StaticFiles {
 public:
  explicit StaticFiles(std::string root) : root_(std::move(root)) {}

  // The file for a URL path ("/" is "/index.html"), or nullopt when there is
  // none. Paths that would leave the root ("..", NUL) are never served.
  std::optional<Response> Serve(const std::string& url_path) const;

  const std::string& root() const { return root_; }

 private:
  std::string root_;
};

// The MIME type for a file name by its extension.
std::string MimeTypeFor(const std::string& path);

}  // namespace ltnav::server::api
