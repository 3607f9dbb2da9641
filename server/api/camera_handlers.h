#pragma once

// The Camera view's image (Fig. 5): GET /api/v1/camera/panorama
// answers the current panorama core as image/jpeg (Cache-Control: no-store),
// or a 503 problem when this robot has no camera image. Rate-limited: one
// image is rendered at most every `min_interval`; requests in between get
// the cached one.

#include <functional>

#include "drivers/camera/panorama_snapshot.h"
#include "drivers/clock.h"
#include "engine/common/result.h"
#include "server/api/route_table.h"

namespace ltnav::server::api {

// Makes the current image; an error (kUnavailable: no pose yet) is served
// as its problem.
using PanoramaSource = std::function<engine::Result<drivers::EncodedImage>()>;

// `source` may be empty: the route answers 503. `clock` must outlive the
// table.
void AddCameraRoutes(
    RouteTable& routes, const drivers::Clock& clock, PanoramaSource source,
    engine::Duration min_interval = std::chrono::milliseconds(500));

}  // namespace ltnav::server::api
