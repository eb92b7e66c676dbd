"""How a ``ServiceRuntime`` process ends on SIGTERM (common/runtime/service.py), on a small child
process with no model: a waiting loop exits at once with status 0 and skips the interpreter
teardown; a step that never looks at ``running`` is ended by the stop watchdog, which says where
the main thread was. The real services: tests/test_stops.py."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from common.runtime.local_pipeline import code_path, free_port
from common.runtime.service import STOP_DEADLINE_S

CHILD = """
import sys, time
from common.keys import Keys
from common.runtime.service import ServiceRuntime, setup_logging
from common.runtime.zenoh_config import ZenohSettings

setup_logging()
port, mode = int(sys.argv[1]), sys.argv[2]
settings = ZenohSettings(mode="peer", connect=(), listen=(f"tcp/127.0.0.1:{port}",))
with ServiceRuntime("detector", Keys("stop-test", f"r{port}"), settings) as rt:
    rt.ready({"id": "m", "sha256": ""})
    print("child ready", flush=True)
    if mode == "stuck":
        time.sleep(60)  # a step that never checks rt.running
    else:
        while rt.running:
            rt.inbox.wait(0.5)
print("after the with block", flush=True)
"""


def run_and_stop(tmp_path: Path, mode: str) -> tuple[int, float, str]:
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    env = {**os.environ, "PYTHONPATH": code_path(), "PYTHONUNBUFFERED": "1"}
    log = tmp_path / "child.log"
    with log.open("w") as out:
        argv = [sys.executable, str(script), str(free_port()), mode]
        proc = subprocess.Popen(argv, env=env, stdout=out, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 30
        while "child ready" not in log.read_text():
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(10)
        return code, time.monotonic() - t0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_waiting_service_exits_at_once_with_status_0(tmp_path):
    code, took, text = run_and_stop(tmp_path, "idle")
    assert code == 0 and took < STOP_DEADLINE_S, text
    assert "detector stopped" in text
    assert "after the with block" not in text  # ended by the runtime once closed: no interpreter teardown
    assert "not stopped" not in text


def test_a_stuck_step_is_ended_by_the_watchdog(tmp_path):
    code, took, text = run_and_stop(tmp_path, "stuck")
    assert code == 0, text
    assert STOP_DEADLINE_S <= took <= 2.0, f"{took:.2f} s\n{text}"
    assert f"not stopped {STOP_DEADLINE_S:.1f} s after signal {int(signal.SIGTERM)}; exiting now" in text
    assert "time.sleep(60)" in text  # where the main thread was


def test_sigint_stops_like_sigterm(tmp_path):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    env = {**os.environ, "PYTHONPATH": code_path(), "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, str(script), str(free_port()), "idle"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
    )
    assert proc.stdout is not None
    for line in proc.stdout:
        if b"child ready" in line:
            break
    proc.send_signal(signal.SIGINT)
    assert proc.wait(5) == 0
