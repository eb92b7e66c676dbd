"""``StepLoop``, the detector's and grouper's worker loop, on a real ``ServiceRuntime`` that never opens a
Zenoh session: the inbox is fed directly, so counters, rejections and latest-only dropping are the
runtime's own bookkeeping, not a fake's."""

from __future__ import annotations

import logging
import threading
import time

import pytest

from common.keys import Keys
from common.messages import people
from common.messages.people import People
from common.runtime.service import ServiceRuntime
from common.runtime.step_loop import StepLoop
from common.runtime.zenoh_config import ZenohSettings

KEY = "t/r/people"


def runtime() -> ServiceRuntime:
    rt = ServiceRuntime("grouper", Keys("t", "r"), ZenohSettings())
    rt.inbox.add(KEY, capacity=3)
    return rt


def payload(seq: int) -> bytes:
    return people.encode(People("r", seq, 1000 + seq, ()))


def seq_step(msg: People, received_ns: int) -> tuple[int, int]:
    return msg.seq, received_ns


def test_only_the_newest_valid_input_is_processed_and_published():
    rt = runtime()
    published: list[tuple[int, int]] = []
    loop = StepLoop(rt, people.decode, seq_step, published.append, wait_s=0.0)
    for data in (payload(1), payload(2), payload(3), b"junk"):  # capacity 3: payload(1) is pushed out
        rt.inbox.push(KEY, data)
    out = loop.run_once()
    assert out is not None and out[0] == 3 and published == [out]
    assert rt.counters == {**rt.counters, "received": 4, "dropped": 2, "rejected": 1, "processed": 1, "published": 1}
    assert rt.last_rejection is not None and rt.last_rejection.startswith(f"{KEY}: ")


def test_a_step_failure_rejects_that_input_and_the_loop_goes_on(caplog):
    rt = runtime()
    published: list[tuple[int, int]] = []

    def step(msg: People, received_ns: int) -> tuple[int, int]:
        if msg.seq == 7:
            raise ValueError("boxes outside the image")
        return seq_step(msg, received_ns)

    loop = StepLoop(
        rt,
        people.decode,
        step,
        published.append,
        failures=(ValueError,),
        explain=lambda msg, exc: RuntimeError(f"seq {msg.seq}: {exc}"),
        wait_s=0.0,
    )
    rt.inbox.push(KEY, payload(7))
    with caplog.at_level(logging.WARNING, logger="growl.grouper"):
        assert loop.run_once() is None
    assert published == [] and rt.counters["rejected"] == 1 and rt.counters["processed"] == 0
    assert rt.counters["published"] == 0
    assert rt.last_rejection == f"{KEY}: seq 7: boxes outside the image"
    assert "rejected a payload on t/r/people" in caplog.text and "seq 7: boxes outside the image" in caplog.text
    rt.inbox.push(KEY, payload(8))
    out = loop.run_once()
    assert out is not None and out[0] == 8 and published == [out] and rt.counters["processed"] == 1


def test_an_error_outside_the_declared_failures_ends_the_loop():
    rt = runtime()

    def broken(msg: People, received_ns: int) -> None:
        raise RuntimeError("service bug")

    loop = StepLoop(rt, people.decode, broken, lambda out: None, failures=(ValueError,), wait_s=0.0)
    rt.inbox.push(KEY, payload(1))
    with pytest.raises(RuntimeError, match="service bug"):
        loop.run_once()
    assert rt.counters["rejected"] == 0 and rt.counters["processed"] == 0


def test_no_input_waits_and_changes_nothing():
    rt = runtime()
    loop = StepLoop(rt, people.decode, seq_step, lambda out: pytest.fail("nothing to publish"), wait_s=0.05)
    before = dict(rt.counters)
    t0 = time.monotonic()
    assert loop.run_once() is None
    assert time.monotonic() - t0 >= 0.04 and rt.counters == before
    rt.inbox.push(KEY, b"\x00garbage")
    assert loop.run_once() is None and rt.counters["rejected"] == 1 and rt.counters["processed"] == 0


def test_run_processes_until_the_runtime_stops():
    rt = runtime()
    seen: list[int] = []

    def publish(out: tuple[int, int]) -> None:
        seen.append(out[0])
        if out[0] == 3:
            rt.stop.set()

    loop = StepLoop(rt, people.decode, seq_step, publish, wait_s=0.05)
    worker = threading.Thread(target=loop.run)
    worker.start()
    for seq in (1, 2, 3):
        rt.inbox.push(KEY, payload(seq))
        time.sleep(0.1)  # one at a time, so each is processed rather than dropped
    worker.join(timeout=5.0)
    assert not worker.is_alive() and seen == [1, 2, 3]
    assert rt.counters["processed"] == 3 and rt.counters["published"] == 3 and rt.counters["dropped"] == 0
