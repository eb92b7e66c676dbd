"""The Zenoh runtime pieces that need no running system: config builder, inbox, rate-limited log,
and one in-process service runtime (info queryable, liveliness, rejection counting)."""

import json
import logging
import time

import pytest

from common.keys import Keys
from common.messages import service_info
from common.runtime.inbox import Inbox
from common.runtime.local_pipeline import free_port
from common.runtime.rate_log import RateLimitedLog
from common.runtime.zenoh_config import ZenohSettings, build_config, open_session


def test_config_has_explicit_endpoints_and_no_multicast():
    cfg = build_config(ZenohSettings(mode="peer", connect=("tcp/127.0.0.1:7000",)))
    assert json.loads(cfg.get_json("scouting/multicast/enabled")) is False
    assert json.loads(cfg.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7000"]
    assert json.loads(cfg.get_json("listen/endpoints")) == ["tcp/127.0.0.1:0"]  # loopback only, not [::]
    assert json.loads(cfg.get_json("transport/shared_memory/transport_optimization/messages")) == ["put"]
    client = build_config(ZenohSettings(mode="client", connect=("tcp/10.0.0.5:7447",)))
    assert json.loads(client.get_json("listen/endpoints")) == []
    router = build_config(ZenohSettings(mode="router", connect=(), listen=("tcp/127.0.0.1:7001",)))
    assert json.loads(router.get_json("mode")) == "router"


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="mode"):
        ZenohSettings(mode="hub")
    with pytest.raises(ValueError, match="tcp/HOST:PORT"):
        ZenohSettings(connect=("localhost",))
    with pytest.raises(ValueError, match="--cfg"):
        build_config(ZenohSettings(extra=(("transport/link/tx/lease", "not json5 {"),)))


def test_inbox_keeps_the_latest_and_counts_drops():
    counts = {"received": 0, "dropped": 0}
    inbox = Inbox(
        on_receive=lambda: counts.__setitem__("received", counts["received"] + 1),
        on_drop=lambda: counts.__setitem__("dropped", counts["dropped"] + 1),
    )
    inbox.add("a", 1)
    inbox.add("b", 3)
    for i in range(5):
        inbox.push("a", bytes([i]))
        inbox.push("b", bytes([i]))
    items = inbox.wait(0.0)
    assert [(it.key, it.data) for it in items] == [("a", b"\x04"), ("b", b"\x02"), ("b", b"\x03"), ("b", b"\x04")]
    assert counts == {"received": 10, "dropped": 4 + 2}
    t0 = time.monotonic()
    assert inbox.wait(0.05) == [] and time.monotonic() - t0 >= 0.04


def test_rate_limited_log_suppresses_and_reports(caplog):
    log = RateLimitedLog(logging.getLogger("t"), interval_s=0.2)
    with caplog.at_level(logging.WARNING):
        assert log.warning("x", "first")
        assert not log.warning("x", "second")
        assert log.warning("y", "other category")
        time.sleep(0.25)
        assert log.warning("x", "third")
    assert [r.getMessage() for r in caplog.records] == [
        "first",
        "other category",
        "third (1 similar suppressed in the last 0.2 s)",
    ]


def test_service_runtime_answers_info_and_counts_rejections():
    from common.runtime.service import ServiceRuntime

    port = free_port()
    keys = Keys("rt-test", f"r{port}")
    peer = ZenohSettings(mode="peer", connect=(), listen=(f"tcp/127.0.0.1:{port}",))
    with ServiceRuntime("detector", keys, peer, {"backend": "x"}) as rt:
        rt.subscribe(keys.camera_frame)
        rt.ready({"id": "model-a", "sha256": "ab" * 32, "backend": "x"})
        with open_session(ZenohSettings(mode="client", connect=(f"tcp/127.0.0.1:{port}",))) as client:
            alive = [str(r.ok.key_expr) for r in client.liveliness().get(keys.alive_all, timeout=2.0) if r.ok]
            assert alive == [keys.alive("detector")]
            client.put(keys.camera_frame, b"garbage")
            deadline = time.monotonic() + 5
            items = []
            while not items and time.monotonic() < deadline:
                items = rt.inbox.wait(0.1)
            rt.reject(items[0], ValueError("not msgpack"))
            replies = [r for r in client.get(keys.info("detector"), timeout=2.0) if r.ok]
            info = service_info.decode(replies[0].ok.payload.to_bytes())
    assert info.model == {"id": "model-a", "sha256": "ab" * 32, "backend": "x"}
    assert info.counters["received"] == 1 and info.counters["rejected"] == 1
    assert "not msgpack" in info.last_rejection and info.config == {"backend": "x"}
    assert info.versions["eclipse-zenoh"] == "1.10.2"


def test_latest_valid_skips_newer_garbage_and_counts_older_as_dropped():
    from common.messages import people
    from common.messages.people import People
    from common.runtime.inbox import Item
    from common.runtime.service import ServiceRuntime

    rt = ServiceRuntime("grouper", Keys("t", "r"), ZenohSettings())
    valid = [people.encode(People("r", seq, 0, ())) for seq in (1, 2)]
    items = [Item("k", valid[0], 1), Item("k", valid[1], 2), Item("k", b"junk", 3), Item("k", b"", 4)]
    item, msg = rt.latest_valid(items, people.decode)
    assert msg.seq == 2 and item.received_ns == 2
    assert rt.counters["rejected"] == 2 and rt.counters["dropped"] == 1
    assert rt.latest_valid([Item("k", b"junk", 5)], people.decode) is None and rt.counters["rejected"] == 3


def test_reject_input_counts_and_names_the_joined_input(caplog):
    from common.runtime.service import ServiceRuntime

    rt = ServiceRuntime("orientation", Keys("t", "r"), ZenohSettings())
    with caplog.at_level(logging.WARNING, logger="growl.orientation"):
        rt.reject_input("t/r/detections", "seq 12", ValueError("box outside the depth image"))
    assert rt.counters["rejected"] == 1 and rt.counters["processed"] == 0
    assert rt.last_rejection == "t/r/detections: seq 12: box outside the depth image"
    assert "orientation: seq 12 on t/r/detections rejected: box outside the depth image" in caplog.text


def test_declaring_outside_the_with_block_says_so():
    from common.runtime.service import ServiceRuntime

    rt = ServiceRuntime("detector", Keys("t", "r"), ZenohSettings())
    with pytest.raises(RuntimeError, match="inside its `with` block"):
        rt.subscribe("t/r/camera/rgbd")
