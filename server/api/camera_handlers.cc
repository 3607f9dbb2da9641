#include "server/api/camera_handlers.h"

#include <memory>
#include <optional>
#include <utility>

#include "engine/common/thread_annotations.h"
#include "server/api/problem.h"

namespace ltnav::server::api {
namespace {

// The last image made, shared by the requests (the server's threads).
struct PanoramaCache {
  Mutex mutex;
  std::optional<drivers::EncodedImage> image LTNAV_GUARDED_BY(mutex);
  engine::Timestamp made_at LTNAV_GUARDED_BY(mutex){};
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
               // Through a reference, so the analysis can tell which
               // mutex the lock holds.
               PanoramaCache& c = *cache;
               MutexLock lock(c.mutex);
               const engine::Timestamp now = clock.Now();
               if (!c.image || now - c.made_at >= min_interval) {
                 engine::Result<drivers::EncodedImage> made = source();
                 if (!made) return ProblemResponse(made.error());
                 c.image = std::move(*made);
                 c.made_at = now;
               }
               Response response;
               response.content_type = c.image->content_type;
               response.body = c.image->bytes;
               response.headers.emplace_back("Cache-Control", "no-store");
               return response;
             });
}

}  // namespace ltnav::server::api
