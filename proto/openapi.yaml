openapi: 3.1.0
info:
  title: ltnav robot navigation API
  version: 0.1.0
  description: |
    REST API of the on-robot ltnav server. All bodies are JSON; every error
    is an RFC 9457 problem (application/problem+json, schemas/problem.json).
    Quantities carry their unit in the field name (_s, _m, _mps, _deg, _bytes).
servers:
  - url: http://127.0.0.1:8080
paths:
  /api/v1/health:
    get:
      operationId: getHealth
      summary: The server is up
      responses:
        "200":
          description: Healthy
          content:
            application/json:
              schema: {$ref: "schemas/health.json"}
        "405":
          $ref: "#/components/responses/Problem"
  /api/v1/status:
    get:
      operationId: getStatus
      summary: What the robot loop is doing (mode, frames, loop rate, pose)
      responses:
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
        "409": {$ref: "#/components/responses/Problem"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/estop:
    post:
      operationId: postEstop
      summary: Emergency stop; latches until released
      responses:
        "200": {$ref: "#/components/responses/Estop"}
  /api/v1/estop/release:
    post:
      operationId: postEstopRelease
      summary: Release the emergency stop (motion from before it never resumes)
      responses:
        "200": {$ref: "#/components/responses/Estop"}
        "503": {$ref: "#/components/responses/Problem"}
  /api/v1/stream:
    get:
      operationId: stream
      summary: WebSocket telemetry stream
      description: |
        Upgrade to a WebSocket. The server sends schemas/stream-hello.json,
        then one JSON text message per sample of each subscribed topic
        (telemetry: schemas/stream-telemetry.json, at the camera rate;
        truth: the simulator's true pose). The client sends
        {"op": "subscribe"|"unsubscribe", "topics": [...], "decimate": N}
        and gets {"type": "subscribed", ...} or {"type": "error", "detail"}.
        A browser's Origin must be the server's own address; a slow client
        loses its oldest messages, never slows the robot.
      responses:
        "101": {description: Switching protocols}
        "403": {$ref: "#/components/responses/Problem"}
components:
  responses:
    Estop:
      description: The e-stop state after the request
      content:
        application/json:
          schema:
            type: object
            required: [estop_latched]
            properties:
              estop_latched: {type: boolean}
    Problem:
      description: An error, as RFC 9457 problem details
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
