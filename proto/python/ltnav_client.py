#!/usr/bin/env python3
"""A client for the ltnav REST API and its WebSocket stream, for mission planners.

Python 3.11 standard library only: copy this one file anywhere (the Debian
package installs it as /usr/share/ltnav/proto/python/ltnav_client.py) and
either import it or run it as a command::

    from ltnav_client import Client
    robot = Client("http://127.0.0.1:8080")
    a = robot.create_workspace("dock")["id"]
    b = robot.create_workspace("bench")["id"]
    robot.teach("dock-bench", from_workspace_id=a, to_workspace_id=b)
    robot.drive(duration_s=5.0, linear_mps=0.3)         # teleop, renewed for you
    route_id = robot.stop_teach()["result"]["route_id"]  # the saved route
    op = robot.repeat(route_id, reverse=True)            # back to the dock
    robot.wait_for_operation(op["id"], timeout_s=120)    # succeeded, or raises

    python3 ltnav_client.py --url http://127.0.0.1:8080 status

Conventions of the API that the methods keep:

- Units are in the field names: metres (``_m``), metres per second
  (``_mps``), radians (``_rad``) and radians per second (``_radps``), seconds
  (``_s``), milliseconds since the Unix epoch (``_unix_ms``), bytes.
- Answers are the server's JSON objects as ``dict`` (the shapes are
  ``proto/schemas/*.json`` beside this file); nothing is renamed.
- Every 4xx/5xx answer raises :class:`ApiError`, which carries the RFC 9457
  problem (``status``, ``type``, ``title``, ``detail``, ``errors``).
- Teach, repeat and missions are *operations*: the call answers at once
  (202) with the operation; poll it with :meth:`Client.operation` or
  :meth:`Client.wait_for_operation`. Its ``state`` is ``running`` or
  ``paused`` while it lasts, then ``succeeded``, ``failed`` or ``cancelled``.
- A teleop command expires after 0.5 s (wall time, also on a simulator
  running faster than real time) unless renewed; :meth:`Client.drive`
  renews it every 0.2 s for you.
- With a token (``auth_required`` or a non-loopback address) every
  state-changing request and the stream handshake carry
  ``Authorization: Bearer <token>``; reads stay open. The client sends no
  ``Origin`` header, so the server's browser checks let it through.

The stream (``GET /api/v1/stream``) uses a small RFC 6455 client on a socket
rather than Debian's python3-websockets: the stream is JSON text frames one
way and a subscribe message the other, which takes ~150 lines, and the file
then runs with nothing but python3 on a robot or a planner's laptop.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import http.client
import json
import math
import os
import socket
import ssl
import struct
import sys
import time
import urllib.parse
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Optional, Sequence, TypedDict

__all__ = [
    "ApiError",
    "Client",
    "OperationFailed",
    "Stream",
    "StreamClosed",
    "ACTIVE_STATES",
    "TERMINAL_STATES",
]

Json = dict[str, Any]

#: States of an operation that is still going on.
ACTIVE_STATES = ("running", "paused")
#: States an operation ends in; it never leaves them.
TERMINAL_STATES = ("succeeded", "failed", "cancelled")

#: The server's teleop deadline: a velocity not renewed within it becomes 0.
TELEOP_EXPIRY_S = 0.5


class ProblemError(TypedDict, total=False):
    pointer: str  # JSON Pointer of the request field, e.g. "#/name"
    detail: str


class Problem(TypedDict, total=False):
    type: str  # "/problems/<kind>", e.g. "/problems/not-found"
    title: str
    status: int
    detail: str
    errors: list[ProblemError]


class Operation(TypedDict, total=False):
    id: int
    kind: str  # teach, repeat, mission
    state: str  # running, paused, succeeded, failed, cancelled
    created_unix_ms: int
    updated_unix_ms: int
    progress: float  # 0..1
    message: str
    route_id: Optional[int]
    result: Optional[Json]  # teach: {route_id, viewframes, landmarks, bytes}; repeat: {outcome, run_id, ...}
    error: Optional[Problem]  # why it failed
    legs: list[Json]  # missions only
    leg: Optional[int]  # missions only


class ApiError(Exception):
    """An HTTP error answer of the server: its RFC 9457 problem.

    ``status`` is the HTTP status; ``type`` the problem type
    (``/problems/not-found``, ``/problems/invalid-argument``,
    ``/problems/unauthorized``, ...); ``errors`` one entry per invalid
    request field (``pointer`` such as ``#/linear_mps``, ``detail``).
    ``problem`` is the whole answer, including members a newer server adds.
    """

    def __init__(self, status: int, problem: Problem, method: str = "", path: str = "",
                 headers: Optional[dict[str, str]] = None) -> None:
        self.status = status
        self.problem: Problem = problem
        self.type: str = str(problem.get("type", "about:blank"))
        self.title: str = str(problem.get("title", http.client.responses.get(status, "")))
        self.detail: str = str(problem.get("detail", ""))
        self.errors: list[ProblemError] = list(problem.get("errors", []) or [])
        self.method = method
        self.path = path
        self.headers = headers or {}
        where = f"{method} {path}: " if method else ""
        super().__init__(f"{where}{status} {self.title}: {self.detail}")

    @classmethod
    def from_answer(cls, status: int, body: bytes, content_type: str, method: str, path: str,
                    headers: Optional[dict[str, str]] = None) -> "ApiError":
        problem: Problem = {}
        try:
            parsed = json.loads(body.decode("utf-8")) if body else {}
            if isinstance(parsed, dict):
                problem = parsed  # type: ignore[assignment]
        except (UnicodeDecodeError, json.JSONDecodeError):
            pass
        if not problem:
            # Not a problem document (a proxy's page, say): keep what there is.
            text = body.decode("utf-8", "replace").strip()[:500]
            problem = {"type": "about:blank", "status": status,
                       "title": http.client.responses.get(status, "HTTP error"),
                       "detail": text or f"HTTP {status} ({content_type or 'no body'})"}
        return cls(status, problem, method, path, headers)


class OperationFailed(Exception):
    """An operation ended in a state the caller did not wait for.

    ``operation`` is its last answer; ``problem`` the operation's ``error``
    (an RFC 9457 problem saying why), or None.
    """

    def __init__(self, operation: Operation) -> None:
        self.operation = operation
        self.problem: Optional[Problem] = operation.get("error")
        why = (self.problem or {}).get("detail") or operation.get("message", "")
        super().__init__(f"operation {operation.get('id')} ({operation.get('kind')}) "
                         f"ended {operation.get('state')}: {why}")


class StreamClosed(Exception):
    """The stream's WebSocket was closed (``code`` and ``reason`` from its close frame)."""

    def __init__(self, code: Optional[int] = None, reason: str = "") -> None:
        self.code = code
        self.reason = reason
        super().__init__(f"stream closed (code {code}{': ' + reason if reason else ''})")


@dataclass
class Answer:
    """A raw HTTP answer: status, headers (lower-case names) and body bytes."""

    status: int
    headers: dict[str, str] = field(default_factory=dict)
    body: bytes = b""

    def json(self) -> Any:
        return json.loads(self.body.decode("utf-8")) if self.body else None


class Client:
    """The ltnav API at ``url`` (``http://host:port`` or ``https://...`` behind a TLS proxy).

    ``token`` is the bearer token (the first line of the server's
    ``auth_token_file``); without one, state-changing requests to a server
    that requires it raise an :class:`ApiError` with status 401.
    ``timeout_s`` bounds every single request (connect and each read).

    Each request opens its own connection, so one Client may be used from
    several threads (a drive loop and a poller, say).
    """

    def __init__(self, url: str = "http://127.0.0.1:8080", token: Optional[str] = None,
                 timeout_s: float = 10.0) -> None:
        parts = urllib.parse.urlsplit(url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(f"url must be http://host[:port] or https://host[:port], got {url!r}")
        if timeout_s <= 0:
            raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
        self.url = url.rstrip("/")
        self.token = token.strip() if token else None
        self.timeout_s = timeout_s
        self._secure = parts.scheme == "https"
        self._host = parts.hostname
        self._port = parts.port or (443 if self._secure else 80)
        self._prefix = parts.path.rstrip("/")  # a proxy may serve the API under a path

    # --- Plumbing ---------------------------------------------------------

    def request(self, method: str, path: str, body: Any = None, *,
                query: Optional[dict[str, Any]] = None, data: Optional[bytes] = None,
                content_type: Optional[str] = None,
                headers: Optional[dict[str, str]] = None) -> Answer:
        """One request; ``body`` is sent as JSON, ``data`` as raw bytes.

        Raises :class:`ApiError` for a 4xx/5xx answer and ``OSError`` (for
        example ``ConnectionRefusedError``) when the server cannot be reached.
        """
        target = self._prefix + path
        if query:
            pairs = {k: v for k, v in query.items() if v is not None}
            if pairs:
                target += "?" + urllib.parse.urlencode(pairs)
        send_headers = {"Accept": "application/json, application/problem+json"}
        payload: Optional[bytes] = None
        if body is not None:
            payload = json.dumps(body).encode("utf-8")
            send_headers["Content-Type"] = "application/json"
        elif data is not None:
            payload = data
            send_headers["Content-Type"] = content_type or "application/octet-stream"
        if self.token:
            send_headers["Authorization"] = "Bearer " + self.token
        send_headers.update(headers or {})
        conn: http.client.HTTPConnection
        if self._secure:
            conn = http.client.HTTPSConnection(self._host, self._port, timeout=self.timeout_s,
                                               context=ssl.create_default_context())
        else:
            conn = http.client.HTTPConnection(self._host, self._port, timeout=self.timeout_s)
        try:
            conn.request(method, target, body=payload, headers=send_headers)
            response = conn.getresponse()
            answer = Answer(response.status,
                            {k.lower(): v for k, v in response.getheaders()},
                            response.read())
        finally:
            conn.close()
        if answer.status >= 400:
            raise ApiError.from_answer(answer.status, answer.body,
                                       answer.headers.get("content-type", ""), method, path,
                                       answer.headers)
        return answer

    def _json(self, method: str, path: str, body: Any = None, **kwargs: Any) -> Any:
        return self.request(method, path, body, **kwargs).json()

    def _all(self, path: str, key: str, limit: Optional[int] = None) -> list[Json]:
        """Every item of a paged list: follows each page's ``next`` (the server
        answers at most ``limit`` items a page, default 100, at most 1000)."""
        page = self._json("GET", path, query={"limit": limit})
        items = list(page[key])
        while page.get("next"):
            page = self._json("GET", page["next"])
            items.extend(page[key])
        return items

    @staticmethod
    def _if_match(etag: Optional[str]) -> Optional[dict[str, str]]:
        return {"If-Match": etag} if etag else None

    @staticmethod
    def _action_body(operation_id: Optional[int]) -> Optional[Json]:
        return {"operation_id": operation_id} if operation_id is not None else None

    # --- Server -------------------------------------------------------------

    def health(self) -> Json:
        """``{"status": "ok", "version", "uptime_s", "robot_loop"}``; ``robot_loop``
        false means the robot endpoints answer 503 (``--camera none``)."""
        return self._json("GET", "/api/v1/health")

    def status(self) -> Json:
        """The robot loop: ``mode`` (idle, teleop, teaching, repeating, searching,
        paused, estopped, fault), ``estop_latched``, ``odometry`` and in the
        simulator ``truth`` (``x_m``, ``y_m``, ``yaw_rad``), ``heading_rad``,
        ``speed_mps``, ``commanded``, ``route``, ``viewframe``, ``operation_id``."""
        return self._json("GET", "/api/v1/status")

    def auth(self) -> Json:
        """``{"required": bool}``: whether state changes need the token."""
        return self._json("GET", "/api/v1/auth")

    def auth_ticket(self) -> Json:
        """``{"ticket", "expires_in_s"}``: a single-use ticket (30 s) for opening the
        stream as ``?ticket=`` where no header can be set. Needs the token."""
        return self._json("POST", "/api/v1/auth/ticket")

    def metrics(self) -> str:
        """``GET /metrics``: the Prometheus text."""
        return self.request("GET", "/metrics", headers={"Accept": "text/plain"}).body.decode()

    def panorama_jpeg(self) -> bytes:
        """The current panorama core as JPEG bytes (503 before the first frame)."""
        return self.request("GET", "/api/v1/camera/panorama", headers={"Accept": "image/jpeg"}).body

    # --- Driving ----------------------------------------------------------

    def teleop(self, linear_mps: float, angular_radps: float = 0.0) -> Json:
        """One velocity command: forward speed in m/s (|v| <= 0.75) and turn rate in
        rad/s (|w| <= 100 deg/s = 1.745 rad/s). It expires after 0.5 s unless
        renewed; refused (409) while e-stopped or while a repeat drives."""
        return self._json("POST", "/api/v1/teleop",
                          {"linear_mps": linear_mps, "angular_radps": angular_radps})

    def drive(self, duration_s: float, linear_mps: float, angular_radps: float = 0.0,
              period_s: float = 0.2, stop: bool = True) -> Json:
        """Drives by teleop for ``duration_s`` wall seconds, renewing the command every
        ``period_s`` seconds (under the 0.5 s expiry, with room for a slow
        answer), then sends a zero velocity when ``stop``. A simulator at
        ``--sim-speed S`` covers S times the distance in that time.
        Returns the last teleop answer."""
        if duration_s < 0:
            raise ValueError(f"duration_s must be >= 0, got {duration_s}")
        if not 0 < period_s < TELEOP_EXPIRY_S:
            raise ValueError(f"period_s must be in (0, {TELEOP_EXPIRY_S}), got {period_s}")
        end = time.monotonic() + duration_s
        answer = self.teleop(linear_mps, angular_radps)
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            time.sleep(min(period_s, left))
            if time.monotonic() >= end:
                break
            answer = self.teleop(linear_mps, angular_radps)
        if stop:
            answer = self.teleop(0.0, 0.0)
        return answer

    def estop(self) -> Json:
        """Latches the emergency stop (open to anyone who can reach the robot)."""
        return self._json("POST", "/api/v1/estop")

    def release_estop(self) -> Json:
        """Releases the e-stop; nothing moves by itself afterwards."""
        return self._json("POST", "/api/v1/estop/release")

    # --- Workspaces, routes, plans ------------------------------------------

    def workspaces(self) -> list[Json]:
        """The workspaces: ``[{"id", "name", "created_unix_ms"}]``."""
        return self._json("GET", "/api/v1/workspaces")["workspaces"]

    def create_workspace(self, name: str) -> Json:
        """Creates a named place routes start and end at; ``{"id", "name", ...}``."""
        return self._json("POST", "/api/v1/workspaces", {"name": name})

    def routes(self, page_limit: Optional[int] = None) -> list[Json]:
        """Every route of the library (see :meth:`route`), by id, over every page."""
        return self._all("/api/v1/routes", "routes", page_limit)

    def route(self, route_id: int) -> Json:
        """One route: ``name``, workspace ids, ``length_m``, ``current_version``,
        ``complete``, ``in_use_by``, ``statistics`` (viewframes, landmarks,
        nodes, bytes, height), ``parameters``."""
        return self._json("GET", f"/api/v1/routes/{int(route_id)}")

    def route_with_etag(self, route_id: int) -> tuple[Json, Optional[str]]:
        """The route and its ``ETag`` header (None from a server that sends none),
        to pass as ``if_match`` so a change made meanwhile is refused (412)."""
        answer = self.request("GET", f"/api/v1/routes/{int(route_id)}")
        return answer.json(), answer.headers.get("etag")

    def rename_route(self, route_id: int, name: str, if_match: Optional[str] = None) -> Json:
        """Renames a route; answers the route."""
        return self._json("PATCH", f"/api/v1/routes/{int(route_id)}", {"name": name},
                          headers=self._if_match(if_match))

    def delete_route(self, route_id: int, if_match: Optional[str] = None) -> None:
        """Deletes a route with its versions and runs (409 while it is in use)."""
        self.request("DELETE", f"/api/v1/routes/{int(route_id)}", headers=self._if_match(if_match))

    def route_tree(self, route_id: int, version: Optional[int] = None) -> Json:
        """The Landmark-Tree for drawing: ``height``, ``levels``, ``nodes``,
        ``viewframes`` (with ``position`` in metres in the route's frame when known)."""
        return self._json("GET", f"/api/v1/routes/{int(route_id)}/tree", query={"version": version})

    def route_versions(self, route_id: int) -> list[Json]:
        """Stored versions (``version``, ``origin``, ``current``, ``statistics``)."""
        return self._json("GET", f"/api/v1/routes/{int(route_id)}/versions")["versions"]

    def restore_version(self, route_id: int, version: int, if_match: Optional[str] = None) -> Json:
        """Makes ``version`` the current one again (undo of a prune); answers the route."""
        return self._json("POST", f"/api/v1/routes/{int(route_id)}/versions/{int(version)}/restore",
                          headers=self._if_match(if_match))

    def route_runs(self, route_id: int, page_limit: Optional[int] = None) -> list[Json]:
        """The run logs of a route's repeats (``outcome``, ``metrics``, ``reverse``,
        ``trim_levels``, ``started_unix_ms``, ``ended_unix_ms``)."""
        return self._all(f"/api/v1/routes/{int(route_id)}/runs", "runs", page_limit)

    def run_trace(self, route_id: int, run_id: int) -> Json:
        """A repeat's trace: ``columns`` and ``samples`` (one every fifth frame:
        ``t_s``, ``sim_time_s``, ``mode``, ``viewframe``, ``matches``, ``k``,
        ``delta_t``, the command, the odometry and, simulated, the true pose;
        an absent value is ``None``)."""
        return self._json("GET", f"/api/v1/routes/{int(route_id)}/runs/{int(run_id)}/trace")

    def run_trace_csv(self, route_id: int, run_id: int) -> str:
        """The same trace as CSV text (a header row, then one row a sample)."""
        return self.request("GET", f"/api/v1/routes/{int(route_id)}/runs/{int(run_id)}/trace",
                            query={"format": "csv"},
                            headers={"Accept": "text/csv"}).body.decode("utf-8")

    def route_geometry(self, route_id: int, geojson: bool = False,
                       version: Optional[int] = None) -> Json:
        """Where the route's viewframes were recorded and the path through them,
        in the route frame (metres from where the teach began; ``None`` where a
        position is unknown). ``geojson`` answers a GeoJSON FeatureCollection
        in the same local metres (not longitude/latitude)."""
        return self._json("GET", f"/api/v1/routes/{int(route_id)}/geometry",
                          query={"format": "geojson" if geojson else None, "version": version},
                          headers={"Accept": "application/geo+json, application/json"})

    def route_plot_png(self, route_id: int, runs: Optional[int] = None,
                       width_px: Optional[int] = None, height_px: Optional[int] = None) -> bytes:
        """A top-down PNG of the taught route and its last ``runs`` repeats (default 5)."""
        return self.request("GET", f"/api/v1/routes/{int(route_id)}/plot.png",
                            query={"runs": runs, "width_px": width_px, "height_px": height_px},
                            headers={"Accept": "image/png"}).body

    def export_route(self, route_id: int) -> bytes:
        """The route's file (``.ltnavroute`` bytes) for :meth:`import_route` elsewhere."""
        return self.request("GET", f"/api/v1/routes/{int(route_id)}/export",
                            headers={"Accept": "application/octet-stream"}).body

    def import_route(self, data: bytes, from_workspace_id: Optional[int] = None,
                     to_workspace_id: Optional[int] = None) -> Json:
        """Adds an exported route file as a new route (201); answers the route."""
        return self._json("POST", "/api/v1/routes/import", data=bytes(data),
                          content_type="application/octet-stream",
                          query={"from_workspace_id": from_workspace_id,
                                 "to_workspace_id": to_workspace_id})

    def prune_preview(self, route_id: int, levels: Optional[int] = None,
                      budget_bytes: Optional[int] = None,
                      method: Optional[str] = None) -> Json:
        """What pruning would leave, changing nothing: ``rows`` of ``trim``,
        ``viewframes``, ``landmarks``, ``bytes``, ``memory_pct``,
        ``min_viewframe_landmarks``, ``homing_ok``, ``predicted_success``,
        ``followable`` (predicted success >= 0.9) — one per possible cut when
        neither ``levels`` nor ``budget_bytes`` is given. ``method`` "value"
        (with ``budget_bytes``) previews pruning by value instead of levels."""
        body: Json = {"dry_run": True}
        if levels is not None:
            body["levels"] = levels
        if budget_bytes is not None:
            body["budget_bytes"] = budget_bytes
        if method is not None:
            body["method"] = method
        return self._json("POST", f"/api/v1/routes/{int(route_id)}/prune", body)

    def prune(self, route_id: int, levels: Optional[int] = None,
              budget_bytes: Optional[int] = None, if_match: Optional[str] = None,
              method: Optional[str] = None) -> Json:
        """Stores a pruned map as a new version (cut ``levels`` lowest tree levels,
        or down to ``budget_bytes``: by whole levels, or with ``method="value"``
        least valuable landmarks first); answers ``{"version", "route"}``.
        ``if_match`` (an ETag from :meth:`route_with_etag`) refuses the prune
        when the route changed since it was read, on a server that honours it."""
        if (levels is None) == (budget_bytes is None):
            raise ValueError("give levels or budget_bytes (exactly one)")
        if method not in (None, "levels", "value"):
            raise ValueError("method must be levels or value")
        if method == "value" and budget_bytes is None:
            raise ValueError("method value needs budget_bytes")
        body: Json = {"levels": levels} if levels is not None else {"budget_bytes": budget_bytes}
        if method is not None:
            body["method"] = method
        return self._json("POST", f"/api/v1/routes/{int(route_id)}/prune", body,
                          headers=self._if_match(if_match))

    def plan(self, from_workspace_id: int, to_workspace_id: int, by: str = "length") -> Json:
        """The cheapest chain of routes between two workspaces (``by`` length or
        viewframes): ``legs`` of ``route_id``, ``reverse``, workspace ids;
        ``length_m``, ``viewframes``. 404 when no chain exists."""
        return self._json("GET", "/api/v1/plan", query={"from_workspace_id": from_workspace_id,
                                                        "to_workspace_id": to_workspace_id,
                                                        "by": by})

    # --- Teach, repeat, missions ------------------------------------------

    def teach(self, name: str, from_workspace_id: Optional[int] = None,
              to_workspace_id: Optional[int] = None, budget_bytes: Optional[int] = None,
              delta_t_threshold: Optional[float] = None) -> Operation:
        """Starts teaching a route (202, an operation in state ``running``). Drive
        meanwhile with :meth:`drive` or :meth:`teleop`; :meth:`stop_teach` saves."""
        body: Json = {"name": name}
        for key, value in (("from_workspace_id", from_workspace_id),
                           ("to_workspace_id", to_workspace_id),
                           ("budget_bytes", budget_bytes),
                           ("delta_t_threshold", delta_t_threshold)):
            if value is not None:
                body[key] = value
        return self._json("POST", "/api/v1/teach", body)

    def stop_teach(self, operation_id: Optional[int] = None) -> Operation:
        """Saves the route being taught; the answer is the teach operation,
        ``succeeded``, with ``result.route_id`` the new route's id.
        ``operation_id`` names the teach meant, on a server that accepts it."""
        return self._json("POST", "/api/v1/teach/stop", self._action_body(operation_id))

    def cancel_teach(self, operation_id: Optional[int] = None) -> Operation:
        """Drops the route being taught (the operation ends ``cancelled``)."""
        return self._json("POST", "/api/v1/teach/cancel", self._action_body(operation_id))

    def interrupted_teaches(self) -> list[Json]:
        """Teaches a crash or power cut cut short, checkpointed per viewframe."""
        return self._json("GET", "/api/v1/teach/interrupted")["teaches"]

    def finish_interrupted(self, teach_id: int) -> Json:
        """Saves an interrupted teach as a route as it is: ``{"route_id"}``."""
        return self._json("POST", f"/api/v1/teach/interrupted/{int(teach_id)}/finish")

    def resume_interrupted(self, teach_id: int) -> Operation:
        """Continues an interrupted teach (a new teach operation)."""
        return self._json("POST", f"/api/v1/teach/interrupted/{int(teach_id)}/resume")

    def discard_interrupted(self, teach_id: int) -> None:
        """Forgets an interrupted teach."""
        self.request("DELETE", f"/api/v1/teach/interrupted/{int(teach_id)}")

    def repeat(self, route_id: int, reverse: bool = False, trim_levels: int = 0) -> Operation:
        """Drives a stored route, forwards or ``reverse`` (back to its start), with
        its map cut by ``trim_levels`` levels in memory (0..64): an operation."""
        return self._json("POST", "/api/v1/repeat",
                          {"route_id": int(route_id),
                           "direction": "reverse" if reverse else "forward",
                           "trim_levels": int(trim_levels)})

    def pause_repeat(self, operation_id: Optional[int] = None) -> Operation:
        """Holds the robot; the operation goes ``paused``."""
        return self._json("POST", "/api/v1/repeat/pause", self._action_body(operation_id))

    def resume_repeat(self, operation_id: Optional[int] = None) -> Operation:
        """Continues a paused repeat."""
        return self._json("POST", "/api/v1/repeat/resume", self._action_body(operation_id))

    def stop_repeat(self, operation_id: Optional[int] = None) -> Operation:
        """Ends the repeat (the operation ends ``cancelled``; the run is logged)."""
        return self._json("POST", "/api/v1/repeat/stop", self._action_body(operation_id))

    def mission(self, from_workspace_id: int, to_workspace_id: int, by: str = "length",
                budget_pct: Optional[float] = None) -> Operation:
        """Plans a chain of routes (see :meth:`plan`) and repeats them in order:
        an operation with ``legs`` and the running ``leg``. With ``budget_pct``
        (in (0, 100]) each leg repeats its route pruned by value in memory to
        that percent of its bytes (each leg then shows ``map_bytes`` and
        ``predicted_success``); the stored routes stay as they are."""
        body: Json = {"from_workspace_id": from_workspace_id,
                      "to_workspace_id": to_workspace_id, "by": by}
        if budget_pct is not None:
            body["budget_pct"] = budget_pct
        return self._json("POST", "/api/v1/missions", body)

    # --- Operations -----------------------------------------------------------

    def operations(self, page_limit: Optional[int] = None) -> list[Operation]:
        """Recent operations, newest first, over every page."""
        return self._all("/api/v1/operations", "operations", page_limit)

    def operation(self, operation_id: int) -> Operation:
        """One operation (404 for an unknown id)."""
        return self._json("GET", f"/api/v1/operations/{int(operation_id)}")

    def cancel_operation(self, operation_id: int) -> Operation:
        """Cancels a running operation (409 when it is already over)."""
        return self._json("DELETE", f"/api/v1/operations/{int(operation_id)}")

    def wait_for_operation(self, operation_id: int, states: Sequence[str] = ("succeeded",),
                           timeout_s: float = 300.0, poll_s: float = 0.2) -> Operation:
        """Polls the operation every ``poll_s`` seconds until its state is one of
        ``states`` and returns it. Raises :class:`OperationFailed` when it ends
        in another final state (``failed``, ``cancelled``; its ``problem`` says
        why) and ``TimeoutError`` after ``timeout_s`` seconds. Pass
        ``states=TERMINAL_STATES`` to get the operation however it ends."""
        if isinstance(states, str):
            states = (states,)
        deadline = time.monotonic() + timeout_s
        while True:
            op = self.operation(operation_id)
            state = op.get("state")
            if state in states:
                return op
            if state in TERMINAL_STATES:
                raise OperationFailed(op)
            if time.monotonic() >= deadline:
                raise TimeoutError(f"operation {operation_id} still {state} after {timeout_s} s "
                                   f"(waiting for {', '.join(states)})")
            time.sleep(poll_s)

    # --- Stream -------------------------------------------------------------

    def stream(self, topics: Optional[Iterable[str]] = None, decimate: Optional[int] = None,
               ticket: Optional[str] = None) -> "Stream":
        """Opens the WebSocket stream: a hello, then telemetry (at the camera rate)
        and events by default. ``topics`` (telemetry, truth, events) and
        ``decimate`` (every N-th telemetry) are subscribed right away. With a
        token the handshake carries it; ``ticket`` (from :meth:`auth_ticket`)
        is the alternative. The connection and handshake take at most the
        client's ``timeout_s``. Use as a context manager and iterate messages
        (iteration waits for ever; :meth:`Stream.recv` takes a timeout)."""
        return Stream(self, topics=topics, decimate=decimate, ticket=ticket,
                      timeout_s=self.timeout_s)


class Stream:
    """The ``/api/v1/stream`` WebSocket (RFC 6455, text frames of JSON).

    ``for message in stream`` yields each message as a dict until the server
    closes; :meth:`recv` waits at most a given time; :meth:`events` yields
    only ``{"type": "event"}`` messages. The first message is the ``hello``
    (``topics``, ``subscribed``).
    """

    _GUID = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"
    _MAX_MESSAGE_BYTES = 16 * 1024 * 1024

    def __init__(self, client: Client, topics: Optional[Iterable[str]] = None,
                 decimate: Optional[int] = None, ticket: Optional[str] = None,
                 timeout_s: float = 10.0) -> None:
        self.hello: Optional[Json] = None
        self._buffer = bytearray()
        self._fragments: list[bytes] = []
        self._closed = False
        target = client._prefix + "/api/v1/stream"
        if ticket:
            target += "?" + urllib.parse.urlencode({"ticket": ticket})
        sock = socket.create_connection((client._host, client._port), timeout=timeout_s)
        if client._secure:
            sock = ssl.create_default_context().wrap_socket(sock, server_hostname=client._host)
        self._sock = sock
        try:
            self._handshake(client, target)
            if topics is not None or decimate is not None:
                self.subscribe(list(topics or []), decimate)
        except BaseException:
            self._sock.close()
            raise

    def _handshake(self, client: Client, target: str) -> None:
        key = base64.b64encode(os.urandom(16)).decode()
        host = client._host if ":" not in client._host else f"[{client._host}]"
        default_port = 443 if client._secure else 80
        host_header = host if client._port == default_port else f"{host}:{client._port}"
        lines = [f"GET {target} HTTP/1.1", f"Host: {host_header}", "Upgrade: websocket",
                 "Connection: Upgrade", f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"]
        if client.token:
            lines.append(f"Authorization: Bearer {client.token}")
        self._sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        while b"\r\n\r\n" not in self._buffer:
            if len(self._buffer) > 65536:
                raise ConnectionError("stream handshake: the answer's headers are too long")
            self._fill()
        head, _, rest = bytes(self._buffer).partition(b"\r\n\r\n")
        self._buffer = bytearray(rest)
        status_line, *header_lines = head.decode("iso-8859-1").split("\r\n")
        parts = status_line.split(" ", 2)
        status = int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else 0
        headers = {}
        for line in header_lines:
            name, _, value = line.partition(":")
            headers[name.strip().lower()] = value.strip()
        if status != 101:
            length = int(headers.get("content-length", "0") or 0)
            while len(self._buffer) < length:
                if not self._fill(allow_eof=True):
                    break
            raise ApiError.from_answer(status, bytes(self._buffer[:length]),
                                       headers.get("content-type", ""), "GET", target, headers)
        accept = base64.b64encode(hashlib.sha1((key + self._GUID).encode()).digest()).decode()
        if headers.get("sec-websocket-accept") != accept:
            raise ConnectionError("stream handshake: wrong Sec-WebSocket-Accept")

    def __enter__(self) -> "Stream":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __iter__(self) -> Iterator[Json]:
        while True:
            try:
                message = self.recv(timeout_s=None)
            except StreamClosed:
                return
            if message is not None:
                yield message

    def events(self, timeout_s: Optional[float] = None) -> Iterator[Json]:
        """Yields the event messages (``mode``, ``viewframe_switch``, ``lost``,
        ``goal_reached``, ``mission_progress``, ``operation``, ...) until the
        stream closes or, with ``timeout_s``, no message came for that long."""
        while True:
            try:
                message = self.recv(timeout_s=timeout_s)
            except StreamClosed:
                return
            if message is None:
                return
            if message.get("type") == "event":
                yield message

    def subscribe(self, topics: Sequence[str], decimate: Optional[int] = None) -> None:
        """Adds topics (telemetry, truth, events); ``decimate`` N keeps every N-th
        telemetry message (1..1000). The server answers ``{"type": "subscribed"}``
        (or ``{"type": "error", "detail"}``) in the stream."""
        message: Json = {"op": "subscribe", "topics": list(topics)}
        if decimate is not None:
            message["decimate"] = int(decimate)
        self.send(message)

    def unsubscribe(self, topics: Sequence[str]) -> None:
        """Drops topics."""
        self.send({"op": "unsubscribe", "topics": list(topics)})

    def send(self, message: Json) -> None:
        """Sends one JSON message as a text frame."""
        self._send_frame(0x1, json.dumps(message).encode("utf-8"))

    def recv(self, timeout_s: Optional[float] = 10.0) -> Optional[Json]:
        """The next message as a dict, or None when none came within ``timeout_s``
        seconds (None: wait for ever). Raises :class:`StreamClosed` once the
        server closed the stream."""
        if self._closed:
            raise StreamClosed(None, "closed")
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            frame = self._parse_frame()
            if frame is None:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    return None
                self._sock.settimeout(left)
                try:
                    if not self._fill(allow_eof=True):
                        self._closed = True
                        raise StreamClosed(None, "connection ended")
                except (socket.timeout, TimeoutError):
                    return None
                continue
            fin, opcode, payload = frame
            if opcode == 0x9:  # ping
                self._send_frame(0xA, payload)
            elif opcode == 0xA:  # pong
                pass
            elif opcode == 0x8:  # close
                code = struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else None
                reason = payload[2:].decode("utf-8", "replace")
                try:
                    self._send_frame(0x8, payload[:2])
                except OSError:
                    pass
                self._closed = True
                self._sock.close()
                raise StreamClosed(code, reason)
            elif opcode in (0x0, 0x1, 0x2):
                self._fragments.append(payload)
                if sum(len(f) for f in self._fragments) > self._MAX_MESSAGE_BYTES:
                    raise ConnectionError("stream message larger than 16 MiB")
                if fin:
                    data = b"".join(self._fragments)
                    self._fragments = []
                    message = json.loads(data.decode("utf-8"))
                    if self.hello is None and message.get("type") == "hello":
                        self.hello = message
                    return message
            else:
                raise ConnectionError(f"stream: unknown WebSocket opcode {opcode}")

    def close(self) -> None:
        """Sends a close frame (1000) and closes the socket."""
        if self._closed:
            return
        self._closed = True
        try:
            self._send_frame(0x8, struct.pack("!H", 1000))
        except OSError:
            pass
        self._sock.close()

    def _fill(self, allow_eof: bool = False) -> bool:
        chunk = self._sock.recv(65536)
        if not chunk:
            if allow_eof:
                return False
            raise ConnectionError("the server closed the connection during the handshake")
        self._buffer += chunk
        return True

    # A whole frame from the buffer, or None when more bytes are needed.
    def _parse_frame(self) -> Optional[tuple[bool, int, bytes]]:
        buf = self._buffer
        if len(buf) < 2:
            return None
        fin = bool(buf[0] & 0x80)
        opcode = buf[0] & 0x0F
        masked = bool(buf[1] & 0x80)
        length = buf[1] & 0x7F
        pos = 2
        if length == 126:
            if len(buf) < 4:
                return None
            length = struct.unpack("!H", buf[2:4])[0]
            pos = 4
        elif length == 127:
            if len(buf) < 10:
                return None
            length = struct.unpack("!Q", buf[2:10])[0]
            pos = 10
        if length > self._MAX_MESSAGE_BYTES:
            raise ConnectionError(f"stream frame of {length} bytes is too large")
        mask = b""
        if masked:  # servers do not mask, but a masked frame is still readable
            if len(buf) < pos + 4:
                return None
            mask = bytes(buf[pos:pos + 4])
            pos += 4
        if len(buf) < pos + length:
            return None
        payload = bytes(buf[pos:pos + length])
        del buf[:pos + length]
        if masked:
            payload = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        return fin, opcode, payload

    def _send_frame(self, opcode: int, payload: bytes) -> None:
        header = bytearray([0x80 | opcode])
        n = len(payload)
        if n < 126:
            header.append(0x80 | n)
        elif n < 65536:
            header.append(0x80 | 126)
            header += struct.pack("!H", n)
        else:
            header.append(0x80 | 127)
            header += struct.pack("!Q", n)
        mask = os.urandom(4)  # a client masks every frame (RFC 6455 section 5.3)
        header += mask
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self._sock.sendall(bytes(header) + masked)


# --- Command line ---------------------------------------------------------

def _print_json(value: Any) -> None:
    sys.stdout.write(json.dumps(value, indent=2, sort_keys=True) + "\n")
    sys.stdout.flush()


def _note(text: str) -> None:
    sys.stderr.write(f"ltnav_client: {text}\n")
    sys.stderr.flush()


def _argument(parse: Callable[[str], Any], accept: Callable[[Any], bool], what: str):
    """An argparse type: `parse(text)` when `accept` takes it, else "must be WHAT"."""
    def convert(text: str) -> Any:
        try:
            value = parse(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if not accept(value):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
        return value
    return convert


_positive_int = _argument(int, lambda v: v > 0, "a positive integer")
_nonnegative_int = _argument(int, lambda v: v >= 0, "an integer >= 0")
_nonnegative_float = _argument(float, lambda v: 0 <= v < float("inf"), "a finite number >= 0")


_float = _argument(float, math.isfinite, "a finite number")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ltnav_client.py",
        description="Script the ltnav robot through its REST API. Prints the server's JSON "
                    "answer on stdout (stream: one JSON message per line); messages go to "
                    "stderr. Exit codes: 0 ok, 1 API or run-time error (the problem JSON "
                    "on stderr), 2 bad usage.")
    p.add_argument("--url", default=os.environ.get("LTNAV_URL", "http://127.0.0.1:8080"),
                   help="the server (default $LTNAV_URL or http://127.0.0.1:8080)")
    p.add_argument("--token-file", metavar="FILE",
                   help="file whose first line is the bearer token (needed for state changes "
                        "when the server requires auth)")
    p.add_argument("--timeout-s", type=_positive_float_arg, default=10.0,
                   help="per-request timeout in seconds (default 10)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    sub.add_parser("health", help="GET /api/v1/health")
    sub.add_parser("status", help="GET /api/v1/status: the robot loop")
    sub.add_parser("workspaces", help="list the workspaces")
    s = sub.add_parser("workspace-create", help="create a workspace")
    s.add_argument("name")
    sub.add_parser("routes", help="list the routes")
    s = sub.add_parser("route", help="one route")
    s.add_argument("id", type=_positive_int)
    s = sub.add_parser("plan", help="the chain of routes between two workspaces")
    s.add_argument("from_workspace_id", type=_positive_int)
    s.add_argument("to_workspace_id", type=_positive_int)
    s.add_argument("--by", choices=("length", "viewframes"), default="length")

    s = sub.add_parser("teach", help="start teaching a route; optionally drive and stop")
    s.add_argument("name")
    s.add_argument("--from-workspace", type=_positive_int, metavar="ID")
    s.add_argument("--to-workspace", type=_positive_int, metavar="ID")
    s.add_argument("--drive-s", type=_nonnegative_float, default=0.0, metavar="S",
                   help="drive by teleop for S wall seconds after starting (default 0)")
    s.add_argument("--linear-mps", type=_float, default=0.2, metavar="V",
                   help="forward speed while driving, m/s (default 0.2)")
    s.add_argument("--angular-radps", type=_float, default=0.0, metavar="W",
                   help="turn rate while driving, rad/s (default 0)")
    s.add_argument("--stop", action="store_true",
                   help="after driving, stop the teach (save the route) and print that answer")
    sub.add_parser("stop-teach", help="save the route being taught")
    sub.add_parser("cancel-teach", help="drop the route being taught")

    s = sub.add_parser("repeat", help="repeat a route")
    s.add_argument("id", type=_positive_int)
    s.add_argument("--reverse", action="store_true", help="drive it back to its start")
    s.add_argument("--trim", type=_nonnegative_int, default=0, metavar="N",
                   help="cut N tree levels in memory first (default 0)")
    s.add_argument("--wait", action="store_true",
                   help="wait until it ends; exit 1 unless it succeeded")
    s.add_argument("--wait-timeout-s", type=_positive_float_arg, default=300.0, metavar="S")
    sub.add_parser("pause", help="pause the repeat")
    sub.add_parser("resume", help="resume the paused repeat")
    sub.add_parser("stop-repeat", help="stop the repeat")
    s = sub.add_parser("mission", help="plan and repeat a chain of routes")
    s.add_argument("from_workspace_id", type=_positive_int)
    s.add_argument("to_workspace_id", type=_positive_int)
    s.add_argument("--wait", action="store_true",
                   help="wait until it ends; exit 1 unless it succeeded")
    s.add_argument("--wait-timeout-s", type=_positive_float_arg, default=600.0, metavar="S")

    sub.add_parser("estop", help="latch the emergency stop")
    sub.add_parser("release", help="release the emergency stop")
    sub.add_parser("operations", help="list the operations, newest first")
    s = sub.add_parser("operation", help="one operation")
    s.add_argument("id", type=_positive_int)
    s = sub.add_parser("wait", help="wait until an operation ends; exit 1 unless it succeeded")
    s.add_argument("id", type=_positive_int)
    s.add_argument("--timeout-s", dest="wait_timeout_s", type=_positive_float_arg,
                   default=300.0, metavar="S")
    s = sub.add_parser("export", help="write a route's file")
    s.add_argument("id", type=_positive_int)
    s.add_argument("--out", required=True, metavar="FILE")
    s = sub.add_parser("import", help="add a route file as a new route")
    s.add_argument("file")
    s.add_argument("--from-workspace", type=_positive_int, metavar="ID")
    s.add_argument("--to-workspace", type=_positive_int, metavar="ID")
    s = sub.add_parser("runs", help="a route's run logs")
    s.add_argument("id", type=_positive_int)
    s = sub.add_parser("trace", help="a run's trace (JSON, or --csv)")
    s.add_argument("id", type=_positive_int, help="route id")
    s.add_argument("run_id", type=_positive_int)
    s.add_argument("--csv", action="store_true", help="print the CSV text instead of JSON")
    s = sub.add_parser("geometry", help="a route's viewframe positions and path (route frame)")
    s.add_argument("id", type=_positive_int)
    s.add_argument("--geojson", action="store_true")
    s = sub.add_parser("plot", help="write a route's plot as PNG")
    s.add_argument("id", type=_positive_int)
    s.add_argument("--out", required=True, metavar="FILE")
    s.add_argument("--runs", type=_nonnegative_int, metavar="N")
    s = sub.add_parser("stream", help="print stream messages, one JSON per line")
    s.add_argument("--count", type=_positive_int, metavar="N",
                   help="stop after N messages (default: until interrupted)")
    s.add_argument("--topics", metavar="T,T",
                   help="subscribe to these too (telemetry, truth, events)")
    s.add_argument("--decimate", type=_positive_int, metavar="N")
    return p


def _positive_float_arg(text: str) -> float:
    value = _nonnegative_float(text)
    if value == 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _finished(op: Operation) -> int:
    """Prints an ended operation; 0 when it succeeded, else 1 with its problem on stderr."""
    _print_json(op)
    if op.get("state") == "succeeded":
        return 0
    sys.stderr.write(json.dumps(op.get("error") or {"detail": op.get("message", "")}) + "\n")
    return 1


def _wait(client: Client, op: Operation, timeout_s: float) -> int:
    _note(f"waiting for operation {op['id']} ({op.get('kind')})")
    ended = client.wait_for_operation(op["id"], TERMINAL_STATES, timeout_s=timeout_s)
    return _finished(ended)


def _run(args: argparse.Namespace, client: Client) -> int:
    c = args.command
    if c == "health":
        _print_json(client.health())
    elif c == "status":
        _print_json(client.status())
    elif c == "workspaces":
        _print_json({"workspaces": client.workspaces()})
    elif c == "workspace-create":
        _print_json(client.create_workspace(args.name))
    elif c == "routes":
        _print_json({"routes": client.routes()})
    elif c == "route":
        _print_json(client.route(args.id))
    elif c == "plan":
        _print_json(client.plan(args.from_workspace_id, args.to_workspace_id, by=args.by))
    elif c == "teach":
        op = client.teach(args.name, args.from_workspace, args.to_workspace)
        _note(f"teaching as operation {op['id']}")
        if args.drive_s > 0:
            _note(f"driving {args.drive_s} s at {args.linear_mps} m/s, {args.angular_radps} rad/s")
            client.drive(args.drive_s, args.linear_mps, args.angular_radps)
        if args.stop:
            _print_json(client.stop_teach())
        else:
            _print_json(client.operation(op["id"]))
    elif c == "stop-teach":
        _print_json(client.stop_teach())
    elif c == "cancel-teach":
        _print_json(client.cancel_teach())
    elif c == "repeat":
        op = client.repeat(args.id, reverse=args.reverse, trim_levels=args.trim)
        if args.wait:
            return _wait(client, op, args.wait_timeout_s)
        _print_json(op)
    elif c == "pause":
        _print_json(client.pause_repeat())
    elif c == "resume":
        _print_json(client.resume_repeat())
    elif c == "stop-repeat":
        _print_json(client.stop_repeat())
    elif c == "mission":
        op = client.mission(args.from_workspace_id, args.to_workspace_id)
        if args.wait:
            return _wait(client, op, args.wait_timeout_s)
        _print_json(op)
    elif c == "estop":
        _print_json(client.estop())
    elif c == "release":
        _print_json(client.release_estop())
    elif c == "operations":
        _print_json({"operations": client.operations()})
    elif c == "operation":
        _print_json(client.operation(args.id))
    elif c == "wait":
        return _wait(client, client.operation(args.id), args.wait_timeout_s)
    elif c == "export":
        data = client.export_route(args.id)
        with open(args.out, "wb") as f:
            f.write(data)
        _print_json({"route_id": args.id, "file": args.out, "bytes": len(data)})
    elif c == "import":
        with open(args.file, "rb") as f:
            data = f.read()
        _print_json(client.import_route(data, args.from_workspace, args.to_workspace))
    elif c == "runs":
        _print_json({"route_id": args.id, "runs": client.route_runs(args.id)})
    elif c == "trace":
        if args.csv:
            sys.stdout.write(client.run_trace_csv(args.id, args.run_id))
        else:
            _print_json(client.run_trace(args.id, args.run_id))
    elif c == "geometry":
        _print_json(client.route_geometry(args.id, geojson=args.geojson))
    elif c == "plot":
        png = client.route_plot_png(args.id, runs=args.runs)
        with open(args.out, "wb") as f:
            f.write(png)
        _print_json({"route_id": args.id, "file": args.out, "bytes": len(png)})
    elif c == "stream":
        topics = [t for t in (args.topics or "").split(",") if t] or None
        with client.stream(topics=topics, decimate=args.decimate) as stream:
            seen = 0
            for message in stream:
                sys.stdout.write(json.dumps(message, sort_keys=True) + "\n")
                sys.stdout.flush()
                seen += 1
                if args.count is not None and seen >= args.count:
                    break
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)  # exits 2 with a message on bad usage
    token = None
    if args.token_file:
        try:
            with open(args.token_file, encoding="utf-8") as f:
                token = f.readline().strip()
        except OSError as e:
            parser.error(f"--token-file {args.token_file}: {e.strerror or e}")
        if not token:
            parser.error(f"--token-file {args.token_file}: the first line is empty")
    try:
        client = Client(args.url, token=token, timeout_s=args.timeout_s)
    except ValueError as e:
        parser.error(f"--url: {e}")
    try:
        return _run(args, client)
    except ApiError as e:
        _note(str(e))
        sys.stderr.write(json.dumps(e.problem) + "\n")
        return 1
    except OperationFailed as e:
        _note(str(e))
        sys.stderr.write(json.dumps(e.problem or {}) + "\n")
        return 1
    except (OSError, TimeoutError, StreamClosed, ValueError) as e:
        _note(f"{type(e).__name__}: {e} (url {args.url})")
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
