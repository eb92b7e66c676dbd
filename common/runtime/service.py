"""``ServiceRuntime``: the Zenoh side of one service process, shared by the three runners.

It owns the session, the latest-only ``Inbox``, declared publishers, the liveliness token (declared
by ``ready()``, i.e. only after the model has loaded), the info queryable and the once-a-second
stats publication, SIGTERM/SIGINT handling, the counters, and the rate-limited warnings about
rejected payloads and about why nothing is being published.

Queries are served from one small thread that polls channel-style queryables, so no reply work runs
inside a Zenoh callback; subscriber callbacks only enqueue (inbox.py).

Stopping: SIGTERM/SIGINT set ``stop`` and wake the inbox, so the worker loop ends within one
iteration; leaving the ``with`` block undeclares and closes everything, flushes the logs and ends
the process with ``os._exit`` there and then. Measured (tests/test_stops.py, docs in
deploy/README.md): the session is closed within ~5 ms of the signal, but the interpreter's own
teardown of torch, numpy and friends took another 0.5-1.5 s, which is what held a stopped service
past its 2 s budget; a signalled service has nothing left to do at that point, so it skips it. A
step still busy ``STOP_DEADLINE_S`` after the signal (one huge input) cannot hold the stop either:
a watchdog logs where the main thread is and ends the process. A supervisor passes its restart
count and the cause of the last exit in ``GROWL_RESTARTS`` and ``GROWL_LAST_EXIT``
(common/runtime/supervisor.py); they show in the info payload's ``config`` as ``restarts`` and
``last_exit``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from common.keys import Keys
from common.messages import ENCODINGS, service_info
from common.messages.service_info import COUNTERS, ServiceInfo
from common.runtime.inbox import Inbox, Item
from common.runtime.rate_log import RateLimitedLog
from common.runtime.standby import leave_on_signals as _spare_signals  # noqa: F401  (a spare's SIGTERM: exit 0)
from common.runtime.supervisor import LAST_EXIT_ENV, RESTARTS_ENV
from common.runtime.versions import software_versions
from common.runtime.zenoh_config import ZenohSettings, open_session

if TYPE_CHECKING:
    import zenoh

QueryHandler = Callable[[Any], None]

STOP_DEADLINE_S = 1.5  # signal to forced exit; the target is every process gone within 2 s of SIGTERM
LAST_EXIT_CHARS = 300


def supervision_config(environ: dict[str, str] | os._Environ[str] = os.environ) -> dict[str, Any]:
    """``restarts`` and ``last_exit`` for the info payload when a supervisor started this process
    (empty otherwise); a malformed count is reported as -1 rather than guessed."""
    if RESTARTS_ENV not in environ:
        return {}
    raw = environ[RESTARTS_ENV]
    restarts = int(raw) if raw.isdigit() else -1
    return {"restarts": restarts, "last_exit": environ.get(LAST_EXIT_ENV, "")[:LAST_EXIT_CHARS]}


class ServiceRuntime:
    """Use as a context manager; a one-input service hands its loop to ``StepLoop`` (step_loop.py)::

        with ServiceRuntime("detector", keys, settings, config) as rt:
            rt.subscribe(keys.camera_frame, capacity=3)
            pub = rt.publisher(keys.detections, "growl.detections")
            rt.ready({"id": backend.name, "sha256": ""})  # liveliness only once the model is loaded
            StepLoop(rt, decode, step, lambda out: pub.put(encode(out))).run()

    Leaving the block undeclares the token, the subscribers and the queryables, then closes the session.
    """

    def __init__(
        self,
        name: str,
        keys: Keys,
        settings: ZenohSettings,
        config: dict[str, Any] | None = None,
        idle_after_s: float = 3.0,
        logger: logging.Logger | None = None,
    ) -> None:
        self.name = name
        self.keys = keys
        self.settings = settings
        self.config = dict(config or {}) | supervision_config()
        self.log = logger or logging.getLogger(f"growl.{name}")
        self.rate_log = RateLimitedLog(self.log, interval_s=5.0)
        self.idle_log = RateLimitedLog(self.log, interval_s=30.0)  # "why nothing is published" repeats slowly
        self.stop = threading.Event()
        self.stop_signal: int | None = None  # the signal that asked for the stop, if one did
        self._watchdog: threading.Timer | None = None
        self.counters = dict.fromkeys(COUNTERS, 0)
        self._lock = threading.Lock()
        self.started_ns = time.time_ns()
        self.host = socket.gethostname()
        self.incarnation = f"{os.getpid()}@{self.host}:{self.started_ns}"
        self.model: dict[str, Any] = {"id": "", "sha256": ""}
        self.versions = software_versions()
        self.last_rejection: str | None = None
        self.status = "starting"
        self.idle_reason: str | None = None
        self.idle_after_s = idle_after_s
        self._last_publish = time.monotonic()
        self._inputs: list[str] = []
        self._queryables: list[tuple[Any, QueryHandler]] = []
        self._subscribers: list[Any] = []
        self._token: zenoh.LivelinessToken | None = None
        self._stats_pub: zenoh.Publisher | None = None
        self._thread: threading.Thread | None = None
        self.inbox = Inbox(on_receive=lambda: self.count("received"), on_drop=lambda: self.count("dropped"))
        self.session: zenoh.Session | None = None

    # -- lifecycle ---------------------------------------------------------------------------
    def __enter__(self) -> ServiceRuntime:
        self._old_handlers = {sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
        self.session = open_session(self.settings)
        self._thread = threading.Thread(target=self._serve, name=f"{self.name}-queries", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.inbox.wake()
        token = self._take_token()
        if token is not None:
            token.undeclare()  # observers see the service leave before the session closes
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        for sub in self._subscribers:
            sub.undeclare()
        for q, _ in self._queryables:
            q.undeclare()
        if self.session is not None:
            self.session.close()
        for sig, handler in self._old_handlers.items():
            signal.signal(sig, handler)
        self.log.info("%s stopped (counters %s)", self.name, self.counters)
        if self.stop_signal is not None and exc[0] is None:
            self._exit_process(0)

    def _take_token(self) -> zenoh.LivelinessToken | None:
        """The token, once: the stop and the watchdog may both try to undeclare it."""
        with self._lock:
            token, self._token = self._token, None
        return token

    def _exit_process(self, code: int) -> None:
        """End the process now: flush the logs and stdio, skip the interpreter teardown."""
        logging.shutdown()
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):  # closed or broken: nothing more can be written
                stream.flush()
        os._exit(code)

    def _on_signal(self, signum: int, frame: object) -> None:
        self.log.info("%s: signal %d, stopping", self.name, signum)
        self.stop_signal = signum
        self.stop.set()
        self.inbox.wake()
        if self._watchdog is None:
            self._watchdog = threading.Timer(STOP_DEADLINE_S, self._stop_overdue)
            self._watchdog.daemon = True
            self._watchdog.start()

    def _stop_overdue(self) -> None:
        """Still running ``STOP_DEADLINE_S`` after the signal: say where the main thread is stuck,
        withdraw the liveliness token if the session still answers, and end the process."""
        main = sys._current_frames().get(threading.main_thread().ident or -1)
        where = "".join(traceback.format_stack(main)[-3:]).rstrip() if main is not None else "(main thread gone)"
        self.log.warning(
            "%s: not stopped %.1f s after signal %s; exiting now. Main thread at:\n%s",
            self.name,
            STOP_DEADLINE_S,
            self.stop_signal,
            where,
        )
        token = self._take_token()
        if token is not None:
            try:
                token.undeclare()
            except Exception as exc:  # a session already closing: its router drops the token anyway
                self.log.warning("%s: could not undeclare the liveliness token: %s", self.name, exc)
        self._exit_process(0)

    @property
    def running(self) -> bool:
        return not self.stop.is_set()

    @property
    def _live_session(self) -> zenoh.Session:
        """The session; declarations before ``__enter__`` (or after ``__exit__``) fail here, by name."""
        if self.session is None:
            raise RuntimeError(f"{self.name}: no Zenoh session: use the ServiceRuntime inside its `with` block")
        return self.session

    # -- declarations --------------------------------------------------------------------------
    def subscribe(self, key: str, capacity: int = 1) -> None:
        callback = self.inbox.add(key, capacity)
        self._subscribers.append(self._live_session.declare_subscriber(key, callback))
        self._inputs.append(key)

    def publisher(self, key: str, schema: str, priority: str = "DATA") -> zenoh.Publisher:
        import zenoh

        return self._live_session.declare_publisher(
            key,
            encoding=zenoh.Encoding(ENCODINGS[schema]),
            congestion_control=zenoh.CongestionControl.DROP,
            priority=getattr(zenoh.Priority, priority),
        )

    def serve_queries(self, key: str, handler: QueryHandler) -> None:
        """Answer queries on ``key`` with ``handler(query)`` from the runtime's query thread."""
        self._queryables.append((self._live_session.declare_queryable(key, complete=True), handler))

    def ready(self, model: dict[str, Any]) -> None:
        """The model is loaded and publishers exist: declare the info queryable, the liveliness
        token and start publishing stats."""
        self.model = {"id": str(model.get("id", "")), "sha256": str(model.get("sha256", ""))} | {
            k: v for k, v in model.items() if k not in ("id", "sha256") and isinstance(v, (str, int, float, bool))
        }
        self.serve_queries(self.keys.info(self.name), self._answer_info)
        self._stats_pub = self.publisher(self.keys.stats(self.name), service_info.SCHEMA, "BACKGROUND")
        self._token = self._live_session.liveliness().declare_token(self.keys.alive(self.name))
        self.status = "ok"
        self._last_publish = time.monotonic()
        self.log.info(
            "%s ready: model %s (sha256 %s), keys under %s",
            self.name,
            self.model["id"],
            self.model["sha256"][:12] or "-",
            self.keys.base,
        )

    # -- bookkeeping -------------------------------------------------------------------------
    def count(self, counter: str, n: int = 1) -> None:
        with self._lock:
            self.counters[counter] += n

    def published(self) -> None:
        self.count("published")
        self._last_publish = time.monotonic()
        self.idle_reason = None

    def reject(self, item: Item, error: Exception) -> None:
        """A malformed input: count it, remember why, warn (rate-limited) and carry on."""
        self.count("rejected")
        self.last_rejection = f"{item.key}: {error}"
        self.rate_log.warning("rejected", f"{self.name}: rejected a payload on {item.key} ({len(item.data)} bytes): {error}")

    def latest_valid(self, items: list[Item], decode: Callable[[bytes], Any]) -> tuple[Item, Any] | None:
        """The newest item that decodes, with its message. Newer malformed ones are rejected; older
        valid ones are counted as dropped (latest only). Queues hold a few items rather than one so
        a burst of garbage cannot push out the last valid input."""
        from common.messages import MessageError

        for index in range(len(items) - 1, -1, -1):
            try:
                msg = decode(items[index].data)
            except MessageError as exc:
                self.reject(items[index], exc)
                continue
            if index:
                self.count("dropped", index)
            return items[index], msg
        return None

    def reject_input(self, key: str, what: str, error: Exception) -> None:
        """Like ``reject`` for an input the step fails on after it was decoded and joined (so there
        is no one raw payload to name): ``what`` says which, e.g. ``"seq 12"``."""
        self.count("rejected")
        self.last_rejection = f"{key}: {what}: {error}"
        self.rate_log.warning("step", f"{self.name}: {what} on {key} rejected: {error}")

    def unmatched(self, reason: str) -> None:
        """An input that could not be used (no partner); ``reason`` explains it."""
        self.count("unmatched")
        self.idle_reason = reason
        self.rate_log.warning("unmatched", f"{self.name}: {reason}")

    def info_payload(self) -> ServiceInfo:
        with self._lock:
            counters = dict(self.counters)
        return ServiceInfo(
            service=self.name,
            robot=self.keys.robot,
            namespace=self.keys.namespace,
            incarnation=self.incarnation,
            pid=os.getpid(),
            host=self.host,
            started_ns=self.started_ns,
            now_ns=time.time_ns(),
            model=self.model,
            versions=self.versions,
            counters=counters,
            status=self.status,
            last_rejection=self.last_rejection,
            config={k: v for k, v in self.config.items() if v is None or isinstance(v, (str, int, float, bool))},
        )

    def _why_idle(self) -> str:
        with self._lock:
            received, rejected, processed = self.counters["received"], self.counters["rejected"], self.counters["processed"]
        inputs = ", ".join(self._inputs) or "(no inputs)"
        if received == 0:
            return f"nothing received on {inputs} yet: is the upstream running, on the same router and namespace?"
        if self.idle_reason:
            return self.idle_reason
        if rejected and rejected >= received:
            return f"every input was rejected; last: {self.last_rejection}"
        if processed == 0:
            return f"received {received} payloads but processed none yet"
        return f"no new input on {inputs} for {time.monotonic() - self._last_publish:.0f} s"

    # -- the query / stats thread ---------------------------------------------------------------
    def _answer_info(self, query: Any) -> None:
        query.reply(self.keys.info(self.name), service_info.encode(self.info_payload()), encoding=ENCODINGS[service_info.SCHEMA])

    def _serve(self) -> None:
        next_stats = time.monotonic() + 1.0
        while not self.stop.is_set():
            busy = False
            for queryable, handler in list(self._queryables):
                query = queryable.try_recv()
                if query is None:
                    continue
                busy = True
                try:
                    with query:
                        handler(query)
                except Exception as exc:  # a bad query must not end the thread
                    self.rate_log.warning("query", f"{self.name}: query {query.selector} failed: {exc}")
            now = time.monotonic()
            if self._token is not None and self._stats_pub is not None and now >= next_stats:
                next_stats = now + 1.0
                if now - self._last_publish > self.idle_after_s:
                    self.status = f"idle: {self._why_idle()}"
                    self.idle_log.info(
                        "idle", f"{self.name}: nothing published for {now - self._last_publish:.0f} s: {self._why_idle()}"
                    )
                else:
                    self.status = "ok"
                try:
                    self._stats_pub.put(service_info.encode(self.info_payload()))
                except Exception as exc:
                    self.rate_log.warning("stats", f"{self.name}: could not publish stats: {exc}")
            if not busy:
                time.sleep(0.005)


def setup_logging(level: str = "INFO") -> None:
    logging.basicConfig(
        level=getattr(logging, level.upper(), logging.INFO), format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
