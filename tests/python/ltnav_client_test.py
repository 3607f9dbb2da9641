#!/usr/bin/env python3
"""ltnav_client_test.py LTNAV_BINARY — proto/python/ltnav_client.py against a real server.

Starts `ltnav serve` three times on loopback port 0 with the simulator at
--sim-speed 4 (each on its own data folder): twice without auth (the module,
the command line), once with --auth-required=true and a token. Drives the
planner's loop through the module (workspaces, teach by teleop, stop, repeat,
wait, runs, export/import, prune preview, plan, mission, the stream) and
through the command line (the same loop, export/import, exit codes, only
JSON on stdout), and checks that
errors come back as ApiError with the problem, and 401 without the token.

Run by ctest one test class at a time (tests/CMakeLists.txt, label api:
ltnav_client_test.py LTNAV_BINARY CLASS); prints unittest's summary and
a closing line "N passed, N failed". Exit 0 only when every test passed.
"""

from __future__ import annotations

import json
import math
import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest
from typing import Any, Optional

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CLIENT_PY = os.path.join(ROOT, "proto", "python", "ltnav_client.py")
# No __pycache__ in proto/: the package installs that folder wholesale.
sys.dont_write_bytecode = True
sys.path.insert(0, os.path.dirname(CLIENT_PY))

import ltnav_client as lc  # noqa: E402

BINARY = ""  # set from argv in main()
TOKEN = "python-client-test-token-0123456789"
STARTUP_TIMEOUT_S = 60.0  # a loaded CI machine starts slowly
REPEAT_TIMEOUT_S = 90.0
DRIVE_MPS = 0.3
# The teaches of the module's and the command line's loops drive this far
# (a few viewframes), measured on the simulator's true pose: how far a drive
# of so many wall seconds gets depends on how fast the machine runs the
# simulator (--sim-speed is what it may reach, not what it must).
TEACH_M = 1.5
# The auth test's teach drives by wall time (the command line's --drive-s);
# nothing it checks depends on how far that got. 1.25 s at 0.3 m/s is about
# 1.5 m at --sim-speed 4.
DRIVE_S = 1.25


# The server gets SIGKILL when this script dies without stopping it (killed
# by a timeout, a crash): setpriv execs it with the parent-death signal set.
DIE_WITH_PARENT = (["setpriv", "--pdeathsig", "KILL"] if shutil.which("setpriv") else [])


class Server:
    """`ltnav serve --port 0` in a temporary folder; `url` once it listens."""

    def __init__(self, extra: list[str]) -> None:
        self.dir = tempfile.mkdtemp(prefix="ltnav-pyclient-")
        self.stderr_path = os.path.join(self.dir, "stderr.log")
        args = [*DIE_WITH_PARENT, BINARY, "serve", "--port", "0", "--data",
                os.path.join(self.dir, "data"), "--sim-speed", "4", *extra]
        self._stderr = open(self.stderr_path, "wb")
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=self._stderr)
        lines: "queue.Queue[bytes]" = queue.Queue()
        threading.Thread(target=lambda: lines.put(self.proc.stdout.readline()),
                         daemon=True).start()
        try:
            line = lines.get(timeout=STARTUP_TIMEOUT_S).decode().strip()
        except queue.Empty:
            line = ""
        if not line.startswith("listening on http://"):
            self.stop()
            raise RuntimeError(f"ltnav serve did not start within {STARTUP_TIMEOUT_S} s "
                               f"(stdout {line!r}): {self.log()}")
        self.url = line.split()[-1]

    def log(self) -> str:
        try:
            with open(self.stderr_path, encoding="utf-8", errors="replace") as f:
                return f.read()[-4000:]
        except OSError:
            return ""

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self._stderr.close()
        shutil.rmtree(self.dir, ignore_errors=True)


class Recorder:
    """Every stream message, read on a thread of its own."""

    def __init__(self, stream: lc.Stream) -> None:
        self.stream = stream
        self.messages: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                m = self.stream.recv(timeout_s=0.1)
            except (lc.StreamClosed, OSError):
                return
            if m is not None:
                with self._lock:
                    self.messages.append(m)

    def snapshot(self) -> list[dict[str, Any]]:
        with self._lock:
            return list(self.messages)

    def wait_event(self, event: str, operation_id: int, timeout_s: float = 10.0) -> Optional[dict]:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            for m in self.snapshot():
                if (m.get("type") == "event" and m.get("event") == event
                        and m.get("operation_id") == operation_id):
                    return m
            time.sleep(0.05)
        return None

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.stream.close()


def distance(a: dict, b: dict) -> float:
    return math.hypot(a["x_m"] - b["x_m"], a["y_m"] - b["y_m"])


def wait_still(client: lc.Client, timeout_s: float = 10.0) -> None:
    end = time.monotonic() + timeout_s
    while abs(client.status()["speed_mps"]) > 1e-3 and time.monotonic() < end:
        time.sleep(0.05)


def drive_straight(client: lc.Client, distance_m: float, timeout_s: float = 60.0) -> None:
    """Drives straight ahead by teleop (renewed every 0.1 s, under the 0.5 s
    expiry) until the true pose is `distance_m` from where it started, then
    sends zero as an operator releasing the stick does and waits until the
    robot stands still."""
    start = client.status()["truth"]
    end = time.monotonic() + timeout_s
    while distance(client.status()["truth"], start) < distance_m and time.monotonic() < end:
        client.teleop(DRIVE_MPS)
        time.sleep(0.1)
    client.teleop(0.0, 0.0)
    wait_still(client)


class CliResult:
    def __init__(self, proc: subprocess.CompletedProcess) -> None:
        self.rc = proc.returncode
        self.stdout = proc.stdout
        self.stderr = proc.stderr

    def json(self) -> Any:
        return json.loads(self.stdout)

    def problem(self) -> dict:
        # The problem is the last line of stderr.
        return json.loads(self.stderr.strip().splitlines()[-1])

    def __repr__(self) -> str:
        return f"rc {self.rc}\nstdout: {self.stdout}\nstderr: {self.stderr}"


def cli(url: str, *args: str, token_file: Optional[str] = None, timeout_s: float = 120) -> CliResult:
    command = [sys.executable, CLIENT_PY, "--url", url]
    if token_file:
        command += ["--token-file", token_file]
    return CliResult(subprocess.run(command + list(args), capture_output=True, text=True,
                                    timeout=timeout_s))


class ServerTestCase(unittest.TestCase):
    """A server without auth of the class's own, and a client of it."""

    server: Server
    client: lc.Client

    @classmethod
    def setUpClass(cls) -> None:
        cls.server = Server([])
        # Stopped even when the rest of setUpClass fails.
        cls.addClassCleanup(cls.server.stop)
        cls.client = lc.Client(cls.server.url, timeout_s=10)


class PlannerTest(ServerTestCase):
    """The module's loop, its errors and the stream."""

    def assertProblem(self, error: lc.ApiError, status: int, type_: Optional[str] = None) -> None:
        self.assertEqual(error.status, status, error.problem)
        self.assertEqual(error.problem.get("status"), status)
        self.assertTrue(error.type.startswith("/problems/"), error.problem)
        if type_:
            self.assertEqual(error.type, type_)
        self.assertTrue(error.title)
        self.assertTrue(error.detail)

    def test_module_planners_loop(self) -> None:
        c = self.client
        self.assertEqual(c.health()["status"], "ok")
        self.assertEqual(c.auth(), {"required": False})
        recorder = Recorder(c.stream())
        try:
            a = c.create_workspace("py-dock")["id"]
            b = c.create_workspace("py-bench")["id"]
            self.assertEqual({w["id"] for w in c.workspaces()} & {a, b}, {a, b})
            home = c.status()["truth"]

            teach = c.teach("py-dock-bench", from_workspace_id=a, to_workspace_id=b)
            self.assertEqual((teach["kind"], teach["state"]), ("teach", "running"))
            drive_straight(c, TEACH_M)
            s = c.status()
            self.assertEqual(s["mode"], "teaching")
            self.assertEqual(s["operation_id"], teach["id"])
            self.assertGreaterEqual(distance(s["truth"], home), TEACH_M)  # the drive moved it
            stopped = c.stop_teach()
            self.assertEqual(stopped["state"], "succeeded", stopped)
            route_id = stopped["result"]["route_id"]
            self.assertEqual(c.operation(teach["id"])["result"]["route_id"], route_id)
            route = c.route(route_id)
            self.assertEqual((route["name"], route["complete"]), ("py-dock-bench", True))
            self.assertGreaterEqual(route["statistics"]["viewframes"], 2)

            # Back home in reverse; wait_for_operation returns the succeeded operation.
            rep = c.repeat(route_id, reverse=True)
            self.assertEqual((rep["kind"], rep["state"]), ("repeat", "running"))
            done = c.wait_for_operation(rep["id"], timeout_s=REPEAT_TIMEOUT_S)
            self.assertEqual(done["state"], "succeeded", done)
            self.assertEqual(done["result"]["outcome"], "reached")
            self.assertLess(distance(c.status()["truth"], home), 0.4)
            runs = c.route_runs(route_id)
            self.assertEqual([r["outcome"] for r in runs], ["reached"])
            self.assertIsNotNone(recorder.wait_event("goal_reached", rep["id"]),
                                 "no goal_reached event for the repeat on the stream")

            # The run's data out: trace (JSON and CSV), geometry, plot.
            trace = c.run_trace(route_id, runs[0]["id"])
            self.assertGreater(len(trace["samples"]), 3)
            self.assertEqual(set(trace["samples"][0]), set(trace["columns"]))
            self.assertIsNotNone(trace["samples"][-1]["sim_time_s"])
            csv_rows = c.run_trace_csv(route_id, runs[0]["id"]).splitlines()
            self.assertEqual(csv_rows[0].split(","), trace["columns"])
            self.assertEqual(len(csv_rows), len(trace["samples"]) + 1)
            geometry = c.route_geometry(route_id)
            self.assertEqual(geometry["positioned_viewframes"], route["statistics"]["viewframes"])
            self.assertEqual(c.route_geometry(route_id, geojson=True)["type"], "FeatureCollection")
            self.assertTrue(c.route_plot_png(route_id, runs=1).startswith(b"\x89PNG"))

            # Export, import as a second route between the same workspaces.
            data = c.export_route(route_id)
            self.assertGreater(len(data), 100)
            imported = c.import_route(data, from_workspace_id=a, to_workspace_id=b)
            self.assertNotEqual(imported["id"], route_id)
            self.assertEqual(imported["statistics"]["viewframes"],
                             route["statistics"]["viewframes"])
            self.assertEqual(len(c.routes()), 2)
            # One route a page: the client follows next to the end.
            self.assertEqual([r["id"] for r in c.routes(page_limit=1)],
                             [r["id"] for r in c.routes()])
            first = c._json("GET", "/api/v1/routes", query={"limit": 1})
            self.assertEqual(len(first["routes"]), 1)
            self.assertTrue(first["next"], first)

            # The library's other reads.
            preview = c.prune_preview(route_id)
            self.assertTrue(preview["dry_run"])
            self.assertGreaterEqual(len(preview["rows"]), 1)
            self.assertEqual(c.route_tree(route_id)["route_id"], route_id)
            self.assertEqual([v["version"] for v in c.route_versions(route_id)], [1])
            # Renaming with If-Match: sent only when the server gave an ETag.
            _, etag = c.route_with_etag(imported["id"])
            renamed = c.rename_route(imported["id"], "py-copy", if_match=etag)
            self.assertEqual(renamed["name"], "py-copy")
            self.assertEqual(etag, '"1"')
            with self.assertRaises(lc.ApiError) as e:
                c.prune(imported["id"], levels=1, if_match='"stale"')
            self.assertProblem(e.exception, 412, "/problems/precondition-failed")
            plan = c.plan(a, b)
            self.assertEqual(len(plan["legs"]), 1)
            self.assertIn(plan["legs"][0]["route_id"], (route_id, imported["id"]))

            # A mission dock → bench over the plan.
            mission = c.mission(a, b)
            self.assertEqual(mission["kind"], "mission")
            self.assertEqual(len(mission["legs"]), 1)
            ended = c.wait_for_operation(mission["id"], timeout_s=REPEAT_TIMEOUT_S)
            self.assertEqual(ended["progress"], 1.0)
            self.assertEqual(c.operations()[0]["id"], mission["id"])  # newest first
            self.assertEqual([o["id"] for o in c.operations(page_limit=1)],
                             [o["id"] for o in c.operations()])

            # Pause, resume and stop a repeat; a stopped repeat ends cancelled.
            rep = c.repeat(route_id, reverse=True)
            self.assertEqual(c.pause_repeat()["state"], "paused")
            self.assertEqual(c.operation(rep["id"])["state"], "paused")
            self.assertEqual(c.resume_repeat()["state"], "running")
            c.stop_repeat()
            with self.assertRaises(lc.OperationFailed) as f:
                c.wait_for_operation(rep["id"], timeout_s=REPEAT_TIMEOUT_S)
            self.assertEqual(f.exception.operation["state"], "cancelled")
            c.delete_route(imported["id"])
            with self.assertRaises(lc.ApiError) as e:
                c.route(imported["id"])
            self.assertProblem(e.exception, 404, "/problems/not-found")
        finally:
            recorder.close()

        messages = recorder.snapshot()
        self.assertEqual(messages[0]["type"], "hello", messages[:1])
        events = {(m.get("event"), m.get("operation_id")) for m in messages
                  if m.get("type") == "event"}
        self.assertIn(("operation", teach["id"]), events)
        self.assertIn(("mission_progress", mission["id"]), events)
        self.assertTrue(any(m.get("type") == "telemetry" for m in messages))

    def test_errors_are_api_errors(self) -> None:
        c = self.client
        with self.assertRaises(lc.ApiError) as e:
            c.route(99999)
        self.assertProblem(e.exception, 404, "/problems/not-found")
        with self.assertRaises(lc.ApiError) as e:
            c.teleop(5.0)  # beyond 0.75 m/s
        self.assertProblem(e.exception, 400)
        self.assertEqual([x["pointer"] for x in e.exception.errors], ["#/linear_mps"])
        with self.assertRaises(lc.ApiError) as e:
            c.stop_teach()  # nothing is being taught
        self.assertProblem(e.exception, 409, "/problems/mode-conflict")
        with self.assertRaises(lc.ApiError) as e:
            c.request("POST", "/api/v1/teach", data=b'{"name":"x"}', content_type="text/plain")
        self.assertProblem(e.exception, 415, "/problems/unsupported-media-type")
        w = c.create_workspace("py-errors")["id"]
        with self.assertRaises(lc.ApiError) as e:
            c.plan(w, w)
        self.assertProblem(e.exception, 400)
        self.assertEqual([x["pointer"] for x in e.exception.errors], ["#/to_workspace_id"])
        with self.assertRaises(lc.ApiError) as e:
            c.create_workspace("")
        self.assertProblem(e.exception, 400)

        # An operation that ends otherwise than waited for, and one that does not end in time.
        teach = c.teach("py-dropped")
        with self.assertRaises(TimeoutError):
            c.wait_for_operation(teach["id"], timeout_s=0.3)
        with self.assertRaises(lc.ApiError) as e:
            c.cancel_teach(operation_id=teach["id"] + 100)  # not the running one
        self.assertProblem(e.exception, 409, "/problems/operation-mismatch")
        self.assertEqual(c.cancel_teach(operation_id=teach["id"])["state"], "cancelled")
        with self.assertRaises(lc.OperationFailed) as f:
            c.wait_for_operation(teach["id"], timeout_s=5)
        self.assertEqual(f.exception.operation["state"], "cancelled")
        self.assertEqual(c.wait_for_operation(teach["id"], lc.TERMINAL_STATES)["state"],
                         "cancelled")

        # E-stopped: teleop and teach are refused until released.
        self.assertTrue(c.estop()["estop_latched"])
        try:
            with self.assertRaises(lc.ApiError) as e:
                c.teleop(0.1)
            self.assertProblem(e.exception, 409, "/problems/estop-latched")
        finally:
            self.assertFalse(c.release_estop()["estop_latched"])

        with self.assertRaises(ValueError):
            lc.Client("ftp://127.0.0.1:1")
        with self.assertRaises(OSError):
            lc.Client("http://127.0.0.1:1", timeout_s=2).health()

    def test_stream_subscribe(self) -> None:
        with self.client.stream() as s:
            hello = s.recv(timeout_s=10)
            self.assertEqual(hello["type"], "hello")
            self.assertEqual(s.hello, hello)
            self.assertEqual(sorted(hello["subscribed"]), ["events", "telemetry"])
            s.subscribe(["truth"], decimate=5)
            s.unsubscribe(["telemetry"])
            seen: dict[str, dict] = {}
            end = time.monotonic() + 10
            while time.monotonic() < end and "truth" not in seen:
                m = s.recv(timeout_s=1)
                if m is not None:
                    seen.setdefault(m["type"], m)
            self.assertIn("subscribed", seen)
            self.assertIn("truth", seen, f"no truth message in 10 s; saw {sorted(seen)}")
            s.send({"op": "subscribe", "topics": ["nonsense"]})
            end = time.monotonic() + 5
            error = None
            while time.monotonic() < end and error is None:
                m = s.recv(timeout_s=1)
                if m is not None and m.get("type") == "error":
                    error = m
            self.assertIsNotNone(error)
            self.assertIn("nonsense", error["detail"])
        # Topics and decimate given to stream() are subscribed at once.
        with self.client.stream(topics=["truth"], decimate=2) as s:
            types = set()
            end = time.monotonic() + 10
            while time.monotonic() < end and "truth" not in types:
                m = s.recv(timeout_s=1)
                if m is not None:
                    types.add(m["type"])
            self.assertIn("truth", types)


class CliTest(ServerTestCase):
    """The command line on a server of its own: its teach starts where the
    simulator puts the robot, as the module's does, not wherever another test
    left it (once in ~40 runs on a loaded machine, a route taught from where
    the module loop ended gave a reverse repeat that did not end in 120 s)."""

    def test_planners_loop(self) -> None:
        url = self.server.url
        r = cli(url, "health")
        self.assertEqual(r.rc, 0, r)
        self.assertEqual(r.json()["status"], "ok")
        a = cli(url, "workspace-create", "cli-a").json()["id"]
        b = cli(url, "workspace-create", "cli-b").json()["id"]
        start = self.client.status()["truth"]

        # Started and saved by the command line, driven by distance between
        # (the auth test drives by the command line's --drive-s).
        r = cli(url, "teach", "cli-route", "--from-workspace", str(a), "--to-workspace", str(b))
        self.assertEqual(r.rc, 0, r)
        self.assertEqual(r.json()["state"], "running", r)
        drive_straight(self.client, TEACH_M)
        r = cli(url, "stop-teach")
        self.assertEqual(r.rc, 0, r)
        stopped = r.json()
        self.assertEqual(stopped["state"], "succeeded", r)
        route_id = stopped["result"]["route_id"]
        self.assertEqual(cli(url, "route", str(route_id)).json()["name"], "cli-route")
        self.assertIn(route_id, [x["id"] for x in cli(url, "routes").json()["routes"]])

        # A repeat that does not end in time fails the test with the robot's
        # status, not the script's timeout.
        r = cli(url, "repeat", str(route_id), "--reverse", "--wait",
                "--wait-timeout-s", str(REPEAT_TIMEOUT_S))
        self.assertEqual(r.rc, 0, f"{r}\nstatus: {self.client.status()}")
        self.assertEqual(r.json()["state"], "succeeded")
        self.assertEqual(r.json()["result"]["outcome"], "reached")
        self.assertLess(distance(self.client.status()["truth"], start), 0.4)
        op_id = r.json()["id"]
        r = cli(url, "wait", str(op_id))
        self.assertEqual((r.rc, r.json()["id"]), (0, op_id), r)
        self.assertEqual(cli(url, "operations").json()["operations"][0]["id"], op_id)

        path = os.path.join(self.server.dir, "cli-route.ltnavroute")
        r = cli(url, "export", str(route_id), "--out", path)
        self.assertEqual(r.rc, 0, r)
        self.assertEqual(r.json()["bytes"], os.path.getsize(path))
        r = cli(url, "import", path, "--from-workspace", str(a), "--to-workspace", str(b))
        self.assertEqual(r.rc, 0, r)
        self.assertNotEqual(r.json()["id"], route_id)
        self.assertEqual(cli(url, "plan", str(a), str(b)).json()["to_workspace_id"], b)
        runs = cli(url, "runs", str(route_id)).json()["runs"]
        self.assertEqual([x["outcome"] for x in runs], ["reached"])
        r = cli(url, "trace", str(route_id), str(runs[0]["id"]))
        self.assertEqual(r.rc, 0, r)
        self.assertGreater(len(r.json()["samples"]), 3)
        r = cli(url, "trace", str(route_id), str(runs[0]["id"]), "--csv")
        self.assertEqual((r.rc, r.stdout.split(",")[0]), (0, "t_s"), r)
        self.assertEqual(cli(url, "geometry", str(route_id), "--geojson").json()["type"],
                         "FeatureCollection")
        png = os.path.join(self.server.dir, "cli-route.png")
        r = cli(url, "plot", str(route_id), "--out", png, "--runs", "1")
        self.assertEqual((r.rc, r.json()["bytes"]), (0, os.path.getsize(png)), r)
        r = cli(url, "trace", str(route_id), "999999")
        self.assertEqual((r.rc, r.problem()["status"]), (1, 404), r)  # the problem on stderr

        r = cli(url, "stream", "--count", "3")
        self.assertEqual(r.rc, 0, r)
        lines = [json.loads(line) for line in r.stdout.splitlines()]
        self.assertEqual(len(lines), 3)
        self.assertEqual(lines[0]["type"], "hello")

        # E-stop through the CLI: a teach is refused (exit 1, the problem on stderr).
        self.assertTrue(cli(url, "estop").json()["estop_latched"])
        r = cli(url, "teach", "refused")
        self.assertEqual((r.rc, r.stdout), (1, ""), r)
        self.assertEqual(r.problem()["status"], 409)
        self.assertEqual(r.problem()["type"], "/problems/estop-latched")
        self.assertFalse(cli(url, "release").json()["estop_latched"])

        # API errors: exit 1, nothing on stdout, the problem JSON on stderr.
        r = cli(url, "route", "99999")
        self.assertEqual((r.rc, r.stdout), (1, ""), r)
        self.assertEqual(r.problem()["type"], "/problems/not-found")
        r = cli(url, "wait", "99999")
        self.assertEqual((r.rc, r.problem()["status"]), (1, 404), r)
        # A failed wait: the operation ended cancelled.
        teach = self.client.teach("cli-cancelled")
        self.client.cancel_teach()
        r = cli(url, "wait", str(teach["id"]))
        self.assertEqual(r.rc, 1, r)
        self.assertEqual(r.json()["state"], "cancelled")
        # Unreachable server: exit 1 with a message.
        r = cli("http://127.0.0.1:1", "health")
        self.assertEqual((r.rc, r.stdout), (1, ""), r)
        self.assertIn("127.0.0.1:1", r.stderr)

        # Usage errors: exit 2, nothing on stdout, the message names the mistake.
        for args, named in ((["repeat", "x"], "id"), (["frobnicate"], "frobnicate"),
                            (["export", "1"], "--out"), (["repeat", "1", "--trim", "-1"], "--trim"),
                            (["teach", "n", "--drive-s", "abc"], "--drive-s")):
            r = cli(url, *args)
            self.assertEqual((r.rc, r.stdout), (2, ""), f"{args}: {r}")
            self.assertIn(named, r.stderr, f"{args}: {r}")
        r = cli("ftp://x", "health")
        self.assertEqual(r.rc, 2, r)
        self.assertIn("--url", r.stderr)
        r = cli(url, "health", token_file=os.path.join(self.server.dir, "missing"))
        self.assertEqual(r.rc, 2, r)
        self.assertIn("--token-file", r.stderr)


class AuthTest(unittest.TestCase):
    """One server with --auth-required=true: reads open, changes need the token."""

    server: Server

    @classmethod
    def setUpClass(cls) -> None:
        cls.server = Server(["--auth-required=true", f"--auth-token={TOKEN}"])
        # Stopped even when the rest of setUpClass fails.
        cls.addClassCleanup(cls.server.stop)
        cls.token_file = os.path.join(cls.server.dir, "token")
        with open(cls.token_file, "w", encoding="utf-8") as f:
            f.write(TOKEN + "\n")

    def test_module_without_and_with_token(self) -> None:
        anonymous = lc.Client(self.server.url)
        authed = lc.Client(self.server.url, token=TOKEN)
        self.assertEqual(anonymous.auth(), {"required": True})
        self.assertEqual(anonymous.health()["status"], "ok")  # reads stay open
        self.assertIsInstance(anonymous.routes(), list)
        for call in (lambda: anonymous.create_workspace("x"),
                     lambda: anonymous.release_estop(),
                     lambda: anonymous.teach("x"),
                     lambda: anonymous.auth_ticket(),
                     lambda: lc.Client(self.server.url, token="wrong-token-0123456789").teach("x")):
            with self.assertRaises(lc.ApiError) as e:
                call()
            self.assertEqual(e.exception.status, 401)
            self.assertEqual(e.exception.type, "/problems/unauthorized")
            self.assertIn("Bearer", e.exception.headers.get("www-authenticate", ""))
        with self.assertRaises(lc.ApiError) as e:
            anonymous.stream()
        self.assertEqual((e.exception.status, e.exception.type), (401, "/problems/unauthorized"))

        self.assertEqual(authed.create_workspace("auth-a")["name"], "auth-a")
        with authed.stream() as s:  # the token in the handshake
            self.assertEqual(s.recv(timeout_s=10)["type"], "hello")
        ticket = authed.auth_ticket()["ticket"]
        with anonymous.stream(ticket=ticket) as s:  # a ticket instead
            self.assertEqual(s.recv(timeout_s=10)["type"], "hello")
        with self.assertRaises(lc.ApiError) as e:
            anonymous.stream(ticket=ticket)  # single use
        self.assertEqual(e.exception.status, 401)

    def test_cli_without_and_with_token(self) -> None:
        url = self.server.url
        r = cli(url, "release")
        self.assertEqual((r.rc, r.stdout), (1, ""), r)
        self.assertEqual(r.problem()["status"], 401)
        self.assertEqual(r.problem()["type"], "/problems/unauthorized")
        r = cli(url, "stream", "--count", "1")
        self.assertEqual((r.rc, r.problem()["status"]), (1, 401), r)
        self.assertEqual(cli(url, "status").rc, 0)  # reads need no token

        t = self.token_file
        self.assertEqual(cli(url, "release", token_file=t).rc, 0)
        r = cli(url, "teach", "auth-route", "--drive-s", str(DRIVE_S),
                "--linear-mps", str(DRIVE_MPS), "--stop", token_file=t)
        self.assertEqual(r.rc, 0, r)
        route_id = r.json()["result"]["route_id"]
        r = cli(url, "repeat", str(route_id), "--reverse", "--wait", token_file=t)
        self.assertEqual(r.rc, 0, r)
        self.assertEqual(r.json()["state"], "succeeded")
        r = cli(url, "stream", "--count", "2", token_file=t)
        self.assertEqual(r.rc, 0, r)
        self.assertEqual(json.loads(r.stdout.splitlines()[0])["type"], "hello")


def main() -> int:
    global BINARY
    if len(sys.argv) < 2 or not os.access(sys.argv[1], os.X_OK):
        sys.stderr.write("usage: ltnav_client_test.py LTNAV_BINARY [unittest args]\n")
        return 2
    BINARY = os.path.abspath(sys.argv[1])
    started = time.monotonic()
    program = unittest.main(argv=[sys.argv[0], "-v", *sys.argv[2:]], exit=False)
    result = program.result
    failed = len(result.failures) + len(result.errors) + len(result.unexpectedSuccesses)
    passed = result.testsRun - failed - len(result.skipped)
    print(f"{passed} passed, {failed} failed ({time.monotonic() - started:.1f} s)")
    return 0 if failed == 0 and result.testsRun > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
