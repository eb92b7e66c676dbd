"""``python -m common.runtime.supervisor``: keep the processes deploy/start.sh starts running.

Outside systemd nothing restarted a crashed service: a detector killed by the OOM killer stayed
dead until someone noticed. The supervisor is the parent of every process it starts, so it sees
an exit the moment it happens (and reaps it: no zombie that looks alive to ``kill -0``), and:

* restarts a process that **failed** (a non-zero exit code, or killed by a signal) after an
  exponential back-off (``Backoff``: 0.5 s, 1 s, 2 s, ... up to 30 s; back to 0.5 s once a run
  lasted 30 s), so a service that crashes at start does not spin the CPU;
* leaves a process that exited with status 0 stopped: it was stopped on purpose (SIGTERM, e.g. to
  swap a model by hand, deploy/README.md) or finished (a demo camera with ``--duration``);
* logs each exit with its cause (exit code or signal name), how long the process ran, the last
  lines of its log, and when it starts again;
* passes each run how many times it was restarted and why the previous run ended
  (``GROWL_RESTARTS``, ``GROWL_LAST_EXIT``; the services show them in their info, service.py);
* for a ``standby`` program keeps one warm spare (standby.py): a second process that has loaded its
  model and waits; when the active one fails, the spare takes over at once (the back-off applies
  from the second failure in a row) and a new spare is started, so a restart costs a session open
  instead of seconds of imports and model loading;
* on SIGTERM/SIGINT stops everything in reverse start order (sources first, router last): SIGTERM,
  then SIGKILL only after ``stop_timeout_s``; each child's exit code and stop time are logged and
  written to ``<run dir>/supervisor.stopped`` for deploy/stop.sh to print.

Each process writes to ``<run dir>/<name>.log`` (appended across restarts, with a marker line) and
its pid to ``<run dir>/<name>.pid``. A program may wait for others to be ready before its first
start (``after``), ready meaning its log shows ``ready_text`` (the router's ``router listening``,
a service's ``<name> ready``).

    python -m common.runtime.supervisor --run-dir DIR \\
        --program 'router=python -m common.router' --ready 'router=router listening' \\
        --program 'grouper=python -m services.grouper' --after grouper=router
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

log = logging.getLogger("growl.supervisor")
# read by the service runtime (service.py), which imports them from here: the supervisor itself stays
# a standard-library-only process (no numpy, no Zenoh), so it is small and starts at once
RESTARTS_ENV = "GROWL_RESTARTS"  # how many times this program was restarted
LAST_EXIT_ENV = "GROWL_LAST_EXIT"  # how its previous run ended
STANDBY_ENV = "GROWL_STANDBY"  # "1": a warm spare, to wait for activation once loaded (standby.py)
STOP_REPORT = "supervisor.stopped"
LOG_TAIL_LINES = 8
LOG_TAIL_BYTES = 4096


@dataclass(frozen=True)
class Program:
    """One process to keep running: ``argv`` runs it, ``ready_text`` in its log says it is ready,
    ``after`` names the programs that must be ready before its first start."""

    name: str
    argv: tuple[str, ...]
    ready_text: str | None = None
    after: tuple[str, ...] = ()
    standby: bool = False  # keep a warm spare to take over when it fails


@dataclass(frozen=True)
class Backoff:
    """Delay before restart number ``failures`` (1, 2, ... consecutive failures)."""

    first_s: float = 0.5
    factor: float = 2.0
    max_s: float = 30.0
    stable_s: float = 30.0  # a run this long resets the count: the next failure waits first_s again

    def __post_init__(self) -> None:
        if not (0 < self.first_s <= self.max_s and self.factor >= 1 and self.stable_s > 0):
            raise ValueError(f"back-off needs 0 < first_s <= max_s, factor >= 1, stable_s > 0; got {self}")

    def delay(self, failures: int) -> float:
        return min(self.max_s, self.first_s * self.factor ** max(0, failures - 1))


def describe_exit(code: int) -> str:
    """``exit code 3`` or ``killed by SIGKILL (signal 9)`` for a ``Popen.returncode``."""
    if code >= 0:
        return f"exit code {code}"
    try:
        name = signal.Signals(-code).name
    except ValueError:
        name = "an unknown signal"
    return f"killed by {name} (signal {-code})"


def log_tail(path: Path, lines: int = LOG_TAIL_LINES, max_bytes: int = LOG_TAIL_BYTES) -> list[str]:
    """The last ``lines`` lines of ``path`` (read from its last ``max_bytes`` only)."""
    try:
        with path.open("rb") as f:
            f.seek(max(0, path.stat().st_size - max_bytes))
            text = f.read().decode("utf-8", "replace")
    except OSError:
        return []
    return text.splitlines()[-lines:]


@dataclass
class Child:
    """The supervisor's record of one program."""

    program: Program
    proc: subprocess.Popen[bytes] | None = None
    started: float = 0.0  # monotonic time of the current run's start
    log_offset: int = 0  # where the current run's output begins in the log
    ready: bool = False
    restarts: int = 0
    failures: int = 0  # consecutive failed runs
    next_start: float | None = 0.0  # monotonic; None: not to be started (done or stopping)
    last_exit: str = ""
    history: list[str] = field(default_factory=list)  # one line per exit, for tests and the report
    spare: subprocess.Popen[bytes] | None = None  # the warm standby process, waiting for activation
    spare_failures: int = 0  # spares that died while waiting, in a row
    spare_next: float = 0.0  # monotonic time before which no new spare is started


@dataclass(frozen=True)
class StopResult:
    name: str
    pid: int
    code: int | None  # None: it was not running
    seconds: float
    killed: bool

    def line(self) -> str:
        if self.code is None:
            return f"{self.name}: not running"
        how = "SIGKILL after the stop timeout" if self.killed else describe_exit(self.code)
        return f"{self.name} (pid {self.pid}): {how} in {self.seconds:.2f} s"


class Supervisor:
    def __init__(
        self,
        programs: list[Program],
        run_dir: Path,
        env: dict[str, str] | None = None,
        backoff: Backoff | None = None,
        stop_timeout_s: float = 5.0,
        poll_s: float = 0.05,
    ) -> None:
        names = [p.name for p in programs]
        if len(set(names)) != len(names):
            raise ValueError(f"program names must be unique, got {names}")
        for p in programs:
            unknown = [a for a in p.after if a not in names]
            if unknown:
                raise ValueError(f"{p.name}: 'after' names unknown programs {unknown} (known: {names})")
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.children = {p.name: Child(p) for p in programs}
        self.env = dict(os.environ if env is None else env)
        self.backoff = backoff or Backoff()
        self.stop_timeout_s = stop_timeout_s
        self.poll_s = poll_s
        self._lock = threading.Lock()

    def log_path(self, name: str) -> Path:
        return self.run_dir / f"{name}.log"

    def pid_path(self, name: str) -> Path:
        return self.run_dir / f"{name}.pid"

    # -- one pass of the loop ------------------------------------------------------------------
    def poll(self) -> None:
        """Notice exits, mark programs ready, start the programs that are due."""
        now = time.monotonic()
        with self._lock:
            for child in self.children.values():
                if child.proc is not None:
                    self._check_running(child, now)
                if child.spare is not None:
                    self._check_spare(child, now)
            for child in self.children.values():
                if child.next_start is None:
                    continue
                if child.proc is None and now >= child.next_start and self._deps_ready(child):
                    if child.spare is not None:
                        self._activate(child)
                    else:
                        self._start(child)
                elif (
                    child.program.standby
                    and child.proc is not None
                    and child.ready
                    and child.spare is None
                    and now >= child.spare_next
                ):
                    self._start_spare(child)

    def _deps_ready(self, child: Child) -> bool:
        return all(self.children[a].ready for a in child.program.after)

    def _check_running(self, child: Child, now: float) -> None:
        assert child.proc is not None
        code = child.proc.poll()
        if code is None:
            if not child.ready:
                child.ready = self._shows_ready(child)
            return
        ran = now - child.started
        pid = child.proc.pid
        child.proc = None
        child.ready = False
        self.pid_path(child.program.name).unlink(missing_ok=True)
        cause = describe_exit(code)
        child.last_exit = f"{cause} after {ran:.1f} s"
        child.history.append(child.last_exit)
        tail = "\n".join(f"    | {line}" for line in log_tail(self.log_path(child.program.name)))
        if code == 0:
            child.next_start = None
            log.info("%s (pid %d) exited with status 0 after %.1f s: left stopped", child.program.name, pid, ran)
            if child.spare is not None:  # stopped on purpose: its spare must not take over later
                self.stop_spare(child)
            return
        child.failures = 1 if ran >= self.backoff.stable_s else child.failures + 1
        warm = child.spare is not None
        delay = 0.0 if warm and child.failures == 1 else self.backoff.delay(child.failures)
        child.next_start = now + delay
        log.warning(
            "%s (pid %d) died: %s after %.1f s; restart %d in %.1f s (%s). Last lines of %s:\n%s",
            child.program.name,
            pid,
            cause,
            ran,
            child.restarts + 1,
            delay,
            "its standby spare takes over" if warm else "a fresh process",
            self.log_path(child.program.name),
            tail or "    | (empty)",
        )

    def _check_spare(self, child: Child, now: float) -> None:
        assert child.spare is not None
        code = child.spare.poll()
        if code is None:
            return
        pid, child.spare = child.spare.pid, None
        child.spare_failures += 1
        child.spare_next = now + self.backoff.delay(child.spare_failures)
        log.warning(
            "the standby spare of %s (pid %d) died while waiting: %s; next spare in %.1f s",
            child.program.name,
            pid,
            describe_exit(code),
            child.spare_next - now,
        )

    def _start_spare(self, child: Child) -> None:
        name = child.program.name
        with self.log_path(name).open("ab") as out:
            env = {**self.env, STANDBY_ENV: "1", RESTARTS_ENV: "0", LAST_EXIT_ENV: ""}
            try:
                child.spare = subprocess.Popen(
                    list(child.program.argv),
                    stdin=subprocess.PIPE,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    env=env,
                    start_new_session=True,
                )
            except OSError as exc:
                child.spare_failures += 1
                child.spare_next = time.monotonic() + self.backoff.delay(child.spare_failures)
                log.error("%s: could not start a standby spare: %s", name, exc)
                return
        log.info("started a standby spare of %s (pid %d)", name, child.spare.pid)

    def _activate(self, child: Child) -> None:
        """The spare becomes the program's process; a cold start if it cannot be told."""
        spare, child.spare = child.spare, None
        assert spare is not None and spare.stdin is not None
        name = child.program.name
        path = self.log_path(name)
        with path.open("ab") as out:
            out.write(f"--- supervisor: restart {child.restarts + 1} after {child.last_exit}: spare {spare.pid} ---\n".encode())
            child.log_offset = out.tell()
        order = json.dumps({"restarts": child.restarts + 1, "last_exit": child.last_exit}) + "\n"
        try:
            spare.stdin.write(order.encode())
            spare.stdin.close()
        except OSError as exc:  # it died a moment ago: start a fresh one instead
            log.warning(
                "%s: the standby spare (pid %d) could not be activated (%s); starting a fresh process", name, spare.pid, exc
            )
            spare.kill()
            spare.wait()
            self._start(child)
            return
        child.restarts += 1
        child.proc = spare
        child.started = time.monotonic()
        child.next_start = 0.0
        child.spare_failures = 0
        self.pid_path(name).write_text(f"{spare.pid}\n")
        log.info("activated the standby spare of %s (pid %d, run %d)", name, spare.pid, child.restarts + 1)

    def stop_spare(self, child: Child) -> StopResult | None:
        """Stop the spare of ``child`` (SIGTERM; SIGKILL after ``stop_timeout_s``)."""
        spare, child.spare = child.spare, None
        if spare is None:
            return None
        return self._end(f"{child.program.name}-spare", spare)

    def _shows_ready(self, child: Child) -> bool:
        text = child.program.ready_text
        if text is None:
            return True
        try:
            with self.log_path(child.program.name).open("rb") as f:
                f.seek(child.log_offset)
                return text.encode() in f.read()
        except OSError:
            return False

    def _start(self, child: Child) -> None:
        name = child.program.name
        first = child.proc is None and not child.history
        path = self.log_path(name)
        if first:
            path.write_bytes(b"")
        # append mode (O_APPEND) for every writer: the process and its spare share the file, and a
        # plain write at a private offset would overwrite the other's lines
        with path.open("ab") as out:
            if not first:
                out.write(f"--- supervisor: restart {child.restarts + 1} after {child.last_exit} ---\n".encode())
                child.restarts += 1
            out.flush()
            child.log_offset = out.tell()
            env = {**self.env, RESTARTS_ENV: str(child.restarts), LAST_EXIT_ENV: child.last_exit}
            env.pop(STANDBY_ENV, None)
            try:
                # its own session: a Ctrl-C in the terminal reaches the supervisor, which stops it in order
                child.proc = subprocess.Popen(
                    list(child.program.argv),
                    stdin=subprocess.DEVNULL,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                    env=env,
                    start_new_session=True,
                )
            except OSError as exc:  # a missing executable: count it as a failed run and back off
                child.last_exit = f"could not start: {exc}"
                child.history.append(child.last_exit)
                child.failures += 1
                child.next_start = time.monotonic() + self.backoff.delay(child.failures)
                log.error("%s: %s", name, child.last_exit)
                return
        child.started = time.monotonic()
        child.next_start = 0.0
        self.pid_path(name).write_text(f"{child.proc.pid}\n")
        log.info("started %s (pid %d, run %d, log %s)", name, child.proc.pid, child.restarts + 1, path)

    # -- whole life ------------------------------------------------------------------------------
    def run(self, stop: threading.Event) -> None:
        """Supervise until ``stop`` is set."""
        while not stop.is_set():
            self.poll()
            stop.wait(self.poll_s)

    def stop_all(self) -> list[StopResult]:
        """Stop every child, last started first: SIGTERM, SIGKILL after ``stop_timeout_s``."""
        results = []
        with self._lock:
            for child in self.children.values():
                child.next_start = None
            for child in reversed(list(self.children.values())):
                spare = self.stop_spare(child)
                if spare is not None:
                    results.append(spare)
                results.append(self._stop(child))
        for r in results:
            log.info("stopped %s", r.line())
        report = self.run_dir / STOP_REPORT
        report.write_text("".join(f"{r.line()}\n" for r in results))
        return results

    def _stop(self, child: Child) -> StopResult:
        name = child.program.name
        proc, child.proc = child.proc, None
        if proc is None:
            return StopResult(name, 0, None, 0.0, False)
        result = self._end(name, proc)
        self.pid_path(name).unlink(missing_ok=True)
        return result

    def _end(self, name: str, proc: subprocess.Popen[bytes]) -> StopResult:
        t0 = time.monotonic()
        killed = False
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(self.stop_timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                killed = True
        code = proc.returncode
        return StopResult(name, proc.pid, code, time.monotonic() - t0, killed)


def parse_pairs(values: list[str], what: str) -> dict[str, str]:
    """``NAME=VALUE`` options into a dict; ``ValueError`` naming the option otherwise."""
    out = {}
    for item in values:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ValueError(f"--{what} expects NAME=VALUE, got {item!r}")
        out[name] = value
    return out


def programs_from_args(args: argparse.Namespace) -> list[Program]:
    commands = parse_pairs(args.program, "program")
    ready = parse_pairs(args.ready, "ready")
    after = parse_pairs(args.after, "after")
    standby = set(args.standby)
    for option, names in (("ready", ready), ("after", after), ("standby", dict.fromkeys(standby))):
        unknown = sorted(set(names) - set(commands))
        if unknown:
            raise ValueError(f"--{option} names programs that have no --program: {unknown}")
    if not commands:
        raise ValueError("nothing to supervise: give at least one --program NAME=COMMAND")
    return [
        Program(
            name, tuple(shlex.split(cmd)), ready.get(name), tuple(a for a in after.get(name, "").split(",") if a), name in standby
        )
        for name, cmd in commands.items()
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m common.runtime.supervisor", description=__doc__.splitlines()[0])
    parser.add_argument("--run-dir", required=True, type=Path, help="logs, pid files and the stop report")
    parser.add_argument("--program", action="append", default=[], metavar="NAME=COMMAND", help="repeatable, in start order")
    parser.add_argument("--ready", action="append", default=[], metavar="NAME=TEXT", help="log text that means NAME is ready")
    parser.add_argument("--after", action="append", default=[], metavar="NAME=A,B", help="start NAME once A and B are ready")
    parser.add_argument("--standby", action="append", default=[], metavar="NAME", help="keep a warm spare of NAME (repeatable)")
    parser.add_argument("--stop-timeout", type=float, default=5.0, help="seconds before SIGKILL at stop (default %(default)s)")
    parser.add_argument("--backoff-first", type=float, default=Backoff.first_s, help="first restart delay, s (%(default)s)")
    parser.add_argument("--backoff-max", type=float, default=Backoff.max_s, help="longest restart delay, s (%(default)s)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    try:
        programs = programs_from_args(args)
        supervisor = Supervisor(
            programs, args.run_dir, backoff=Backoff(args.backoff_first, max_s=args.backoff_max), stop_timeout_s=args.stop_timeout
        )
    except ValueError as exc:
        sys.stderr.write(f"{parser.prog}: error: {exc}\n")
        return 2
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, lambda signum, frame: stop.set())
    (args.run_dir / "supervisor.pid").write_text(f"{os.getpid()}\n")
    log.info("supervising %s (run dir %s)", ", ".join(p.name for p in programs), args.run_dir)
    try:
        supervisor.run(stop)
    finally:
        supervisor.stop_all()
        (args.run_dir / "supervisor.pid").unlink(missing_ok=True)
    log.info("supervisor stopped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
