"""Zenoh's own message size cap: a message over the largest payload the protocol allows is dropped on
receipt (before any copy reaches a decoder); the readers and the other writers carry on. The sender of
the oversized message may lose its own link for a while (seen here in about 1 run of 8), which only
costs the sender."""

import time

import zenoh

from common.runtime.local_pipeline import free_port
from common.runtime.zenoh_config import ZenohSettings, build_config, max_message_bytes


def _wait(predicate, seconds: float = 5.0) -> bool:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


def test_an_oversized_message_is_dropped_and_the_link_stays_up():
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = zenoh.open(build_config(ZenohSettings(mode="router", connect=(), listen=(endpoint,))))
    reader = zenoh.open(build_config(ZenohSettings(mode="client", connect=(endpoint,))))
    writer = zenoh.open(build_config(ZenohSettings(mode="client", connect=(endpoint,))))
    oversender = zenoh.open(build_config(ZenohSettings(mode="client", connect=(endpoint,))))
    try:
        sizes: list[int] = []
        reader.declare_subscriber("cap/test", lambda sample: sizes.append(len(sample.payload.to_bytes())))
        time.sleep(0.3)  # the subscription reaches the router
        writer.put("cap/test", b"a" * 100)
        assert _wait(lambda: sizes == [100]), f"the first small message did not arrive: {sizes}"
        oversender.put("cap/test", b"b" * (max_message_bytes() + 1024 * 1024))
        time.sleep(0.3)  # the oversized message reaches the router first
        writer.put("cap/test", b"c" * 200)
        assert _wait(lambda: 200 in sizes), f"the link did not carry on after the oversized message: {sizes}"
        assert sizes == [100, 200], f"the oversized message was delivered: {sizes}"
    finally:
        for session in (oversender, writer, reader, router):
            session.close()
