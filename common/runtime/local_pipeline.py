"""Start the router and services as separate local processes on a free loopback port, with their
own namespace and robot id; used by the integration test and the pipeline benchmark. ``Deployment``
does the same through deploy/start.sh and deploy/stop.sh (everything under the supervisor), for the
stop and supervision test and benchmark; ``GroupsWatch`` collects the groups payloads they publish.

Readiness is the services' liveliness tokens (``common.health.wait_alive``), never a sleep. Every
process is stopped by its own pid (SIGTERM, then SIGKILL after 10 s; the seconds each took are
kept in ``stop_seconds``). The processes run in the log
folder and import the same copy of the code as the caller, checkout or installed package
(:func:`code_path`).
"""

from __future__ import annotations

import os
import re
import site
import socket
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any

from common.keys import Keys
from common.paths import code_root
from common.runtime.zenoh_config import ZenohSettings, open_session

if TYPE_CHECKING:
    import zenoh

SERVICES = ("detector", "orientation", "grouper")
STOP_LINE = re.compile(r"^\s*([\w-]+) \(pid \d+\): (.+) in ([0-9.]+) s$")  # a line of deploy/stop.sh's report


def code_path() -> str:
    """``PYTHONPATH`` for the child processes: the caller's, with the folder holding this copy of the
    code first unless it is a site-packages folder (found anyway, and not to be put before the
    standard library)."""
    root = str(code_root())
    rest = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
    return os.pathsep.join(rest if root in site.getsitepackages() else [root, *rest])


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` now (the OS picks it; a test's router listens on it next)."""
    with socket.socket() as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def service_env(endpoint: str, keys: Keys, **extra: str) -> dict[str, str]:
    """The environment of a product process started by a test or benchmark: this one's, joining
    ``endpoint`` under ``keys``' namespace and robot, this copy of the code importable, unbuffered
    logs, one OpenMP thread; ``extra`` added last."""
    return {
        **os.environ,
        "GROWL_CONNECT": endpoint,
        "GROWL_NS": keys.namespace,
        "GROWL_ROBOT": keys.robot,
        "PYTHONPATH": code_path(),
        "PYTHONUNBUFFERED": "1",
        "OMP_NUM_THREADS": "1",
        **extra,
    }


def stop_process(proc: subprocess.Popen) -> None:
    """SIGTERM ``proc`` if it still runs, then SIGKILL after 10 s (a test never leaves one behind)."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


class ServiceFailed(RuntimeError):
    """A service exited or did not come up; the message carries the end of its log."""


class LocalPipeline:
    def __init__(self, log_dir: Path, prefix: str = "lp", env: dict[str, str] | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.port = free_port()
        self.keys = Keys(f"{prefix}{uuid.uuid4().hex[:8]}", f"r{uuid.uuid4().hex[:6]}")
        self.endpoint = f"tcp/127.0.0.1:{self.port}"
        self.env = service_env(self.endpoint, self.keys, **(env or {}))
        self.procs: dict[str, subprocess.Popen] = {}
        self.stop_seconds: dict[str, float] = {}  # SIGTERM to exit, per stopped process
        self.logs: dict[str, Path] = {}
        self.session: zenoh.Session | None = None  # opened by start_router
        self._n = 0

    # -- processes ----------------------------------------------------------------------------
    def start(self, name: str, *args: str) -> subprocess.Popen:
        self._n += 1
        log = self.log_dir / f"{self._n:02d}-{name}.log"
        self.logs[name] = log
        with log.open("w") as out:
            proc = subprocess.Popen([sys.executable, *args], cwd=self.log_dir, env=self.env, stdout=out, stderr=subprocess.STDOUT)
        self.procs[name] = proc
        return proc

    def start_router(self) -> None:
        self.start("router", "-m", "common.router", "--listen", self.endpoint)
        self.session = open_session(ZenohSettings(mode="client", connect=(self.endpoint,)), timeout_s=20)

    def log_text(self, name: str, tail: int = 3000) -> str:
        path = self.logs.get(name)
        return path.read_text()[-tail:] if path and path.is_file() else ""

    def wait_services(self, names: set[str], timeout_s: float) -> None:
        """Until every service in ``names`` holds its liveliness token; ``ServiceFailed`` at once if
        one of them exits, or after ``timeout_s``."""
        from common.health import wait_alive

        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if wait_alive(self.session, self.keys, names, timeout_s=1.0) >= names:
                return
            dead = [n for n in names if self.procs[n].poll() is not None]
            if dead:
                raise ServiceFailed(f"{dead} exited:\n" + "\n".join(f"--- {n}\n{self.log_text(n)}" for n in dead))
        raise ServiceFailed(
            f"not alive after {timeout_s} s: {sorted(names)}\n" + "\n".join(f"--- {n}\n{self.log_text(n, 1500)}" for n in names)
        )

    def stop(self, name: str) -> int:
        proc = self.procs.pop(name)
        t0 = time.monotonic()
        if proc.poll() is None:
            proc.terminate()
        try:
            return proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
            return -9
        finally:
            self.stop_seconds[name] = time.monotonic() - t0

    def stop_all(self) -> dict[str, int]:
        codes: dict[str, int] = {}
        for name in ("demo", "grouper", "orientation", "detector"):
            if name in self.procs:
                codes[name] = self.stop(name)
        for name in [n for n in self.procs if n != "router"]:
            codes[name] = self.stop(name)
        if self.session is not None:
            self.session.close()
            self.session = None
        if "router" in self.procs:
            codes["router"] = self.stop("router")
        return codes


class GroupsWatch:
    """Every groups payload of one robot, decoded, with its arrival time (monotonic)."""

    def __init__(self, session: Any, key: str) -> None:
        from common.messages import MessageError, groups

        self.items: list[tuple[float, Any]] = []
        self.lock = threading.Lock()

        def on_sample(sample: Any) -> None:
            try:
                msg = groups.decode(sample.payload.to_bytes())
            except MessageError:
                return
            with self.lock:
                self.items.append((time.monotonic(), msg))

        self.sub = session.declare_subscriber(key, on_sample)

    def first_after(self, t0: float, accept: Any, timeout_s: float) -> float | None:
        """Seconds from ``t0`` to the first payload after it that ``accept(msg)``; None on timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                for t, msg in self.items:
                    if t >= t0 and accept(msg):
                        return t - t0
            time.sleep(0.02)
        return None


def incarnation(msg: Any, service: str) -> str | None:
    return next((s.incarnation for s in msg.trace if s.service == service), None)


class Deployment:
    """deploy/start.sh and deploy/stop.sh on a free port, in a fresh run folder."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = run_dir
        port = free_port()
        self.namespace = f"sv{uuid.uuid4().hex[:8]}"
        self.robot = f"r{uuid.uuid4().hex[:6]}"
        self.endpoint = f"tcp/127.0.0.1:{port}"
        self.env = {
            **os.environ,
            "GROWL_RUN_DIR": str(run_dir),
            "GROWL_PORT": str(port),
            "GROWL_CONNECT": self.endpoint,
            "GROWL_ROUTER_LISTEN": self.endpoint,
            "GROWL_NS": self.namespace,
            "GROWL_ROBOT": self.robot,
            "GROWL_PYTHON": sys.executable,
            "PYTHONPATH": code_path(),
            "PYTHONUNBUFFERED": "1",
            "OMP_NUM_THREADS": "1",
        }

    def start(self, timeout_s: float = 180) -> None:
        """``deploy/start.sh --demo``; on failure stops what it started and raises ``ServiceFailed``."""
        try:
            out = subprocess.run(
                ["bash", str(code_root() / "deploy/start.sh"), "--demo"],
                env=self.env,
                capture_output=True,
                text=True,
                timeout=timeout_s,
            )
            failed = f"exit status {out.returncode}:\n{out.stdout}\n{out.stderr}" if out.returncode else ""
        except subprocess.TimeoutExpired as exc:
            failed = f"not up after {timeout_s} s: {exc.stdout!r} {exc.stderr!r}"
        if failed:
            self.stop()
            raise ServiceFailed(f"deploy/start.sh failed, {failed}")

    def stop(self) -> tuple[int, str, float]:
        t0 = time.monotonic()
        out = subprocess.run(
            ["bash", str(code_root() / "deploy/stop.sh")], env=self.env, capture_output=True, text=True, timeout=120
        )
        return out.returncode, out.stdout + out.stderr, time.monotonic() - t0

    def pid(self, name: str) -> int:
        return int((self.run_dir / f"{name}.pid").read_text())


def parse_stop_report(text: str) -> dict[str, dict[str, Any]]:
    """``{name: {"how": "exit code 0", "seconds": 0.05}}`` from deploy/stop.sh's output."""
    out = {}
    for line in text.splitlines():
        m = STOP_LINE.match(line)
        if m:
            out[m.group(1)] = {"how": m.group(2), "seconds": float(m.group(3))}
    return out
