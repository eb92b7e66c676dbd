"""Clean stops and supervision of the real deployment: ``deploy/start.sh --demo`` (router, detector,
orientation, grouper, demo camera, all under the supervisor) on a free loopback port, plus a
dataset replay source, as real processes.

In file order: groups flow; the grouper killed with SIGKILL is replaced by its warm standby spare,
groups flow again through the new process, its info counts the restart and names the cause, and
its ``?last=N`` history survived; then every process (spares included) exits within 2 s of its
SIGTERM with status 0 and ``deploy/stop.sh`` needs no SIGKILL. The 5 s restart target is measured by
``python -m benchmarks.bench_supervision`` (a timed restart would fail on a busy machine for reasons
that are not the code's); here a restart must merely happen, within a bound that catches a hang.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest

from common.health import service_infos
from common.keys import Keys
from common.runtime.local_pipeline import Deployment, GroupsWatch, incarnation, parse_stop_report
from common.runtime.zenoh_config import ZenohSettings, open_session

STOP_LIMIT_S = 2.0  # issue 15: SIGTERM to exit
RESTART_BOUND_S = 90.0  # a hang, not the 5 s target (see the module docstring)
SUPERVISED = ("router", "detector", "orientation", "grouper", "demo")


def loaded_spares(run_dir, name: str) -> int:
    """How many standby spares of ``name`` have loaded so far (their log line)."""
    return len(re.findall(r"standby spare \(pid \d+\) loaded", (run_dir / f"{name}.log").read_text()))


def wait_spares(run_dir, wanted: dict[str, int]) -> None:
    """Until each service's log shows ``wanted[name]`` loaded spares: the steady state of a robot that
    has run for a while (a spare stopped within its first moment of Python start-up, before any code
    of ours runs, would end by the signal itself)."""
    deadline = time.monotonic() + RESTART_BOUND_S
    while any(loaded_spares(run_dir, n) < k for n, k in wanted.items()):
        assert time.monotonic() < deadline, {n: loaded_spares(run_dir, n) for n in wanted}
        time.sleep(0.2)


@pytest.fixture(scope="module")
def deployment(tmp_path_factory):
    d = Deployment(tmp_path_factory.mktemp("deploy"))
    d.start()
    session = open_session(ZenohSettings(mode="client", connect=(d.endpoint,)), timeout_s=20)
    d.keys = Keys(d.namespace, d.robot)
    d.session = session
    d.watch = GroupsWatch(session, d.keys.groups)
    with (d.run_dir / "replay.log").open("w") as log:
        d.replay = subprocess.Popen(
            [sys.executable, "-m", "services.sources", "replay", "--dataset", "salsa_ps", "--loop", "--rate", "2"]
            + ["--robot", f"{d.robot}x", "--wait-subscriber", "0"],
            env=d.env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    d.stopped = None
    try:
        yield d
    finally:
        if d.replay.poll() is None:
            d.replay.kill()
        session.close()
        if d.stopped is None:
            d.stop()


def test_groups_flow(deployment):
    assert deployment.watch.first_after(0.0, lambda m: True, 90) is not None, (deployment.run_dir / "supervisor.log").read_text()


def test_a_killed_grouper_is_restarted_and_keeps_its_history(deployment):
    import zenoh

    from common.messages import groups

    d = deployment
    wait_spares(d.run_dir, {"grouper": 1})
    with d.watch.lock:
        before = incarnation(d.watch.items[-1][1], "grouper")
    old_pid = d.pid("grouper")
    t0 = time.monotonic()
    os.kill(old_pid, signal.SIGKILL)
    took = d.watch.first_after(t0, lambda m: incarnation(m, "grouper") not in (None, before), RESTART_BOUND_S)
    assert took is not None, (d.run_dir / "supervisor.log").read_text()[-3000:]
    print(f"grouper killed: groups through its new process {took:.2f} s later")
    assert d.pid("grouper") != old_pid
    info = service_infos(d.session, d.keys, timeout_s=2.0)["grouper"]
    assert info.config["restarts"] == 1 and info.config["last_exit"].startswith("killed by SIGKILL (signal 9) after")
    log = (d.run_dir / "supervisor.log").read_text()
    assert f"grouper (pid {old_pid}) died: killed by SIGKILL (signal 9)" in log
    assert "restart 1 in 0.0 s (its standby spare takes over)" in log
    replies = d.session.get(f"{d.keys.groups}?last=100", timeout=2.0, consolidation=zenoh.ConsolidationMode.NONE)
    history = [groups.decode(r.ok.payload.to_bytes()) for r in replies if r.ok is not None]
    assert any(incarnation(m, "grouper") == before for m in history), "the history from before the kill was lost"


def test_every_process_exits_within_2_s_of_sigterm(deployment):
    d = deployment
    t0 = time.monotonic()
    d.replay.send_signal(signal.SIGTERM)
    assert d.replay.wait(10) == 0
    replay_s = time.monotonic() - t0
    wait_spares(d.run_dir, {"detector": 1, "orientation": 1, "grouper": 2})  # the grouper's second spare too
    pids = {name: d.pid(name) for name in SUPERVISED}
    rc, text, took = d.stop()
    d.stopped = text
    print(f"replay {replay_s:.2f} s; deploy/stop.sh {took:.2f} s:\n{text}")
    assert replay_s <= STOP_LIMIT_S
    assert rc == 0 and "SIGKILL" not in text and "killing" not in text, text
    report = parse_stop_report(text)
    assert set(report) == set(SUPERVISED) | {f"{s}-spare" for s in ("detector", "orientation", "grouper")}, text
    for name, stop in report.items():
        assert stop["how"] == "exit code 0" and stop["seconds"] <= STOP_LIMIT_S, f"{name}: {stop}"
    for name, pid in pids.items():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)  # reaped by the supervisor, not a zombie
        assert not (d.run_dir / f"{name}.pid").exists()
    assert not (d.run_dir / "supervisor.pid").exists()
