# The lint of proto/openapi.yaml (tests/contract/lint_test.sh): Redocly's
# recommended rules, every warning an error, so the file stays one a
# generated client can trust.
extends:
  - recommended-strict
rules:
  # The WebSocket endpoints answer 101, which is no 2xx.
  operation-2xx-response: off
