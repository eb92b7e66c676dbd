"""The HTTP side of the live view (stdlib ``http.server``, one thread per connection).

Routes (GET and HEAD only)::

    /                          the page (static/index.html), /static/<file> its script and style
    /events?robot=R&image=M    Server-Sent Events: ``groups`` (the view_event map of each new groups
                               payload of robot R) and ``status`` (ViewState.status, once a second);
                               M is ``inline`` (default: the JPEG in the event, base64) or ``url``
    /frame/<robot>/<seq>.jpg   a kept camera image (404 once it is older than the last few frames)
    /status.json?robot=R       the status map, for scripts

An event stream sends each page the newest payload whenever one arrives; a page that reads slowly
skips to the newest instead of falling behind. At most ``MAX_STREAMS`` streams are open at once
(each holds a thread); one more is answered 503.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

from common.keys import check_chunk
from services.grouper.live_view.view_event import IMAGE_MODES
from services.grouper.live_view.view_state import ViewState

STATIC_DIR = Path(__file__).resolve().parent / "static"
STATIC_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8", ".css": "text/css; charset=utf-8"}
MAX_STREAMS = 16
STATUS_EVERY_S = 1.0
RECONNECT_MS = 1000  # the page's EventSource retries this long after the stream drops

log = logging.getLogger("growl.view")


class ViewServer(ThreadingHTTPServer):
    """The server: ``state`` to read from, ``want_camera(robot)`` to ask the feed for a robot's camera."""

    daemon_threads = True

    def __init__(
        self,
        address: tuple[str, int],
        state: ViewState,
        default_robot: str,
        stale_s: float,
        want_camera: Any = None,
        default_image_mode: str = "inline",
    ) -> None:
        if default_image_mode not in IMAGE_MODES:
            raise ValueError(f"image mode must be one of {IMAGE_MODES}, got {default_image_mode!r}")
        self.state = state
        self.default_robot = check_chunk(default_robot, "robot id")
        self.stale_s = stale_s
        self.want_camera = want_camera
        self.default_image_mode = default_image_mode
        self.streams = threading.BoundedSemaphore(MAX_STREAMS)
        super().__init__(address, ViewHandler)

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        if isinstance(host, (bytes, bytearray)):
            host = host.decode()
        return f"http://{host}:{port}/"


class ViewHandler(BaseHTTPRequestHandler):
    server: ViewServer
    protocol_version = "HTTP/1.1"  # keep-alive: a page fetching an image per frame reuses its connection
    timeout = 60  # seconds: an idle kept-alive connection (or a client that stops reading) frees its thread

    def log_message(self, format: str, *args: Any) -> None:  # requests are not worth a line each
        log.debug("%s " + format, self.address_string(), *args)

    def do_HEAD(self) -> None:
        self._route(head=True)

    def do_GET(self) -> None:
        self._route(head=False)

    # -- routing -----------------------------------------------------------------------------------
    def _route(self, head: bool) -> None:
        url = urlsplit(self.path)
        query = parse_qs(url.query)
        path = url.path
        if path in ("/", "/index.html"):
            self._static("index.html", head)
        elif path.startswith("/static/"):
            self._static(path.removeprefix("/static/"), head)
        elif path == "/events" and not head:
            self._events(query)
        elif path.startswith("/frame/"):
            self._frame(path.removeprefix("/frame/"), head)
        elif path == "/status.json":
            robot = self._robot(query)
            if robot is not None:
                self._send(
                    HTTPStatus.OK,
                    "application/json",
                    json.dumps(self.server.state.status(robot, self.server.stale_s)).encode(),
                    head,
                )
        else:
            self._error(HTTPStatus.NOT_FOUND, f"no page {path!r}")

    def _robot(self, query: dict[str, list[str]]) -> str | None:
        robot = query.get("robot", [self.server.default_robot])[0]
        try:
            return check_chunk(robot, "robot id")
        except ValueError as exc:
            self._error(HTTPStatus.BAD_REQUEST, str(exc))
            return None

    def _send(self, status: HTTPStatus, content_type: str, body: bytes, head: bool = False, cache: str = "no-store") -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", cache)
        self.end_headers()
        if not head:
            self.wfile.write(body)

    def _error(self, status: HTTPStatus, message: str) -> None:
        self._send(status, "text/plain; charset=utf-8", (message + "\n").encode())

    def _static(self, name: str, head: bool) -> None:
        kind = STATIC_TYPES.get(Path(name).suffix)
        file = STATIC_DIR / name
        # only the package's own files: no sub-folders, nothing outside STATIC_DIR
        if kind is None or "/" in name or "\\" in name or not file.is_file():
            self._error(HTTPStatus.NOT_FOUND, f"no file {name!r}")
            return
        self._send(HTTPStatus.OK, kind, file.read_bytes(), head)

    def _frame(self, rest: str, head: bool) -> None:
        robot, _, name = rest.partition("/")
        seq_text = name.removesuffix(".jpg")
        if not name.endswith(".jpg") or not seq_text.isdigit():
            self._error(HTTPStatus.NOT_FOUND, f"frame URLs look like /frame/<robot>/<seq>.jpg, got {self.path!r}")
            return
        image = self.server.state.image(robot, int(seq_text))
        if image is None or image.jpeg is None:
            self._error(HTTPStatus.NOT_FOUND, f"no camera image {seq_text} of robot {robot!r} (only the last few are kept)")
            return
        self._send(HTTPStatus.OK, "image/jpeg", image.jpeg, head, cache="max-age=60")

    # -- the event stream --------------------------------------------------------------------------
    def _events(self, query: dict[str, list[str]]) -> None:
        robot = self._robot(query)
        if robot is None:
            return
        mode = query.get("image", [self.server.default_image_mode])[0]
        if mode not in IMAGE_MODES:
            self._error(HTTPStatus.BAD_REQUEST, f"image must be one of {IMAGE_MODES}, got {mode!r}")
            return
        if not self.server.streams.acquire(blocking=False):
            self._error(HTTPStatus.SERVICE_UNAVAILABLE, f"already {MAX_STREAMS} pages open")
            return
        try:
            if self.server.want_camera is not None:
                self.server.want_camera(robot)
            self._stream(robot, mode)
        finally:
            self.server.streams.release()

    def _stream(self, robot: str, mode: str) -> None:
        self.close_connection = True  # the stream ends when the connection does (no length, no chunks)
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        state = self.server.state
        version = 0
        next_status = 0.0
        try:
            self.wfile.write(f"retry: {RECONNECT_MS}\n\n".encode())
            while not state.closed:
                now = time.monotonic()
                if now >= next_status:
                    next_status = now + STATUS_EVERY_S
                    self._event("status", json.dumps(state.status(robot, self.server.stale_s)))
                view = state.wait_newer(robot, version, max(0.0, next_status - time.monotonic()))
                if view is not None:
                    version = view.version
                    self._event("groups", view.event_json(mode))
        except (BrokenPipeError, ConnectionResetError, TimeoutError):
            pass  # the page went away

    def _event(self, name: str, data: str) -> None:
        self.wfile.write(f"event: {name}\ndata: {data}\n\n".encode())
        self.wfile.flush()
