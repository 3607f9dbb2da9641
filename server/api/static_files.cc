#include "server/api/static_files.h"

#include <filesystem>
#include <fstream>
#include <sstream>

namespace ltnav::server::api {

std::string MimeTypeFor(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".yaml") return "application/yaml";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

std::optional<Response> StaticFiles::Serve(const std::string& url_path) const {
  if (url_path.empty() || url_path[0] != '/' ||
      url_path.find('\0') != std::string::npos ||
      url_path.find("..") != std::string::npos ||
      url_path.find('\\') != std::string::npos) {
    return std::nullopt;
  }
  std::string relative = url_path == "/" ? "/index.html" : url_path;
  const std::filesystem::path file =
      std::filesystem::path(root_) / relative.substr(1);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return std::nullopt;
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream buffer;
  buffer << in.rdbuf();

  Response response;
  response.content_type = MimeTypeFor(file.string());
  response.body = buffer.str();
  // The dashboard ships with the binary: revalidate so an upgrade shows.
  response.headers.emplace_back("Cache-Control", "no-cache");
  return response;
}

}  // namespace ltnav::server::api
