#include "server/api/camera_handlers.h"

#include <memory>
#include <mutex>
#include <optional>
#include <utility>

#include "server/api/problem.h"

namespace ltnav::server::api {
namespace {

struct PanoramaCache {
  std::mutex mutex;
  std::optional<drivers::EncodedImage> image;
  engine::Timestamp made_at{};
};

}  // namespace

void AddCameraRoutes(RouteTable& routes, const drivers::Clock& clock,
                     PanoramaSource source, engine::Duration min_interval) {
  auto cache = std::make_shared<PanoramaCache>();
  routes.Add("GET", "/api/v1/camera/panorama",
             [&clock, source = std::move(source), cache, min_interval](
                 const Request&, const PathParams&) -> Response {
               if (!source) {
                 return ProblemResponse(503, "unavailable", "No camera image",
                                        "this robot has no camera image");
               }
               std::lock_guard<std::mutex> lock(cache->mutex);
               const engine::Timestamp now = clock.Now();
               if (!cache->image || now - cache->made_at >= min_interval) {
                 engine::Result<drivers::EncodedImage> made = source();
                 if (!made) return ProblemResponse(made.error());
                 cache->image = std::move(*made);
                 cache->made_at = now;
               }
               Response response;
               response.content_type = cache->image->content_type;
               response.body = cache->image->bytes;
               response.headers.emplace_back("Cache-Control", "no-store");
               return response;
             });
}

}  // namespace ltnav::server::api
