"""``StepLoop``: the worker loop of a one-input service (the detector and the grouper).

Both runners did the same thing around their step function: wait for input, take the newest payload
that decodes (older ones count as dropped, newer malformed ones as rejected), run the step, publish
the result, count it as processed, and reject (count, remember, warn rate-limited) an input the step
fails on instead of stopping. Written once here so the two cannot drift apart; each runner only
says how to decode, what the step is, which failures belong to the input and how to publish.

The orientation service joins two inputs by ``seq`` and keeps its own loop around the join.

The loop needs only the part of ``ServiceRuntime`` named by ``LoopRuntime``, so it is tested with a
fake runtime and no Zenoh session (tests/test_step_loop.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

from common.messages.codec import MessageError
from common.runtime.inbox import Item

In = TypeVar("In")
Out = TypeVar("Out")


class LoopInbox(Protocol):
    def wait(self, timeout: float) -> list[Item]: ...


class LoopRuntime(Protocol):
    """What ``StepLoop`` uses of ``ServiceRuntime``."""

    @property
    def inbox(self) -> LoopInbox: ...

    @property
    def running(self) -> bool: ...

    def latest_valid(self, items: list[Item], decode: Callable[[bytes], Any]) -> tuple[Item, Any] | None: ...

    def reject(self, item: Item, error: Exception) -> None: ...

    def count(self, counter: str, n: int = 1) -> None: ...

    def published(self) -> None: ...


def _as_is(msg: object, error: Exception) -> Exception:
    return error


def guarded(decode: Callable[[bytes], In]) -> Callable[[bytes], In]:
    """``decode`` that raises only ``MessageError``: any other exception (a decoder bug a hostile
    payload found) becomes one naming its type, so the payload is rejected, not the service."""

    def safe_decode(data: bytes) -> In:
        try:
            return decode(data)
        except MessageError:
            raise
        except Exception as exc:
            raise MessageError(f"decoder failed ({type(exc).__name__}: {str(exc)[:200]})") from exc

    return safe_decode


@dataclass
class StepLoop(Generic[In, Out]):
    """Decode the newest valid input, ``step(msg, received_ns)``, ``publish(out)``, count.

    ``failures`` are the exceptions that mean "this input cannot be processed" (the input is
    rejected, counted with its reason, and the loop goes on). The default is every ``Exception``:
    one hostile payload must never end a service (a camera model that overflowed the depth
    backend's grid arithmetic once did, with ``OverflowError``), and the step and the encoding of
    its output are both covered. A narrower tuple makes other exceptions end the loop (tests).
    The decoder is ``guarded``: whatever it raises rejects that payload. ``explain(msg, error)`` turns a failure into
    the error recorded as the rejection reason (e.g. to name the method and the input's seq).
    """

    runtime: LoopRuntime
    decode: Callable[[bytes], In]
    step: Callable[[In, int], Out]
    publish: Callable[[Out], None]
    failures: tuple[type[Exception], ...] = (Exception,)
    explain: Callable[[In, Exception], Exception] = _as_is
    wait_s: float = 0.5

    def run(self) -> None:
        """Process inputs until the runtime stops (signal or context exit)."""
        while self.runtime.running:
            self.run_once()

    def run_once(self) -> Out | None:
        """Wait up to ``wait_s`` for input and process the newest valid item; the published output,
        or None when nothing came, nothing decoded, or the step rejected the input."""
        items = self.runtime.inbox.wait(self.wait_s)
        if not items:
            return None
        newest = self.runtime.latest_valid(items, guarded(self.decode))
        if newest is None:
            return None
        item, msg = newest
        try:
            out = self.step(msg, item.received_ns)
        except self.failures as exc:
            self.runtime.reject(item, self.explain(msg, exc))
            return None
        self.runtime.count("processed")
        try:
            self.publish(out)
        except self.failures as exc:  # e.g. an output its encoder refuses
            self.runtime.reject(item, exc)
            return None
        self.runtime.published()
        return out
