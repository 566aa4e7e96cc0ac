"""Read-only web server for the dashboard: a static page plus live state over server-sent events (SSE).

Standard library only (``http.server``). Routes (GET/HEAD only; anything else is ``405``):

* ``/`` and ``/static/<name>``: the page and its assets (a fixed allow-list from ``dashboard/static``);
* ``/events``: ``text/event-stream``; each event ``state`` carries the JSON of
  :meth:`~skewwind_ros.dashboard.state.DashboardState.snapshot` plus ``server_time_ms``;
* ``/state.json``: the same snapshot once (for scripts and the polling baseline of the benchmark);
* ``/bridge.json``: the plan view (girder line and sensor positions in east/north metres), fetched by the page
  when ``bridge.plan_version`` changes;
* ``/history.json?span_s=S&points=N&t1=T&sensor=KIND/ID``: the charts' time histories
  (:meth:`~skewwind_ros.dashboard.state.DashboardState.history`; every parameter optional, a bad one is
  ``400`` naming it);
* ``/healthz``: ``ok``.

Pushing: one :class:`Broadcaster` thread waits for :meth:`Broadcaster.notify`, encodes the snapshot ONCE and
hands the bytes to every client queue, at most every ``min_interval_s`` (so a 1 kHz input still costs one
encode per interval). A slow client's queue keeps only the newest events (it never blocks the others).
Each stream's thread waits on its socket and on its queue's wake-up pipe at once, so a client that closes
its connection frees its slot at once (not at the next write), and a gone client (broken pipe, reset) is
one debug line in the ``skewwind_ros.dashboard.server`` logger, never a traceback.

Security: binds ``127.0.0.1`` unless told otherwise; no write routes; request bodies are refused; the
``Host`` header must name an allowed host (defeats DNS rebinding from a browser); the number of concurrent
event streams is capped; responses carry a strict Content-Security-Policy (no inline script, no
third-party origin).
"""

from __future__ import annotations

from collections import deque
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
import json
import logging
import os
import selectors
import socket
import sys
import threading
import time
from typing import Any
from urllib.parse import parse_qs

from skewwind_ros.dashboard.state import DashboardState

#: Files the server may return, name -> content type.
STATIC_FILES = {
    "index.html": "text/html; charset=utf-8",
    "dashboard.js": "text/javascript; charset=utf-8",
    "charts.js": "text/javascript; charset=utf-8",
    "dashboard.css": "text/css; charset=utf-8",
}
#: query parameters of ``/history.json`` and their conversions
HISTORY_PARAMS = {"span_s": float, "points": int, "t1": float, "sensor": str}
#: errors of a client that went away (closed tab, reset): expected, logged as one debug line
_GONE = (BrokenPipeError, ConnectionResetError, ConnectionAbortedError, TimeoutError)
_log = logging.getLogger(__name__)
_CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
        "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")


def _load_static() -> dict[str, bytes]:
    pkg = resources.files("skewwind_ros.dashboard") / "static"
    return {name: (pkg / name).read_bytes() for name in STATIC_FILES}


class _Client:
    """One event stream's queue (newest 4 events) and the pipe that wakes its thread when one arrives."""

    def __init__(self) -> None:
        self.queue: deque = deque(maxlen=4)
        self._r, self._w = os.pipe()
        os.set_blocking(self._r, False)
        os.set_blocking(self._w, False)

    def fileno(self) -> int:
        """The wake-up end (readable while events are queued); for :mod:`selectors`."""
        return self._r

    def push(self, data: bytes) -> None:
        self.queue.append(data)
        self.wake()

    def wake(self) -> None:
        try:
            os.write(self._w, b"!")
        except (BlockingIOError, OSError):  # pipe full (the thread is woken anyway) or closed
            pass

    def pop(self) -> bytes | None:
        """The oldest queued event (None if none); empties the wake-up pipe when the queue is empty."""
        try:
            return self.queue.popleft()
        except IndexError:
            try:
                while os.read(self._r, 4096):
                    pass
            except (BlockingIOError, OSError):
                pass
            return self.queue.popleft() if self.queue else None

    def close(self) -> None:
        for fd in (self._r, self._w):
            try:
                os.close(fd)
            except OSError:
                pass


class Broadcaster:
    """Encodes the state once per change and fans it out to all SSE clients.

    Parameters
    ----------
    state : DashboardState
    min_interval_s : float
        Minimum time between two pushes [s] (coalesces bursts).
    keepalive_s : float
        A comment line is sent after this long without events [s] (detects gone clients).
    """

    def __init__(self, state: DashboardState, min_interval_s: float = 0.02, keepalive_s: float = 10.0):
        if not min_interval_s >= 0 or not keepalive_s > 0:
            raise ValueError(f"min_interval_s ({min_interval_s}) must be >= 0 and keepalive_s "
                             f"({keepalive_s}) > 0")
        self.state = state
        self.min_interval_s = float(min_interval_s)
        self.keepalive_s = float(keepalive_s)
        self._cv = threading.Condition()
        self._dirty = False
        self._clients: dict[int, _Client] = {}
        self._stop = False
        self._latest: bytes | None = None
        self.pushes = 0
        self._thread = threading.Thread(target=self._run, name="dashboard-broadcast", daemon=True)
        self._thread.start()

    def notify(self) -> None:
        """Tell the broadcaster the state changed (cheap; call after every update)."""
        with self._cv:
            self._dirty = True
            self._cv.notify_all()

    def encode(self) -> bytes:
        snap: dict[str, Any] = self.state.snapshot()
        snap["server_time_ms"] = time.time() * 1e3
        return b"event: state\ndata: " + json.dumps(snap, separators=(",", ":"), allow_nan=False).encode() \
            + b"\n\n"

    def _run(self) -> None:
        last = 0.0
        while True:
            with self._cv:
                while not self._dirty and not self._stop:
                    self._cv.wait()
                if self._stop:
                    return
            wait = last + self.min_interval_s - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            with self._cv:
                self._dirty = False
            data = self.encode()
            last = time.monotonic()
            with self._cv:
                self._latest = data
                for c in self._clients.values():
                    c.push(data)
                self.pushes += 1
                self._cv.notify_all()

    def subscribe(self, max_clients: int) -> _Client | None:
        """A new client (its queue pre-filled with the latest event), or None if ``max_clients`` are
        connected."""
        with self._cv:
            if len(self._clients) >= max_clients:
                return None
            c = _Client()
            c.push(self.encode())  # a fresh snapshot (the cached one may be old when input is quiet)
            self._clients[id(c)] = c
            return c

    def unsubscribe(self, c: _Client) -> None:
        with self._cv:
            self._clients.pop(id(c), None)
        c.close()

    @property
    def n_clients(self) -> int:
        with self._cv:
            return len(self._clients)

    def close(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()
            for c in self._clients.values():
                c.wake()  # each stream's thread sees the server stopping
        self._thread.join(timeout=2.0)


class _Handler(BaseHTTPRequestHandler):
    server_version = "skewwind-dashboard"
    sys_version = ""
    protocol_version = "HTTP/1.1"
    server: DashboardServer

    def log_message(self, format: str, *args) -> None:  # noqa: A002 - stdlib signature
        if self.server.verbose:
            super().log_message(format, *args)

    def _headers(self, status: int, ctype: str, length: int | None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy", _CSP)
        self.send_header("Referrer-Policy", "no-referrer")
        if length is not None:
            self.send_header("Content-Length", str(length))
        self.end_headers()

    def _send(self, status: int, ctype: str, body: bytes) -> None:
        self._headers(status, ctype, len(body))
        if self.command != "HEAD":
            self.wfile.write(body)

    def _refuse(self, status: HTTPStatus, text: str) -> None:
        self.close_connection = True
        self._send(status, "text/plain; charset=utf-8", (text + "\n").encode())

    def _host_ok(self) -> bool:
        host = (self.headers.get("Host") or "").strip().lower()
        name = host.rsplit(":", 1)[0] if not host.startswith("[") else host.split("]")[0] + "]"
        return name in self.server.allowed_hosts

    def do_GET(self) -> None:  # noqa: N802 - stdlib name
        if self.headers.get("Content-Length", "0") not in ("", "0") or self.headers.get("Transfer-Encoding"):
            return self._refuse(HTTPStatus.BAD_REQUEST, "request bodies are not accepted")
        if not self._host_ok():
            return self._refuse(HTTPStatus.MISDIRECTED_REQUEST, "host not allowed")
        path = self.path.split("?", 1)[0]
        if len(self.path) > 2048:
            return self._refuse(HTTPStatus.REQUEST_URI_TOO_LONG, "path too long")
        if path in ("/", "/index.html"):
            return self._send(200, STATIC_FILES["index.html"], self.server.static["index.html"])
        if path.startswith("/static/"):
            name = path[len("/static/"):]
            if name in STATIC_FILES:
                return self._send(200, STATIC_FILES[name], self.server.static[name])
            return self._refuse(HTTPStatus.NOT_FOUND, "not found")
        if path == "/healthz":
            return self._send(200, "text/plain; charset=utf-8", b"ok\n")
        if path == "/state.json":
            snap = self.server.broadcaster.state.snapshot()
            snap["server_time_ms"] = time.time() * 1e3
            return self._send(200, "application/json", json.dumps(snap, allow_nan=False).encode())
        if path == "/bridge.json":
            plan = self.server.broadcaster.state.plan()
            return self._send(200, "application/json", json.dumps(plan, allow_nan=False).encode())
        if path == "/history.json":
            return self._history()
        if path == "/events":
            return self._events()
        return self._refuse(HTTPStatus.NOT_FOUND, "not found")

    do_HEAD = do_GET  # noqa: N815

    def _history(self) -> None:
        history = getattr(self.server.broadcaster.state, "history", None)
        if history is None:  # zenoh "state" mode serves the bridge's snapshots, which carry no history
            return self._refuse(HTTPStatus.NOT_FOUND, "no history from this source")
        try:
            q = parse_qs(self.path.partition("?")[2], keep_blank_values=True, max_num_fields=8)
        except ValueError as exc:
            return self._refuse(HTTPStatus.BAD_REQUEST, f"bad history request: {exc}")
        unknown = sorted(set(q) - set(HISTORY_PARAMS))
        if unknown:
            return self._refuse(HTTPStatus.BAD_REQUEST, f"unknown history parameter(s) {unknown}; "
                                f"expected {list(HISTORY_PARAMS)}")
        kw: dict[str, Any] = {}
        try:
            for name, conv in HISTORY_PARAMS.items():
                if name in q:
                    try:
                        kw[name] = conv(q[name][-1])
                    except ValueError:
                        raise ValueError(f"{name}={q[name][-1]!r} is not a {conv.__name__}") from None
            hist = history(**kw)
        except (ValueError, TypeError, OverflowError) as exc:
            return self._refuse(HTTPStatus.BAD_REQUEST, f"bad history request: {exc}")
        return self._send(200, "application/json", json.dumps(hist, allow_nan=False).encode())

    def _not_allowed(self) -> None:
        self.send_response(HTTPStatus.METHOD_NOT_ALLOWED)
        self.send_header("Allow", "GET, HEAD")
        self.send_header("Content-Length", "0")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True

    do_POST = do_PUT = do_DELETE = do_PATCH = do_OPTIONS = do_CONNECT = do_TRACE = _not_allowed  # noqa: N815

    def _events(self) -> None:
        b = self.server.broadcaster
        c = b.subscribe(self.server.max_clients)
        if c is None:
            return self._refuse(HTTPStatus.SERVICE_UNAVAILABLE, "too many dashboard clients")
        self.close_connection = True
        try:
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.send_header("X-Content-Type-Options", "nosniff")
            self.send_header("Connection", "close")
            self.end_headers()
            self.wfile.write(b"retry: 1000\n\n")
            self.wfile.flush()
            self._stream(b, c)
        except (*_GONE, OSError) as exc:
            _log.debug("dashboard client %s gone: %s", self.client_address[0], exc)
        finally:
            b.unsubscribe(c)

    def _stream(self, b: Broadcaster, c: _Client) -> None:
        """Write ``c``'s events until the server stops or the client closes its end (seen at once: the
        socket turns readable with EOF while the thread waits for the next event)."""
        with selectors.DefaultSelector() as sel:
            sel.register(self.connection, selectors.EVENT_READ, "peer")
            sel.register(c, selectors.EVENT_READ, "event")
            while not self.server.stopping:
                ready = {key.data for key, _ in sel.select(b.keepalive_s)}
                if "peer" in ready and not self._peer_alive():
                    return
                if "event" in ready:
                    data = c.pop()
                    while data is not None:
                        self.wfile.write(data)
                        data = c.pop()
                elif not ready:
                    self.wfile.write(b": keepalive\n\n")
                self.wfile.flush()

    def _peer_alive(self) -> bool:
        """False once the client closed its end (EOF); anything it sends on an event stream is discarded."""
        try:
            return bool(self.connection.recv(4096, socket.MSG_DONTWAIT))
        except BlockingIOError:
            return True
        except OSError:
            return False


class DashboardServer(ThreadingHTTPServer):
    """The dashboard HTTP server (run :meth:`serve_forever` in a thread; :meth:`stop` to end).

    Parameters
    ----------
    state : DashboardState
    host, port : str, int
        Bind address (default loopback) and port (0 = any free port; see ``server_port``).
    max_clients : int
        Concurrent ``/events`` streams.
    allowed_hosts : sequence of str, optional
        Host header names accepted (default: loopback names plus ``host``).
    min_interval_s : float
        Minimum time between pushes [s].
    """

    daemon_threads = True
    allow_reuse_address = True
    request_queue_size = 32

    def __init__(self, state: DashboardState, host: str = "127.0.0.1", port: int = 8090,
                 max_clients: int = 16, allowed_hosts: list[str] | None = None,
                 min_interval_s: float = 0.02, verbose: bool = False):
        if max_clients < 1:
            raise ValueError(f"max_clients must be >= 1, got {max_clients}")
        super().__init__((host, int(port)), _Handler)
        self.static = _load_static()
        self.max_clients = int(max_clients)
        hosts = {"127.0.0.1", "localhost", "[::1]", host.lower()}
        self.allowed_hosts = {h.lower() for h in (allowed_hosts or [])} | hosts
        self.broadcaster = Broadcaster(state, min_interval_s=min_interval_s)
        self.stopping = False
        self.verbose = verbose
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://{host}:{port}/"

    def notify(self) -> None:
        """The state changed: push it to the clients."""
        self.broadcaster.notify()

    def start(self) -> DashboardServer:
        """Serve in a daemon thread."""
        self._thread = threading.Thread(target=self.serve_forever, kwargs={"poll_interval": 0.2},
                                        name="dashboard-http", daemon=True)
        self._thread.start()
        return self

    def handle_error(self, request, client_address) -> None:
        """A client that went away mid-response is one debug line; anything else keeps the traceback."""
        exc = sys.exc_info()[1]
        if isinstance(exc, _GONE):
            _log.debug("dashboard client %s gone: %s", client_address[0], exc)
            return
        super().handle_error(request, client_address)

    def stop(self) -> None:
        self.stopping = True
        self.broadcaster.close()
        self.shutdown()
        self.server_close()
