"""The secure split deployment on loopback: real routers and processes, certificates from
``common.security.init``, 127.0.0.2 standing for the robot's LAN address.

One module-scoped deployment (a secured router and a real grouper process in the grouper role)
serves the tests that need it; the robot, a read-only viewer and an intruder are sessions of this
process with their own folders. Every "cannot" test also shows that the same traffic does flow for
the role allowed to send it, so a test passes because of the policy, not because nothing flowed.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import signal
import stat
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from common.keys import Keys
from common.messages import MessageError, groups, people
from common.messages.people import People, PersonEntry
from common.runtime.local_pipeline import code_path, free_port, service_env, stop_process
from common.runtime.zenoh_config import ZenohSettings, build_config, open_session
from common.security.deployment import create_deployment
from common.security.roles import GROUPER, ROBOT, ROUTER, VIEWER, SecurityError, load_role_folder

HOST = "127.0.0.2"  # the robot's "LAN" address; the router certificate names it
REAL_IDS = ("real-a", "real-b")
FAKE_IDS = ("fake-x", "fake-y")


def wait_for(condition: Callable[[], Any], timeout_s: float, what: str) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def people_payload(robot: str, seq: int, ids: tuple[str, str]) -> bytes:
    """Two people a metre apart facing each other (a group for any method) and one far away."""
    a, b = ids
    return people.encode(
        People(
            robot=robot,
            seq=seq,
            stamp_ns=time.time_ns(),
            people=(
                PersonEntry(a, 2.0, 0.0, 0.0),
                PersonEntry(b, 3.0, 0.0, math.pi),
                PersonEntry(f"{a}-alone", 9.0, 9.0, 1.0),
            ),
            source="test_security",
        )
    )


@dataclass
class Split:
    folders: dict[str, Path]
    other_ca: dict[str, Path]
    keys: Keys
    endpoint: str
    env: dict[str, str]
    router: subprocess.Popen
    grouper: subprocess.Popen
    log_dir: Path

    def settings(self, role: str, folders: dict[str, Path] | None = None) -> ZenohSettings:
        return ZenohSettings(mode="client", connect=(self.endpoint,), security=str((folders or self.folders)[role]))

    def session(self, role: str) -> Any:
        return open_session(self.settings(role), timeout_s=10)

    def cli(self, role: str, *args: str) -> subprocess.CompletedProcess:
        env = {**self.env, "GROWL_SECURITY": str(self.folders[role])}
        return subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, timeout=60)


def start_logged(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    with log.open("w") as out:
        return subprocess.Popen([sys.executable, *args], env=env, stdout=out, stderr=subprocess.STDOUT)


def counter(got: dict[str, int], lock: threading.Lock, name: str) -> Callable[[Any], None]:
    """A subscriber callback that counts its samples in ``got[name]``."""

    def callback(_sample: Any) -> None:
        with lock:
            got[name] += 1

    return callback


@pytest.fixture(scope="module")
def split(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Split]:
    tmp = tmp_path_factory.mktemp("security")
    folders = create_deployment(tmp / "deployment", (HOST,))
    other_ca = create_deployment(tmp / "other", (HOST,))
    keys = Keys(f"sec{uuid.uuid4().hex[:8]}", f"r{uuid.uuid4().hex[:6]}")
    endpoint = f"tls/{HOST}:{free_port(HOST)}"
    env = service_env(endpoint, keys)
    router_env = {**env, "GROWL_ROUTER_SECURITY": str(folders[ROUTER])}
    router = start_logged(["-m", "common.router", "--listen", endpoint], router_env, tmp / "router.log")
    wait_for(lambda: "router listening" in (tmp / "router.log").read_text() or router.poll() is not None, 20, "the router")
    assert router.poll() is None, (tmp / "router.log").read_text()
    grouper_env = {**env, "GROWL_SECURITY": str(folders[GROUPER])}  # the service's default mode: peer, run as client
    grouper = start_logged(["-m", "services.grouper", "--method", "proximity"], grouper_env, tmp / "grouper.log")
    s = Split(folders, other_ca, keys, endpoint, env, router, grouper, tmp)
    try:
        from common.health import wait_alive

        with s.session(VIEWER) as viewer:
            alive = wait_alive(viewer, keys, {"grouper"}, 60)
        assert "grouper" in alive, (tmp / "grouper.log").read_text()[-3000:]
        yield s
    finally:
        stop_process(grouper)
        stop_process(router)


# -- the command that creates the deployment ------------------------------------------------------


def test_init_writes_private_keys_0600_and_certificates_of_one_ca(tmp_path: Path) -> None:
    from cryptography import x509

    out = tmp_path / "d"
    run = subprocess.run(
        [sys.executable, "-m", "common.security", "init", "--out", str(out), "--hosts", "127.0.0.2,robot.local"],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": code_path()},
    )
    assert run.returncode == 0, run.stderr
    ca = x509.load_pem_x509_certificate((out / "ca" / "ca.pem").read_bytes())
    for role in (ROUTER, ROBOT, GROUPER, VIEWER):
        folder = load_role_folder(out / role)
        assert folder.role == role
        secret_files = [folder.key, folder.usrpwd if role == ROUTER else folder.path / "credentials"]
        for path in secret_files:
            assert stat.S_IMODE(path.stat().st_mode) == 0o600, path
        cert = x509.load_pem_x509_certificate(folder.cert.read_bytes())
        cert.verify_directly_issued_by(ca)
    router_cert = x509.load_pem_x509_certificate((out / ROUTER / "cert.pem").read_bytes())
    names = router_cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert {"robot.local", "localhost"} <= set(names.get_values_for_type(x509.DNSName))
    assert {"127.0.0.1", "127.0.0.2"} <= {str(ip) for ip in names.get_values_for_type(x509.IPAddress)}
    dictionary = (out / ROUTER / "usrpwd").read_text().split()
    passwords = {load_role_folder(out / r).password for r in (ROBOT, GROUPER, VIEWER)}
    assert sorted(dictionary) == sorted(f"{r}:{load_role_folder(out / r).password}" for r in (ROBOT, GROUPER, VIEWER))
    assert len(passwords) == 3 and all(p and len(p) >= 30 for p in passwords)
    again = subprocess.run(
        [sys.executable, "-m", "common.security", "init", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONPATH": code_path()},
    )
    assert again.returncode == 2 and "--force" in again.stderr  # an existing CA is never replaced silently


def test_secure_settings_refuse_plain_endpoints_and_the_wrong_folder(tmp_path: Path) -> None:
    folders = create_deployment(tmp_path / "d", ())
    with pytest.raises(ValueError, match="tls/HOST:PORT"):
        ZenohSettings(mode="client", connect=("tcp/127.0.0.1:7447",), security=str(folders[VIEWER]))
    with pytest.raises(ValueError, match="router's folder"):
        build_config(ZenohSettings(mode="client", connect=("tls/127.0.0.1:7447",), security=str(folders[ROUTER])))
    with pytest.raises(ValueError, match="viewer role's folder"):
        build_config(ZenohSettings(mode="router", connect=(), listen=("tls/127.0.0.1:7447",), security=str(folders[VIEWER])))
    with pytest.raises(SecurityError, match="does not exist"):
        build_config(ZenohSettings(mode="client", connect=("tls/127.0.0.1:7447",), security=str(tmp_path / "none")))
    peer = build_config(ZenohSettings(mode="peer", connect=("tls/127.0.0.1:7447",), security=str(folders[ROBOT])))
    # a secure "peer" is the router's client: no listener of its own that would bypass the router
    assert json.loads(peer.get_json("mode")) == "client" and json.loads(peer.get_json("listen/endpoints")) == []


def test_router_refuses_a_non_loopback_plain_listener_unless_insecure() -> None:
    env = {**os.environ, "PYTHONPATH": code_path()}
    exposed = [sys.executable, "-m", "common.router", "--listen", "tcp/0.0.0.0:7447"]
    refused = subprocess.run(exposed, capture_output=True, text=True, timeout=60, env=env)
    assert refused.returncode == 2 and "refusing to listen on tcp/0.0.0.0:7447 without TLS" in refused.stderr
    # with --insecure it warns and tries to listen; 192.0.2.1 (TEST-NET-1) is no address of this
    # host, so the bind fails and nothing is ever exposed
    warned = subprocess.run(
        [sys.executable, "-m", "common.router", "--insecure", "--listen", "tcp/192.0.2.1:7447"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert "WARNING: --insecure" in warned.stderr and "refusing" not in warned.stderr


# -- intruders without credentials ---------------------------------------------------------------


def _open_fails(cfg: Any) -> bool:
    import zenoh

    try:
        session = zenoh.open(cfg)
    except zenoh.ZError:
        return True
    session.close()
    return False


def test_clients_without_the_deployments_credentials_are_refused(split: Split) -> None:
    import zenoh

    plain = zenoh.Config()
    for path, value in (
        ("mode", "client"),
        ("connect/endpoints", [split.endpoint.replace("tls/", "tcp/")]),
        ("scouting/multicast/enabled", False),
    ):
        plain.insert_json5(path, json.dumps(value))
    assert _open_fails(plain), "a plain-TCP client was accepted"
    assert _open_fails(build_config(split.settings(VIEWER, split.other_ca))), "a certificate of another CA was accepted"
    wrong_password = build_config(split.settings(VIEWER))
    wrong_password.insert_json5("transport/auth/usrpwd/password", json.dumps("not-the-password"))
    assert _open_fails(wrong_password), "a wrong password was accepted"
    no_client_cert = build_config(split.settings(VIEWER))
    no_client_cert.insert_json5("transport/link/tls/enable_mtls", json.dumps(False))
    assert _open_fails(no_client_cert), "a client without a certificate was accepted"
    with split.session(VIEWER):  # and the right folder connects
        pass


# -- an authorised viewer stays read-only ----------------------------------------------------------


def test_a_viewer_receives_no_camera_frames(split: Split) -> None:
    k = split.keys
    got: dict[str, int] = {"robot": 0, "viewer": 0, "viewer-everything": 0}
    lock = threading.Lock()

    count = functools.partial(counter, got, lock)

    with split.session(ROBOT) as camera, split.session(ROBOT) as detector, split.session(VIEWER) as viewer:
        subs = [
            detector.declare_subscriber(k.camera_frame, count("robot")),
            viewer.declare_subscriber(k.camera_frame, count("viewer")),
            viewer.declare_subscriber(f"{k.namespace}/**", count("viewer-everything")),
        ]
        pub = camera.declare_publisher(k.camera_frame)
        wait_for(lambda: pub.matching_status.matching, 10, "the robot-side camera subscriber")
        time.sleep(0.3)  # let the viewer's declarations settle too, so a leak would show
        for _ in range(20):
            pub.put(b"\x00" * 1000)
            time.sleep(0.01)
        wait_for(lambda: got["robot"] == 20, 10, "the robot's own subscriber to get all 20 frames")
        time.sleep(0.5)
        for s in subs:
            s.undeclare()
    assert got["viewer"] == 0 and got["viewer-everything"] == 0, got


def test_the_bridged_ros_camera_topics_flow_between_robot_roles_only(split: Split) -> None:
    """zenoh-bridge-ros2dds with the robot's folder publishes the driver's ``camera/camera/...``
    topics and the ROS 2 camera input (robot role) reads them; a viewer gets none of them."""
    key = "camera/camera/color/image_raw"
    got = {"robot": 0, "viewer": 0}
    lock = threading.Lock()

    count = functools.partial(counter, got, lock)

    with split.session(ROBOT) as bridge, split.session(ROBOT) as ros_camera, split.session(VIEWER) as viewer:
        subs = [ros_camera.declare_subscriber(key, count("robot")), viewer.declare_subscriber("camera/**", count("viewer"))]
        pub = bridge.declare_publisher(key)
        wait_for(lambda: pub.matching_status.matching, 10, "the ROS camera input's subscriber")
        time.sleep(0.3)
        for _ in range(10):
            pub.put(b"\x00\x01\x00\x00" + b"\x00" * 100)
            time.sleep(0.01)
        wait_for(lambda: got["robot"] == 10, 10, "the robot role's ROS camera input to get all 10 images")
        time.sleep(0.5)
        for sub in subs:
            sub.undeclare()
    assert got["viewer"] == 0, got


def test_a_viewer_cannot_inject_people_or_groups_and_the_grouper_works_across_the_split(split: Split) -> None:
    k = split.keys
    seen: list[groups.Groups] = []
    raw: list[bytes] = []
    lock = threading.Lock()

    def on_groups(sample: Any) -> None:
        data = sample.payload.to_bytes()
        with lock:
            raw.append(data)
            with contextlib.suppress(MessageError):  # the intruder's fake payload, if it got through
                seen.append(groups.decode(data))

    fake_groups = b"fake groups payload"
    with split.session(ROBOT) as robot, split.session(VIEWER) as intruder, split.session(VIEWER) as watcher:
        sub = watcher.declare_subscriber("groups/**", on_groups)

        def fake_reply(query: Any) -> None:
            query.reply(k.groups, fake_groups)

        fake_queryable = intruder.declare_queryable("groups/**", fake_reply)
        time.sleep(0.3)
        for seq in range(1, 31):
            intruder.put(k.people, people_payload(k.robot, 10_000 + seq, FAKE_IDS))
            intruder.put(k.groups, fake_groups)
            robot.put(k.people, people_payload(k.robot, seq, REAL_IDS))
            time.sleep(0.05)

        def real_groups() -> list[groups.Groups]:
            with lock:
                return [g for g in seen if any(set(e.members) == set(REAL_IDS) for e in g.groups)]

        wait_for(real_groups, 15, "the grouper's groups of the robot's people at the viewer")
        time.sleep(0.5)
        query = split.cli(VIEWER, "-m", "services.grouper", "query", "--json", "--robot", k.robot)
        fake_queryable.undeclare()
        sub.undeclare()
    with lock:
        members = {m for g in seen for e in g.groups for m in e.members}
        people_seen = {p.id for g in seen for p in g.people}
        assert fake_groups not in raw
    assert not members & set(FAKE_IDS) and not people_seen & set(FAKE_IDS), "the viewer's people were grouped"
    assert all(g.seq < 10_000 for g in seen)
    assert query.returncode == 0, query.stderr
    assert "fake" not in query.stdout and "real-a" in query.stdout, query.stdout


def test_a_viewer_or_the_robot_cannot_make_health_report_a_fake_service(split: Split) -> None:
    k = split.keys

    with split.session(VIEWER) as viewer, split.session(ROBOT) as robot:
        tokens = [viewer.liveliness().declare_token(k.alive(name)) for name in ("detector", "fakesvc")]
        tokens.append(robot.liveliness().declare_token(k.alive("grouper2")))
        queryables = [
            viewer.declare_queryable(k.info("detector"), lambda q: q.reply(k.info("detector"), b"fake info")),
            viewer.declare_queryable(k.info("fakesvc"), lambda q: q.reply(k.info("fakesvc"), b"fake info")),
            robot.declare_queryable(k.info("grouper"), lambda q: q.reply(k.info("grouper"), b"fake info")),
        ]
        time.sleep(0.5)
        health = split.cli(VIEWER, "-m", "common.health", "--timeout", "5")
        for q in queryables:
            q.undeclare()
        for t in tokens:
            t.undeclare()
    assert health.returncode == 0, health.stderr
    lines = [line for line in health.stdout.splitlines() if line.strip()]
    assert [line.split(":")[0] for line in lines] == ["grouper"], health.stdout
    assert f"pid {split.grouper.pid}" in lines[0] and "no info" not in lines[0], health.stdout


def test_the_ros_output_crosses_the_split_and_the_robot_cannot_inject_into_it(split: Split) -> None:
    """The ROS 2 output adapter in the grouper role publishes CDR under ``ros/<robot>`` across the
    secured router; a viewer (RViz through a bridge) receives it; the robot role's fake sample on
    the same key is dropped by the router (``ros/**`` is the grouper role's to write)."""
    from common.ros import types as ros_types

    k = split.keys
    topic = f"ros/{k.robot}/groups/tracked"
    received: list[tuple[str, bytes]] = []
    lock = threading.Lock()

    def on_ros(sample: Any) -> None:
        with lock:
            received.append((str(sample.encoding), sample.payload.to_bytes()))

    fake = b"\x00\x01\x00\x00 fake tracked groups"
    env = {**split.env, "GROWL_SECURITY": str(split.folders[GROUPER])}
    adapter = start_logged(["-m", "services.ros_bridge"], env, split.log_dir / "ros_bridge.log")
    try:
        with split.session(ROBOT) as robot, split.session(VIEWER) as viewer:
            from common.health import wait_alive

            assert "ros_bridge" in wait_alive(viewer, k, {"ros_bridge"}, 60), (split.log_dir / "ros_bridge.log").read_text()
            sub = viewer.declare_subscriber(topic, on_ros)
            time.sleep(0.3)

            def tracked() -> list[Any]:
                with lock:
                    samples = [data for enc, data in received if data != fake]
                return [ros_types.deserialize(data, "growl_msgs/msg/TrackedGroupArray", topic) for data in samples]

            for seq in range(1, 41):
                robot.put(k.people, people_payload(k.robot, seq, REAL_IDS))
                robot.put(topic, fake)
                time.sleep(0.05)
                if any(set(g.member_ids) == set(REAL_IDS) for m in tracked() for g in m.groups):
                    break
            wait_for(lambda: any(set(g.member_ids) == set(REAL_IDS) for m in tracked() for g in m.groups), 15, "ROS groups")
            time.sleep(0.3)
            sub.undeclare()
    finally:
        stop_process(adapter)
    with lock:
        assert all(data != fake for _, data in received), "the robot role wrote into the grouper's ROS output"
        assert {enc for enc, _ in received} == {ros_types.cdr_encoding("growl_msgs/msg/TrackedGroupArray")}


def test_the_router_exits_within_2_s_of_sigterm(split: Split) -> None:
    with split.session(VIEWER):  # with clients connected, as in a deployment
        start = time.monotonic()
        split.router.send_signal(signal.SIGTERM)
        code = split.router.wait(10)
        took = time.monotonic() - start
    assert code == 0 and took <= 2.0, f"router exit {code} after {took:.2f} s"
