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
components:
  responses:
    Problem:
      description: An error, as RFC 9457 problem details
      content:
        application/problem+json:
          schema: {$ref: "schemas/problem.json"}
