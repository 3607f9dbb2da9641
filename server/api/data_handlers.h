#pragma once

// REST handlers for data out of the route library (contract:
// proto/openapi.yaml, "Data"): a repeat's trace (JSON or CSV), the taught
// route's geometry (JSON or GeoJSON, in the route frame) and the route plot
// as a PNG. Read-only; every read goes through runtime::LibraryService::Run.

#include "server/api/route_table.h"
#include "server/runtime/library_service.h"

namespace ltnav::server::api {

// Registers the data endpoints on `routes`. `library` must outlive the table.
void AddDataRoutes(RouteTable& routes, runtime::LibraryService& library);

// Runs drawn on a plot by default, and at most.
inline constexpr int64_t kDefaultPlotRuns = 5;
inline constexpr int64_t kMaxPlotRuns = 20;

}  // namespace ltnav::server::api
