"""The live view in the secure split: a view server running as the read-only ``viewer`` role gets the
groups but no camera frame (the router does not forward camera keys to that role), so its page says
the camera image is not available (tests/test_live_view_browser.py checks the page's message); the
same server as the ``robot`` role, beside it, gets both, so the difference is the policy's.

Real processes: a secured router on 127.0.0.2 (standing for the robot's LAN address) and two
``python -m services.grouper view`` servers; this test publishes camera frames as the robot role and
groups payloads as the grouper role.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
import urllib.request
import uuid
from pathlib import Path
from typing import Any

from benchmarks.live_view_probe import http_ok, wait_until
from common.keys import Keys
from common.messages import groups
from common.runtime.local_pipeline import free_port, service_env, stop_process
from common.runtime.zenoh_config import ZenohSettings, open_session
from common.security.deployment import create_deployment
from common.security.roles import GROUPER, ROBOT, ROUTER, VIEWER
from tests.test_live_view import frame_payload, make_groups

HOST = "127.0.0.2"


def _status(port: int) -> dict[str, Any]:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/status.json", timeout=5) as resp:
        return json.loads(resp.read())


def test_viewer_role_gets_groups_and_no_camera(tmp_path: Path) -> None:
    folders = create_deployment(tmp_path / "deployment", (HOST,))
    keys = Keys(f"lvs{uuid.uuid4().hex[:8]}", f"r{uuid.uuid4().hex[:6]}")
    endpoint = f"tls/{HOST}:{free_port(HOST)}"
    env = service_env(endpoint, keys)
    procs: dict[str, subprocess.Popen] = {}

    def start(name: str, args: list[str], extra: dict[str, str]) -> Path:
        log = tmp_path / f"{name}.log"
        with log.open("w") as out:
            procs[name] = subprocess.Popen([sys.executable, *args], env={**env, **extra}, stdout=out, stderr=subprocess.STDOUT)
        return log

    sessions: list[Any] = []
    try:
        router_log = start(
            "router", ["-m", "common.router", "--listen", endpoint], {"GROWL_ROUTER_SECURITY": str(folders[ROUTER])}
        )
        assert wait_until(lambda: "router listening" in router_log.read_text() or procs["router"].poll() is not None, 20)
        assert procs["router"].poll() is None, router_log.read_text()
        ports = {role: free_port() for role in (VIEWER, ROBOT)}
        for role, port in ports.items():
            args = ["-m", "services.grouper", "view", "--port", str(port), "--duration", "60"]
            start(f"view-{role}", args, {"GROWL_SECURITY": str(folders[role])})
        for role, port in ports.items():
            url = f"http://127.0.0.1:{port}/status.json"
            assert wait_until(lambda url=url: http_ok(url, 1.0), 30), (tmp_path / f"view-{role}.log").read_text()
        robot, grouper = (
            open_session(ZenohSettings(mode="client", connect=(endpoint,), security=str(folders[role])))
            for role in (ROBOT, GROUPER)
        )
        sessions += [robot, grouper]
        seq = 0
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:  # until the robot-role server has seen 10 of each (subscriptions propagated)
            robot.put(keys.camera_frame, frame_payload(seq=seq, robot=keys.robot))
            grouper.put(keys.groups, groups.encode(make_groups(seq=seq, robot=keys.robot)))
            seq += 1
            st = _status(ports[ROBOT])
            if st["images_received"] >= 10 and st["groups_received"] >= 10 and _status(ports[VIEWER])["groups_received"] >= 10:
                break
            time.sleep(0.1)
        as_robot, as_viewer = _status(ports[ROBOT]), _status(ports[VIEWER])
        assert as_robot["images_received"] >= 10 and as_robot["groups_received"] >= 10, as_robot
        assert as_viewer["groups_received"] >= 10, as_viewer
        assert as_viewer["images_received"] == 0 and as_viewer["camera_age_s"] is None, as_viewer
        assert as_viewer["bad_payloads"] == {"groups": 0, "camera": 0}
    finally:
        for session in sessions:
            session.close()
        for proc in reversed(list(procs.values())):
            stop_process(proc)
