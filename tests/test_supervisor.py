"""The supervisor (common/runtime/supervisor.py) on small Python child processes: a killed child is
restarted after a back-off with its restart count and the cause passed on and logged, a failing one
backs off exponentially, one that exits 0 stays stopped, ``after`` waits for readiness, and a stop
is ordered, bounded and reported. The real services under it: tests/test_stops.py."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from common.runtime.service import supervision_config
from common.runtime.supervisor import (
    LAST_EXIT_ENV,
    RESTARTS_ENV,
    STOP_REPORT,
    Backoff,
    Program,
    Supervisor,
    describe_exit,
    log_tail,
)

# prints its restart count and cause, says it is ready, then waits (SIGTERM ends it with status 0)
SLEEPER = (
    "import os, signal, sys, time\n"
    "signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))\n"
    f"print('run', os.environ['{RESTARTS_ENV}'], 'after', repr(os.environ['{LAST_EXIT_ENV}']), flush=True)\n"
    "print('child ready', flush=True)\n"
    "time.sleep(60)\n"
)


def py(code: str) -> tuple[str, ...]:
    return (sys.executable, "-c", code)


def run_until(sup: Supervisor, condition, timeout_s: float) -> float:
    """Poll the supervisor until ``condition()``; the seconds it took (fails after ``timeout_s``)."""
    t0 = time.monotonic()
    while not condition():
        assert time.monotonic() - t0 < timeout_s, "condition not reached in time"
        sup.poll()
        time.sleep(0.02)
    return time.monotonic() - t0


def test_backoff_grows_to_its_bound_and_describes_exits():
    b = Backoff(first_s=0.5, factor=2.0, max_s=4.0)
    assert [b.delay(n) for n in range(1, 7)] == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    with pytest.raises(ValueError, match="back-off"):
        Backoff(first_s=0.0)
    assert describe_exit(3) == "exit code 3"
    assert describe_exit(-9) == "killed by SIGKILL (signal 9)"


def test_a_killed_child_is_restarted_with_its_count_and_cause(tmp_path, caplog):
    sup = Supervisor([Program("svc", py(SLEEPER), ready_text="child ready")], tmp_path, backoff=Backoff(first_s=0.2))
    try:
        run_until(sup, lambda: sup.children["svc"].ready, 10)
        first = sup.children["svc"].proc
        assert first is not None and (tmp_path / "svc.pid").read_text().strip() == str(first.pid)
        with caplog.at_level(logging.WARNING, logger="growl.supervisor"):
            os.kill(first.pid, signal.SIGKILL)
            took = run_until(sup, lambda: sup.children["svc"].ready and sup.children["svc"].proc is not first, 10)
        assert took >= 0.2  # the back-off was waited
        child = sup.children["svc"]
        assert child.restarts == 1 and child.history[0].startswith("killed by SIGKILL (signal 9) after")
        assert "svc (pid" in caplog.text and "died: killed by SIGKILL" in caplog.text and "restart 1 in 0.2 s" in caplog.text
        assert "| child ready" in caplog.text  # the last lines of its log
        log = (tmp_path / "svc.log").read_text()
        assert "run 0 after ''" in log and "--- supervisor: restart 1 after killed by SIGKILL" in log
        assert "run 1 after 'killed by SIGKILL (signal 9) after" in log
    finally:
        results = sup.stop_all()
    assert [(r.name, r.code, r.killed) for r in results] == [("svc", 0, False)]
    assert not (tmp_path / "svc.pid").exists()


def test_a_crashing_child_backs_off_exponentially(tmp_path):
    sup = Supervisor([Program("crash", py("import sys; sys.exit(3)"))], tmp_path, backoff=Backoff(first_s=0.1, max_s=0.4))
    try:
        run_until(sup, lambda: len(sup.children["crash"].history) >= 4, 15)
        child = sup.children["crash"]
        assert all(h.startswith("exit code 3") for h in child.history)
        assert child.failures >= 4 and child.next_start is not None
        assert child.next_start - time.monotonic() <= 0.4  # bounded by max_s
    finally:
        sup.stop_all()


def test_a_child_that_exits_0_stays_stopped(tmp_path):
    sup = Supervisor([Program("once", py("print('done')"))], tmp_path, backoff=Backoff(first_s=0.05))
    run_until(sup, lambda: sup.children["once"].history == [] and sup.children["once"].proc is not None, 5)
    run_until(sup, lambda: sup.children["once"].next_start is None, 10)
    time.sleep(0.2)
    sup.poll()
    assert sup.children["once"].proc is None and sup.children["once"].restarts == 0
    assert sup.stop_all()[0].line() == "once: not running"


def test_after_waits_for_the_ready_text(tmp_path):
    slow = py("import time; time.sleep(0.5); print('base ready', flush=True); time.sleep(60)")
    sup = Supervisor(
        [Program("base", slow, ready_text="base ready"), Program("top", py(SLEEPER), after=("base",))],
        tmp_path,
    )
    try:
        sup.poll()
        assert sup.children["base"].proc is not None and sup.children["top"].proc is None
        run_until(sup, lambda: sup.children["top"].proc is not None, 10)
        assert "base ready" in (tmp_path / "base.log").read_text()
    finally:
        results = sup.stop_all()
    assert [r.name for r in results] == ["top", "base"]  # reverse start order
    assert (tmp_path / STOP_REPORT).read_text().count("\n") == 2


def test_stop_is_bounded_for_a_child_that_ignores_sigterm(tmp_path):
    stubborn = py("import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('up', flush=True); time.sleep(60)")
    sup = Supervisor([Program("stubborn", stubborn, ready_text="up")], tmp_path, stop_timeout_s=0.5)
    run_until(sup, lambda: sup.children["stubborn"].ready, 10)
    t0 = time.monotonic()
    (result,) = sup.stop_all()
    assert result.killed and result.code == -signal.SIGKILL and 0.5 <= time.monotonic() - t0 < 3
    assert "SIGKILL after the stop timeout" in (tmp_path / STOP_REPORT).read_text()


def test_bad_program_lists_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unique"):
        Supervisor([Program("a", ("x",)), Program("a", ("y",))], tmp_path)
    with pytest.raises(ValueError, match="unknown programs"):
        Supervisor([Program("a", ("x",), after=("b",))], tmp_path)


def test_a_missing_executable_counts_as_a_failed_run(tmp_path):
    sup = Supervisor([Program("ghost", (str(tmp_path / "no-such-binary"),))], tmp_path, backoff=Backoff(first_s=0.05))
    run_until(sup, lambda: len(sup.children["ghost"].history) >= 2, 5)
    assert sup.children["ghost"].history[0].startswith("could not start")


def test_supervision_config_reaches_the_service_info():
    assert supervision_config({}) == {}
    assert supervision_config({RESTARTS_ENV: "2", LAST_EXIT_ENV: "exit code 1 after 3.0 s"}) == {
        "restarts": 2,
        "last_exit": "exit code 1 after 3.0 s",
    }
    assert supervision_config({RESTARTS_ENV: "two"})["restarts"] == -1


def test_log_tail_reads_only_the_end(tmp_path):
    path = tmp_path / "x.log"
    path.write_text("".join(f"line {i}\n" for i in range(10_000)))
    assert log_tail(path, lines=2) == ["line 9998", "line 9999"]
    assert log_tail(tmp_path / "missing.log") == []


def test_the_command_stops_everything_on_sigterm(tmp_path):
    """The CLI as deploy/start.sh runs it: SIGTERM to the supervisor stops its children and it exits 0."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    cmd = [sys.executable, "-m", "common.runtime.supervisor", "--run-dir", str(tmp_path), "--ready", "a=child ready"]
    cmd += ["--program", f"a={sys.executable} {tmp_path / 'a.py'}"]
    cmd += ["--program", f"b={sys.executable} {tmp_path / 'a.py'}", "--after", "b=a"]
    (tmp_path / "a.py").write_text(SLEEPER)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 15
        while not (tmp_path / "b.log").exists() or "child ready" not in (tmp_path / "b.log").read_text():
            assert time.monotonic() < deadline and proc.poll() is None, "the supervisor did not start b"
            time.sleep(0.05)
        pids = [int((tmp_path / f"{n}.pid").read_text()) for n in ("a", "b")]
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(10) == 0
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    out = proc.stdout.read().decode() if proc.stdout else ""
    report = (tmp_path / STOP_REPORT).read_text().splitlines()
    assert [line.split(" ")[0] for line in report] == ["b", "a"] and all("exit code 0" in line for line in report), out
    assert took < 2.0, out
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_poll_is_safe_from_another_thread(tmp_path):
    """``run`` polls in a loop; a stop from another thread ends it and stop_all cleans up."""
    sup = Supervisor([Program("svc", py(SLEEPER), ready_text="child ready")], tmp_path, poll_s=0.02)
    stop = threading.Event()
    t = threading.Thread(target=sup.run, args=(stop,))
    t.start()
    deadline = time.monotonic() + 10
    while not sup.children["svc"].ready:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    stop.set()
    t.join(5)
    assert not t.is_alive()
    assert sup.stop_all()[0].code == 0


# a service-like child: "loads", waits for activation when it is a spare, then runs until SIGTERM
SERVICE_LIKE = (
    "import logging, os, signal, sys, time\n"
    "from common.runtime.standby import await_activation\n"
    "logging.basicConfig(level=logging.INFO)\n"
    "time.sleep(0.3)  # loading its model\n"
    "await_activation('svc', logging.getLogger('svc'))\n"
    "signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))\n"
    f"print('svc ready, run', os.environ['{RESTARTS_ENV}'], 'after', repr(os.environ['{LAST_EXIT_ENV}']), flush=True)\n"
    "time.sleep(60)\n"
)


def spare_loaded(sup: Supervisor, name: str) -> bool:
    spare = sup.children[name].spare
    return spare is not None and f"standby spare (pid {spare.pid}) loaded" in (sup.run_dir / f"{name}.log").read_text()


def test_a_warm_spare_takes_over_at_once_and_is_replaced(tmp_path, caplog):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    program = Program("svc", py(SERVICE_LIKE), ready_text="svc ready", standby=True)
    sup = Supervisor([program], tmp_path, env=env, backoff=Backoff(first_s=5.0))
    try:
        run_until(sup, lambda: spare_loaded(sup, "svc"), 20)
        first, spare = sup.children["svc"].proc, sup.children["svc"].spare
        assert first is not None and spare is not None
        with caplog.at_level(logging.INFO, logger="growl.supervisor"):
            os.kill(first.pid, signal.SIGKILL)
            took = run_until(sup, lambda: sup.children["svc"].ready and sup.children["svc"].proc is spare, 10)
        assert took < 2.0  # not the 5 s back-off, not the 0.3 s load: the spare was waiting
        assert "its standby spare takes over" in caplog.text and (tmp_path / "svc.pid").read_text().strip() == str(spare.pid)
        assert "svc ready, run 1 after 'killed by SIGKILL (signal 9) after" in (tmp_path / "svc.log").read_text()
        run_until(sup, lambda: spare_loaded(sup, "svc"), 20)  # and a new spare is loaded
        assert sup.children["svc"].spare is not spare
    finally:
        results = sup.stop_all()
    assert [(r.name, r.code) for r in results] == [("svc-spare", 0), ("svc", 0)]


def test_a_second_failure_in_a_row_backs_off_even_with_a_spare(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    program = Program("svc", py(SERVICE_LIKE), ready_text="svc ready", standby=True)
    sup = Supervisor([program], tmp_path, env=env, backoff=Backoff(first_s=1.0))
    try:
        for failures in (1, 2):
            run_until(sup, lambda: spare_loaded(sup, "svc") and sup.children["svc"].ready, 20)
            os.kill(sup.children["svc"].proc.pid, signal.SIGKILL)
            run_until(sup, lambda n=failures: sup.children["svc"].failures == n, 5)
        child = sup.children["svc"]
        assert child.proc is None and child.spare is not None  # the spare waits out the back-off
        assert child.next_start - time.monotonic() > 0.5  # 1 s for a second failure in a row, spare or not
    finally:
        sup.stop_all()


def test_a_spare_is_stopped_with_status_0_even_while_loading(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    slow = SERVICE_LIKE.replace("time.sleep(0.3)", "time.sleep(30)")
    sup = Supervisor([Program("svc", py(SERVICE_LIKE), ready_text="svc ready", standby=True)], tmp_path, env=env)
    run_until(sup, lambda: sup.children["svc"].ready, 20)
    sup.children["svc"].program = Program("svc", py(slow), ready_text="svc ready", standby=True)
    run_until(sup, lambda: sup.children["svc"].spare is not None, 5)
    time.sleep(1.0)  # the spare is inside its 30 s "load", past its imports
    results = sup.stop_all()
    assert [(r.name, r.code) for r in results] == [("svc-spare", 0), ("svc", 0)]
    assert all(r.seconds < 2.0 for r in results)
