#pragma once

// REST handlers of the route library (contract: proto/openapi.yaml, "Library"):
// workspaces; routes (list, get, rename, delete, tree, versions, restore,
// runs, export, import, prune with a dry-run preview) and route planning.
// Every handler reads the library through runtime::LibraryService::Run, so
// calls from several io threads are serialised; a change to a route in use
// (runtime::RouteUse) is a 409. Bad input is a 400 problem naming the field.

#include "server/api/route_table.h"
#include "server/runtime/library_service.h"

namespace ltnav::server::api {

// Registers every library endpoint on `routes`. `library` must outlive the
// table.
void AddLibraryRoutes(RouteTable& routes, runtime::LibraryService& library);

// Longest accepted workspace or route name, in bytes.
inline constexpr std::size_t kMaxNameBytes = 200;

}  // namespace ltnav::server::api
