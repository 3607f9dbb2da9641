openapi: 3.1.0
info:
  title: ltnav robot navigation API
  version: 0.1.0
  license: {name: Apache-2.0, identifier: Apache-2.0}
  description: |
    REST API of the on-robot ltnav server. All bodies are JSON; every error
    is an RFC 9457 problem (application/problem+json, schemas/problem.json).
    Quantities carry their unit in the field name (_s, _m, _mps, _rad,
    _radps, _bytes, _unix_ms); angles are radians. Every stream message
    carries stamp_unix_ms (the server's wall clock); with the simulated
    robot, telemetry, truth and the loop's events also carry sim_time_s (the
    simulator's clock, which runs sim_speed times the wall clock).

    Browser-borne requests are refused before they have any effect, on every
    path: a Host that is not an IP literal, localhost or a configured name
    (allowed_hosts, public_origin) answers 421 (/problems/misdirected-host),
    for WebSocket handshakes too; a state-changing request (not GET, HEAD or
    OPTIONS; engaging the e-stop excepted) whose Origin is not the server's
    own or in allowed_origins, or that says Sec-Fetch-Site cross-site or
    same-site, answers 403 (/problems/forbidden-origin). Requests without
    Origin (scripts) pass these checks.
servers:
  - url: http://127.0.0.1:8080
# Every operation needs the bearer token unless it says otherwise (reads and
# engaging the e-stop need none). The server checks it when auth is on: off
# loopback, or with auth_required; on loopback without it any token passes.
security:
  - bearer: []
paths:
  /api/v1/health:
    get:
      operationId: getHealth
      security: []  # reading needs no token
      summary: Whether the robot can do its work (ok, degraded, failing, with reasons)
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: ok or degraded (the reasons say why)
          content:
            application/json:
              schema: {$ref: "schemas/health.json"}
        "503":
          description: failing (base, camera or loop; the reasons say why)
          content:
            application/json:
              schema: {$ref: "schemas/health.json"}
        "405":
          $ref: "#/components/responses/Problem"
  /api/v1/status:
    get:
      operationId: getStatus
      security: []  # reading needs no token
      summary: What the robot loop is doing (mode, frames, loop rate, pose)
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The loop's latest state
          content:
            application/json:
              schema: {$ref: "schemas/status.json"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/teleop:
    post:
      operationId: postTeleop
      summary: Drive by hand; the velocity expires after 0.5 s unless renewed
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/velocity.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "200":
          description: Accepted; the loop applies it at its next frame
          content:
            application/json:
              schema:
                type: object
                required: [linear_mps, angular_radps, expires_in_s]
                properties:
                  linear_mps: {type: number}
                  angular_radps: {type: number}
                  expires_in_s: {type: number}
        "400": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/estop:
    post:
      operationId: postEstop
      security: []  # anyone who reaches the robot may stop it
      summary: Emergency stop; latches until released
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200": {$ref: "#/components/responses/Estop"}
  /api/v1/estop/release:
    post:
      operationId: postEstopRelease
      summary: Release the emergency stop (motion from before it never resumes)
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "200": {$ref: "#/components/responses/Estop"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/stream:
    get:
      operationId: stream
      security: [{bearer: []}, {ticket: []}]
      summary: WebSocket telemetry stream
      description: |
        Upgrade to a WebSocket. The server sends schemas/stream-hello.json,
        then one JSON text message per sample of each subscribed topic
        (telemetry: schemas/stream-telemetry.json, at the camera rate;
        truth: the simulator's true pose; events: schemas/stream-event.json). The client sends
        {"op": "subscribe"|"unsubscribe", "topics": [...], "decimate": N}
        and gets {"type": "subscribed", ...} or {"type": "error", "detail"}.
        A browser's Origin must be the server's own or in allowed_origins; a slow client
        loses its oldest messages, never slows the robot.
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "101": {description: Switching protocols}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Problem"}
  # --- Library (helper "library"; server/api/library_handlers.cc) ---------
  /api/v1/workspaces:
    get:
      operationId: listWorkspaces
      security: []  # reading needs no token
      summary: Every workspace (places routes connect), by id
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The workspaces
          content:
            application/json:
              schema: {$ref: "schemas/workspaces.json"}
    post:
      operationId: createWorkspace
      summary: Create a workspace; the name must be unused
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/workspace-create.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "201":
          description: Created (Location header names it)
          content:
            application/json:
              schema: {$ref: "schemas/workspace.json"}
        "400": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
  /api/v1/routes:
    get:
      operationId: listRoutes
      security: []  # reading needs no token
      summary: The routes with the statistics of their current version (no landmark read), by id, a page at a time
      parameters:
        - {$ref: "#/components/parameters/Limit"}
        - {$ref: "#/components/parameters/Cursor"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: One page of routes; next names the following page
          headers:
            Link: {$ref: "#/components/headers/Link"}
          content:
            application/json:
              schema: {$ref: "schemas/routes.json"}
        "400": {$ref: "#/components/responses/Problem"}
  /api/v1/routes/import:
    post:
      operationId: importRoute
      summary: Store an exported route file as a new route
      description: |
        The body is the file GET /api/v1/routes/{id}/export returned
        (application/octet-stream, db/route_file.h format, checksummed). A
        corrupt, truncated or foreign file is a 400 naming #/file and stores
        nothing. Query from_workspace_id / to_workspace_id set the new
        route's ends.
      parameters:
        - {name: from_workspace_id, in: query, schema: {type: integer, minimum: 1}}
        - {name: to_workspace_id, in: query, schema: {type: integer, minimum: 1}}
      requestBody:
        required: true
        content:
          application/octet-stream:
            schema: {type: string, format: binary}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "201":
          description: Imported (Location header names it)
          content:
            application/json:
              schema: {$ref: "schemas/route.json"}
        "400": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
  /api/v1/routes/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: getRoute
      security: []  # reading needs no token
      summary: One route; its ETag is the current version
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The route
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema: {$ref: "schemas/route.json"}
        "404": {$ref: "#/components/responses/Problem"}
    patch:
      operationId: renameRoute
      summary: Rename a route (keeps its version and ETag)
      parameters:
        - {$ref: "#/components/parameters/IfMatch"}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/route-rename.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "200":
          description: The renamed route
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema: {$ref: "schemas/route.json"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "412": {$ref: "#/components/responses/PreconditionFailed"}
    delete:
      operationId: deleteRoute
      summary: Delete a route with all its versions and run logs
      parameters:
        - {$ref: "#/components/parameters/IfMatch"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "204": {description: Deleted}
        "412": {$ref: "#/components/responses/PreconditionFailed"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/routes/{id}/tree:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: getRouteTree
      security: []  # reading needs no token
      summary: The Landmark-Tree of a version for drawing (paper Fig. 2)
      parameters:
        - {name: version, in: query, description: "default: the current version", schema: {type: integer, minimum: 1}}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: Levels, nodes with parents and landmark counts, viewframes as branches
          content:
            application/json:
              schema: {$ref: "schemas/route-tree.json"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/routes/{id}/versions:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: listRouteVersions
      security: []  # reading needs no token
      summary: The stored versions (pruning adds one; restoring moves the current one)
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: Versions, oldest first
          content:
            application/json:
              schema: {$ref: "schemas/route-versions.json"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/routes/{id}/versions/{version}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
      - {name: version, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: getRouteVersion
      security: []  # reading needs no token
      summary: One stored version (a stored prune's Location points here)
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The version
          content:
            application/json:
              schema: {$ref: "schemas/route-version.json"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/routes/{id}/versions/{version}/restore:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
      - {name: version, in: path, required: true, schema: {type: integer, minimum: 1}}
    post:
      operationId: restoreRouteVersion
      summary: Make a version current again (undoes a prune)
      parameters:
        - {$ref: "#/components/parameters/IfMatch"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "200":
          description: The route, now at that version
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema: {$ref: "schemas/route.json"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
        "412": {$ref: "#/components/responses/PreconditionFailed"}
  /api/v1/routes/{id}/runs:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: listRouteRuns
      security: []  # reading needs no token
      summary: The logged repeats of the route, oldest first, a page at a time
      parameters:
        - {$ref: "#/components/parameters/Limit"}
        - {$ref: "#/components/parameters/Cursor"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: One page of run logs; next names the following page
          headers:
            Link: {$ref: "#/components/headers/Link"}
          content:
            application/json:
              schema: {$ref: "schemas/route-runs.json"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/routes/{id}/runs/{run_id}/trace:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
      - {name: run_id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: getRunTrace
      security: []  # reading needs no token
      summary: A repeat's per-frame trace (pose, target viewframe, delta_t, K, mode, command)
      description: |
        One sample every fifth frame of the repeat (at most 4000): the
        repeater's mode, target viewframe and progress, matches, K and N, the
        arrival signal delta_t, the homing direction and the command sent,
        with the base's wheel odometry and, on the simulated robot, the
        simulator's clock and true pose. JSON by default; ?format=csv answers
        text/csv (a header row of the same columns; an absent value is an
        empty field). A run still under way has no trace yet (no samples).
      parameters:
        - {name: format, in: query, required: false, schema: {type: string, enum: [json, csv], default: json}}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The trace
          content:
            application/json:
              schema: {$ref: "schemas/run-trace.json"}
            text/csv:
              schema: {type: string}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/routes/{id}/geometry:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: getRouteGeometry
      security: []  # reading needs no token
      summary: The taught route's viewframe positions and path (route frame, metres)
      description: |
        Positions are in the route frame: metres from the robot's pose where
        the teach began (x ahead, y left, z up), from the base's wheel
        odometry, so they drift as odometry does; a teach without odometry
        and the viewframes a resumed teach added have none. ?format=geojson
        answers a GeoJSON FeatureCollection (application/geo+json) whose
        coordinates are these local metres, not longitude and latitude.
      parameters:
        - {name: format, in: query, required: false, schema: {type: string, enum: [json, geojson], default: json}}
        - {name: version, in: query, required: false, schema: {type: integer, minimum: 1}, description: a stored version; default the current one}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The geometry
          content:
            application/json:
              schema: {$ref: "schemas/route-geometry.json"}
            application/geo+json:
              schema: {$ref: "schemas/route-geometry.geojson.json"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/routes/{id}/plot.png:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: getRoutePlot
      security: []  # reading needs no token
      summary: A top-down plot of the taught route and its last repeats, as PNG
      description: |
        The taught path and its viewframes (route frame, metres, as
        /geometry) and the odometry path of each of the last `runs` repeats
        that have a trace, each placed where the route begins (a reverse run:
        where it ends, facing back along the last leg). Wheel odometry has its
        own origin, so a run's path shows where it went from its start, not a
        surveyed track. 409 /problems/no-geometry when no viewframe has a
        position.
      parameters:
        - {name: runs, in: query, required: false, schema: {type: integer, minimum: 0, maximum: 20, default: 5}}
        - {name: width_px, in: query, required: false, schema: {type: integer, minimum: 200, maximum: 4000, default: 1200}}
        - {name: height_px, in: query, required: false, schema: {type: integer, minimum: 200, maximum: 4000, default: 900}}
        - {name: version, in: query, required: false, schema: {type: integer, minimum: 1}, description: a stored version; default the current one}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The plot
          content:
            image/png:
              schema: {type: string, format: binary}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/routes/{id}/export:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: exportRoute
      security: []  # reading needs no token
      summary: Download the current version as one self-describing file
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The route file (Content-Disposition attachment)
          content:
            application/octet-stream:
              schema: {type: string, format: binary}
        "404": {$ref: "#/components/responses/Problem"}
  /api/v1/routes/{id}/prune:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    post:
      operationId: pruneRoute
      summary: Prune to levels or a byte budget as a new version, or preview it
      description: |
        With dry_run: the preview table (schemas/prune-preview.json), one
        row per trim level 0..height-1 when neither levels nor
        budget_bytes is given, else the one result; nothing is stored.
        Each row carries predicted_success, the share of repeats of that
        map predicted to reach the goal (the worse of forward and reverse),
        and followable (>= 0.9). A budget is reached by method levels (the
        default: as few whole lowest levels as fit) or value (least
        valuable landmarks first, every viewframe kept or merged where the
        prediction says that follows better; needs budget_bytes), dry run
        or stored alike. Without: stores the pruned map as the next version, made current
        (schemas/prune-result.json), and answers 201 with Location
        /api/v1/routes/{id}/versions/{version} and the route's new ETag;
        restore the previous version to undo. 409 (route-in-use) while the
        route is in use. Send If-Match with the version the preview showed
        ("<version>"), so a prune confirmed on a preview of a version someone
        else changed meanwhile is refused (412) instead of applied.
      parameters:
        - {$ref: "#/components/parameters/IfMatch"}
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "schemas/prune-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "200":
          description: The preview (dry_run); nothing stored
          content:
            application/json:
              schema: {$ref: "schemas/prune-preview.json"}
        "201":
          description: Stored as a new version, made current
          headers:
            Location: {schema: {type: string}, description: "/api/v1/routes/{id}/versions/{version}"}
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema: {$ref: "schemas/prune-result.json"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
        "412": {$ref: "#/components/responses/PreconditionFailed"}
  /api/v1/plan:
    get:
      operationId: planRoutes
      security: []  # reading needs no token
      summary: The chain of routes (each forwards or reversed) from one workspace to another
      parameters:
        - {name: from_workspace_id, in: query, required: true, schema: {type: integer, minimum: 1}}
        - {name: to_workspace_id, in: query, required: true, schema: {type: integer, minimum: 1}}
        - {name: by, in: query, schema: {type: string, enum: [length, viewframes], default: length}}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The plan
          content:
            application/json:
              schema: {$ref: "schemas/plan.json"}
        "400": {$ref: "#/components/responses/Problem"}
        "404":
          description: An unknown workspace, or no chain of routes connects them
          content:
            application/problem+json:
              schema: {$ref: "schemas/problem.json"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/auth:
    get:
      operationId: getAuth
      security: []  # reading needs no token
      summary: Whether the bearer token is required
      description: |
        Off loopback (or with auth_required) every POST, PUT, PATCH and DELETE
        and every WebSocket handshake needs `Authorization: Bearer <token>`;
        a WebSocket may instead pass `?ticket=` from POST /api/v1/auth/ticket.
        A missing or wrong token gets 401 with `WWW-Authenticate: Bearer`.
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The server's auth mode
          content:
            application/json:
              schema: {$ref: "schemas/auth.json"}
  /api/v1/auth/ticket:
    post:
      operationId: postAuthTicket
      summary: A short-lived, single-use ticket for a WebSocket URL (?ticket=)
      security: [{bearer: []}]
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "200":
          description: The ticket
          content:
            application/json:
              schema: {$ref: "schemas/auth-ticket.json"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /api/v1/foxglove:
    get:
      operationId: foxglove
      summary: Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1)
      description: |
        For Foxglove Studio ("Foxglove WebSocket" connection). JSON encoding;
        the server sends serverInfo and advertises channels /ltnav/telemetry,
        /ltnav/status (1 Hz), /ltnav/events, /ltnav/pose/truth and
        /ltnav/pose/odometry (foxglove.PoseInFrame), /ltnav/camera/panorama
        (foxglove.CompressedImage, JPEG, 1 Hz while subscribed), /tf
        (foxglove.FrameTransforms: odom to base_link, and world to odom with
        the simulator) and /ltnav/route (foxglove.SceneUpdate: the route
        being repeated, frame "route") with JSON Schemas; a
        client subscribes with its own subscription ids and receives Message
        Data binary frames (opcode 1, u32 subscription id, u64 time ns, JSON
        payload; little-endian). Channels are unadvertised at shutdown.
        Without the subprotocol the handshake gets 400. Same auth, Origin
        and client limits as /api/v1/stream.
      security: [{bearer: []}, {ticket: []}]
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "101": {description: Switching protocols}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Problem"}
        "503": {$ref: "#/components/responses/Problem"}
  /metrics:
    get:
      operationId: getMetrics
      security: []  # reading needs no token
      summary: Prometheus metrics (text format 0.0.4)
      description: |
        ltnav_uptime_seconds, ltnav_http_requests_total{method,code},
        ltnav_http_open_connections, ltnav_http_connections_refused_total,
        ltnav_auth_required, ltnav_auth_failures_total,
        ltnav_ws_clients{endpoint}, ltnav_ws_sent_messages_total{endpoint},
        ltnav_ws_dropped_messages_total{endpoint}, ltnav_hub_published_total,
        ltnav_hub_subscribers, ltnav_loop_rate_hz, ltnav_loop_overruns_total,
        ltnav_loop_frames_total, ltnav_loop_frame_timeouts_total,
        ltnav_loop_camera_errors_total, ltnav_landmarks,
        ltnav_command_queue_refused_total.
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The exposition
          content:
            text/plain; version=0.0.4; charset=utf-8:
              schema: {type: string}
  # --- Teach, repeat, missions, operations ---------------------------------
  /api/v1/teach:
    post:
      operationId: postTeach
      summary: Start teaching a route; the operator drives with /api/v1/teleop meanwhile
      description: Every viewframe is checkpointed; 409 unless idle (teaching, repeating, e-stopped).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/teach-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "202": {$ref: "#/components/responses/Accepted"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/teach/stop:
    post:
      operationId: postTeachStop
      summary: Finish the teach and save the route (result {route_id, viewframes, landmarks, bytes})
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "schemas/action-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "400": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "200": {$ref: "#/components/responses/Operation"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/teach/cancel:
    post:
      operationId: postTeachCancel
      summary: Cancel the teach; nothing is saved
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "schemas/action-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "400": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "200": {$ref: "#/components/responses/Operation"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/teach/interrupted:
    get:
      operationId: getInterruptedTeaches
      security: []  # reading needs no token
      summary: Checkpoints of teaches the server did not finish (it stopped or crashed)
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The interrupted teaches, oldest first
          content:
            application/json:
              schema: {$ref: "schemas/interrupted-teaches.json"}
  /api/v1/teach/interrupted/{id}/finish:
    post:
      operationId: postInterruptedTeachFinish
      summary: Save the checkpoint as a complete route
      parameters: [{name: id, in: path, required: true, schema: {type: integer}}]
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "201":
          description: Saved
          content:
            application/json:
              schema: {type: object, required: [route_id], properties: {route_id: {type: integer}}}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/teach/interrupted/{id}/resume:
    post:
      operationId: postInterruptedTeachResume
      summary: Continue teaching from the checkpoint (the robot is near its last viewframe)
      parameters: [{name: id, in: path, required: true, schema: {type: integer}}]
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "202": {$ref: "#/components/responses/Accepted"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/teach/interrupted/{id}:
    delete:
      operationId: deleteInterruptedTeach
      summary: Discard the checkpoint
      parameters: [{name: id, in: path, required: true, schema: {type: integer}}]
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "204": {description: Discarded}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/repeat:
    post:
      operationId: postRepeat
      summary: Repeat a route forward or in reverse; a finished repeat writes a run log
      description: |
        The operation's result and the run log carry the outcome: reached,
        lost (the repeater gave up), blocked (the base stalled against
        something, backed off and stalled again: the operation fails),
        aborted (stopped) or refused (the robot did not start it).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/repeat-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "202": {$ref: "#/components/responses/Accepted"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/repeat/pause:
    post:
      operationId: postRepeatPause
      summary: Hold zero velocity; the repeat keeps its place
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "schemas/action-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "400": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "200": {$ref: "#/components/responses/Operation"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/repeat/resume:
    post:
      operationId: postRepeatResume
      summary: Continue a paused repeat (409 while the e-stop is latched)
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "schemas/action-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "400": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "200": {$ref: "#/components/responses/Operation"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/repeat/stop:
    post:
      operationId: postRepeatStop
      summary: End the repeat (state cancelled, run log outcome aborted)
      requestBody:
        required: false
        content:
          application/json:
            schema: {$ref: "schemas/action-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "400": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "200": {$ref: "#/components/responses/Operation"}
        "409": {$ref: "#/components/responses/Conflict"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/missions:
    post:
      operationId: postMission
      summary: Plan a chain of routes between two workspaces and repeat them in order
      description: |
        With budget_pct each leg repeats its route pruned by value in
        memory to that percent of its bytes; the stored routes stay. Each
        leg then shows budget_pct, map_bytes and predicted_success; a leg
        whose route cannot be pruned that far fails the mission with a
        problem whose pointer is /budget_pct.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/mission-request.json"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "202": {$ref: "#/components/responses/Accepted"}
        "400": {$ref: "#/components/responses/Problem"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/operations:
    get:
      operationId: getOperations
      security: []  # reading needs no token
      summary: Operations, newest first (bounded history), a page at a time
      parameters:
        - {$ref: "#/components/parameters/Limit"}
        - {$ref: "#/components/parameters/Cursor"}
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: One page of operations; next names the following page
          headers:
            Link: {$ref: "#/components/headers/Link"}
          content:
            application/json:
              schema: {$ref: "schemas/operations.json"}
        "400": {$ref: "#/components/responses/Problem"}
  /api/v1/operations/{id}:
    get:
      operationId: getOperation
      security: []  # reading needs no token
      summary: One operation, with live progress
      parameters: [{name: id, in: path, required: true, schema: {type: integer}}]
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200": {$ref: "#/components/responses/Operation"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      operationId: cancelOperation
      summary: Cancel a running or paused operation
      parameters: [{name: id, in: path, required: true, schema: {type: integer}}]
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/ForbiddenOrigin"}
        "200": {$ref: "#/components/responses/Operation"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/Conflict"}
  /api/v1/camera/panorama:
    get:
      operationId: getCameraPanorama
      security: []  # reading needs no token
      summary: The current panorama core (720 × 172 px at 0.5°/px; azimuth +180° at the left, ahead in the middle), rendered at most every 0.5 s
      description: |
        The simulator's world drawn at the true pose, or the last frame a
        replay/capture camera's vision pipeline unwarped. Status's
        camera.panorama says whether this robot has one at all; without one
        (camera none) this always answers 503, with one a 503 means no camera
        frame yet.
      responses:
        "421": {$ref: "#/components/responses/MisdirectedHost"}
        "200":
          description: The panorama as a JPEG (Cache-Control no-store)
          content:
            image/jpeg:
              schema: {type: string, format: binary}
        "503": {$ref: "#/components/responses/Problem"}
components:
  headers:
    Link:
      description: <URL of the next page>; rel="next" (RFC 8288), absent on the last page
      schema: {type: string}
    ETag:
      description: |
        The route's entity tag: its current version, quoted ("3"). Every
        prune and restore changes it; a rename keeps it.
      schema: {type: string, pattern: '^"[1-9][0-9]*"$'}
  parameters:
    Limit:
      name: limit
      in: query
      required: false
      description: Items per page (default 100); outside 1..1000 a 400 naming #/limit.
      schema: {type: integer, minimum: 1, maximum: 1000, default: 100}
    Cursor:
      name: cursor
      in: query
      required: false
      description: |
        Opaque: where the previous page ended, as its next URL carries it.
        Pages neither repeat nor skip an item that existed when the first page
        was read. A cursor this server did not give is a 400 naming #/cursor.
      schema: {type: string}
    IfMatch:
      name: If-Match
      in: header
      required: false
      description: |
        Change the route only if it is still at this version: "<version>"
        (as its ETag, or a preview's version), a list of them, or *. Absent:
        no check. A mismatch (weak tags never match) is a 412 and changes
        nothing.
      schema: {type: string}
  securitySchemes:
    bearer: {type: http, scheme: bearer}
    ticket: {type: apiKey, in: query, name: ticket}
  responses:
    Unauthorized:
      description: Missing or wrong bearer token or ticket (WWW-Authenticate Bearer)
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
    Accepted:
      description: Started; poll the operation at the Location header
      headers:
        Location: {schema: {type: string}, description: "/api/v1/operations/{id}"}
      content:
        application/json:
          schema: {$ref: "schemas/operation.json"}
    Operation:
      description: The operation
      content:
        application/json:
          schema: {$ref: "schemas/operation.json"}
    Estop:
      description: The e-stop state after the request
      content:
        application/json:
          schema:
            type: object
            required: [estop_latched]
            properties:
              estop_latched: {type: boolean}
    Conflict:
      description: |
        The request conflicts with the robot's or the library's state. The
        problem type says which conflict, so a client branches on it, never
        on the detail text:
        /problems/estop-latched (the e-stop is latched: release it first),
        /problems/mode-conflict (another operation runs, the repeater drives
        while teleop is sent, or what stop/pause/resume names is not
        running), /problems/robot-fault (a fault holds the robot: no camera
        frame, a base that cannot drive), /problems/route-in-use (a teach or
        repeat uses the route), /problems/route-incomplete (its teach was never
        finished), /problems/name-taken (another workspace has the name),
        /problems/operation-mismatch (the operation_id sent is not the running
        operation), /problems/operation-ended (the operation already ended),
        /problems/no-geometry (the route has no viewframe positions to plot);
        any other conflict (a damaged, full or read-only library) is
        /problems/failed-precondition.
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
    UnsupportedMediaType:
      description: |
        The body's Content-Type is not the one the endpoint reads
        (/problems/unsupported-media-type; application/json everywhere but
        the route import, which reads application/octet-stream). Accept-Post
        or Accept-Patch names the type. Checked before the body is read.
      headers:
        Accept-Post: {schema: {type: string}, description: the media type a POST reads}
        Accept-Patch: {schema: {type: string}, description: the media type a PATCH reads}
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
    MisdirectedHost:
      description: |
        The Host is no IP literal, localhost or configured name (DNS
        rebinding; /problems/misdirected-host); the request had no effect.
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
    ForbiddenOrigin:
      description: |
        A browser-borne request from a foreign Origin, or Sec-Fetch-Site
        cross-site or same-site (/problems/forbidden-origin); it had no effect.
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
    PreconditionFailed:
      description: |
        If-Match named a version the route is no longer at: someone pruned or
        restored it meanwhile (/problems/precondition-failed; nothing
        changed). Reload the route and decide again.
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
    Problem:
      description: An error, as RFC 9457 problem details
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
