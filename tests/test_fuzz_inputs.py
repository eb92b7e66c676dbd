"""Fuzz regression: malformed payloads on each input key (camera, detections, people) through the
real decoder and the real step of the service that reads it, in process, with valid payloads
between them (``benchmarks/fuzz_payloads.py`` makes them; ``benchmarks/bench_fuzz.py`` sends
>= 10,000 per key to the running services over Zenoh).

For each payload: no exception escapes; it is either rejected with a reason (a ``MessageError``
from the decoder, naming the field) or processed; the step may refuse a decoded payload only with a
``ValueError`` (the loops here declare ``failures=(ValueError,)``, so any other exception type, such
as the ``OverflowError`` that once killed the detector, fails the test; the services themselves
survive every exception). The valid payloads between the mutations are processed exactly as a
fresh step processes them, and after the run the grouper finds the same groups as a fresh one.
"""

from __future__ import annotations

import contextlib
import time
import warnings
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import pytest

from benchmarks.fuzz_payloads import Mutator
from common.camera import DEFAULT_CAMERA
from common.detection import Detection
from common.keys import Keys
from common.messages import MessageError, camera_frame, detections, people
from common.messages.camera_frame import CameraFrame
from common.messages.detections import Detections
from common.messages.people import People, PersonEntry
from common.runtime.service import ServiceRuntime
from common.runtime.step_loop import StepLoop
from common.runtime.zenoh_config import ZenohSettings
from services.sources.demo_camera import DemoScenario
from tests.test_messages import make_frame

KEY = "t/r/in"
# mutations per key here (the benchmark sends >= 10,000 each) and a valid payload after every so many
N_PER_KEY = {"camera": 1000, "detections": 150, "people": 1000}
VALID_EVERY = {"camera": 100, "detections": 30, "people": 50}
STAMP_STEP_NS = 10_000_000


@pytest.fixture(scope="module")
def demo() -> Any:
    return next(DemoScenario(seed=3).frames())


def _runtime(name: str) -> ServiceRuntime:
    rt = ServiceRuntime(name, Keys("t", "r"), ZenohSettings())
    rt.inbox.add(KEY, capacity=3)
    return rt


class Clock:
    """Capture stamps of the run: increasing, in the recent past (the decoders refuse the future)."""

    def __init__(self) -> None:
        self.now = time.time_ns() - 3600 * 10**9

    def next(self, step_ns: int = STAMP_STEP_NS) -> int:
        self.now += step_ns
        return self.now


def _fuzz(
    mutator: Mutator,
    n: int,
    clock: Clock,
    feed: Callable[[bytes], str],
    valid: Callable[[int], None],
    every: int,
) -> dict[str, int]:
    """``n`` mutations of ``mutator`` through ``feed`` (returns "rejected" or "processed"), a valid
    payload through ``valid(stamp)`` after every ``every``; the outcome counts."""
    counts = {"rejected": 0, "processed": 0}
    it = iter(mutator)
    for i in range(n):
        mutator.set_stamp(clock.next())
        _category, data = next(it)
        counts[feed(data)] += 1
        if i % every == every - 1:
            valid(clock.next())
    return counts


def _looped(rt: ServiceRuntime, loop: StepLoop) -> Callable[[bytes], str]:
    """Feed one payload to the service's inbox and run its loop once: the outcome of that payload."""

    def push_and_run(data: bytes) -> str:
        before = dict(rt.counters)
        rt.inbox.push(KEY, data)
        loop.run_once()
        return _outcome(rt, before)

    return push_and_run


def _outcome(rt: ServiceRuntime, before: dict[str, int]) -> str:
    rejected = rt.counters["rejected"] - before["rejected"]
    processed = rt.counters["processed"] - before["processed"]
    assert (rejected, processed) in ((1, 0), (0, 1)), f"one payload gave rejected {rejected}, processed {processed}"
    if rejected:
        assert rt.last_rejection and len(rt.last_rejection) > len(KEY) + 2, "a rejection without a reason"
        return "rejected"
    return "processed"


def test_camera_fuzz_through_the_detector(demo):
    from services.detector.backends import make_backend
    from services.detector.step_payload import DetectorStep

    step = DetectorStep(make_backend("depth"))
    fresh = DetectorStep(make_backend("depth"))
    rt = _runtime("detector")
    published: list[Detections] = []

    def decode(data: bytes) -> CameraFrame:
        with contextlib.suppress(MessageError):  # the orientation service decodes depth only
            camera_frame.decode(data, with_rgb=False)
        return camera_frame.decode(data, with_rgb=step.needs_rgb)  # as the service does (colour signatures)

    loop = StepLoop(rt, decode, step, published.append, failures=(ValueError,), wait_s=0.0)
    camera = DEFAULT_CAMERA.to_dict()

    def valid(stamp: int) -> None:
        frame = CameraFrame("r", stamp % 10**6, stamp, camera, demo.depth_mm, demo.rgb, "demo", demo.truth)
        rt.inbox.push(KEY, camera_frame.encode(frame, depth_format="png"))
        out = loop.run_once()
        assert out is not None, f"a valid frame between the mutations was not processed: {rt.last_rejection}"
        assert [d.box for d in out.detections] == [d.box for d in fresh(frame, 0).detections]
        assert out.detections, "the valid demo frame shows people"

    template = camera_frame.encode(replace(make_frame(), seq=1, stamp_ns=1), depth_format="png")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        counts = _fuzz(
            Mutator(template, "camera", seed=1), N_PER_KEY["camera"], Clock(), _looped(rt, loop), valid, VALID_EVERY["camera"]
        )
    assert counts["rejected"] > N_PER_KEY["camera"] // 2 and counts["processed"] > 0, counts


def test_detections_fuzz_through_the_orientation_step(demo):
    from services.orientation.orientation_model import OrientationModel
    from services.orientation.step_payload import OrientationStep

    estimator = OrientationModel.load(None)
    step = OrientationStep(estimator)
    camera = DEFAULT_CAMERA.to_dict()
    # with colour signatures (one band unseen: nil on the wire), so the fuzz reaches their decoding too
    colours = (0.6, 0.3, 0.2, float("nan"), float("nan"), float("nan"))
    boxes = tuple(Detection(tuple(map(float, b)), 0.9, None, colours) for b in demo.truth.boxes.values())  # type: ignore[arg-type]
    assert boxes, "the demo frame shows people"
    counts = {"rejected": 0, "processed": 0}

    def run(data: bytes) -> People | None:
        """The orientation service's handling of one detections payload joined with its depth frame."""
        reason = ""
        try:
            dets = detections.decode(data)
            depth = CameraFrame(dets.robot, dets.seq, dets.stamp_ns, camera, demo.depth_mm)
            out = step(dets, depth, 0)
        except ValueError as exc:  # MessageError or the step's refusal: the service rejects these
            reason = str(exc) or type(exc).__name__
        if reason:
            counts["rejected"] += 1
            return None
        counts["processed"] += 1
        return out

    def valid(stamp: int) -> None:
        assert run(detections.encode(Detections("r", stamp % 10**6, stamp, camera, boxes))) is not None

    template = detections.encode(Detections("r", 1, 1, camera, boxes))
    clock = Clock()
    mutator = Mutator(template, "detections", seed=2)
    got = _fuzz(mutator, N_PER_KEY["detections"], clock, lambda d: _kind(run(d)), valid, VALID_EVERY["detections"])
    assert got["rejected"] > N_PER_KEY["detections"] // 3 and got["processed"] > 0, got

    # after the fuzz: the same valid frames place the same people as a step that never saw it
    fresh = OrientationStep(estimator)
    out = ref = None
    for _ in range(10):
        stamp = clock.next(100_000_000)
        dets = Detections("r", stamp % 10**6, stamp, camera, boxes)
        out = run(detections.encode(dets))
        ref = fresh(dets, CameraFrame("r", dets.seq, stamp, camera, demo.depth_mm), 0)
    assert out is not None and ref is not None and len(out.people) == len(ref.people) == len(boxes)
    placed = sorted((round(p.x, 3), round(p.y, 3)) for p in out.people)
    assert placed == sorted((round(p.x, 3), round(p.y, 3)) for p in ref.people)


def _kind(out: object) -> str:
    return "processed" if out is not None else "rejected"


def _people_payload(demo: Any, stamp: int) -> bytes:
    ppl = tuple(PersonEntry(str(p["id"]), float(p["x"]), float(p["y"]), float(p["theta"])) for p in demo.truth.people)
    return people.encode(People("r", stamp % 10**6, stamp, ppl, source="test"))


def test_people_fuzz_through_the_grouper_and_its_groups_after(demo):
    from services.grouper.service import default_method, load_method
    from services.grouper.step_payload import GrouperStep

    method = default_method()
    estimator = load_method(method, {}, None)
    step = GrouperStep(method, estimator, "fuzzed")
    rt = _runtime("grouper")
    loop = StepLoop(rt, people.decode, step, lambda out: None, failures=(ValueError,), wait_s=0.0)

    def valid(stamp: int) -> None:
        rt.inbox.push(KEY, _people_payload(demo, stamp))
        assert loop.run_once() is not None, f"a valid people payload was not processed: {rt.last_rejection}"

    clock = Clock()
    mutator = Mutator(_people_payload(demo, 1), "people", seed=3)
    counts = _fuzz(mutator, N_PER_KEY["people"], clock, _looped(rt, loop), valid, VALID_EVERY["people"])
    assert counts["rejected"] > N_PER_KEY["people"] // 2 and counts["processed"] > 0, counts

    # after the fuzz: the same valid frames give the same groups as a grouper that never saw it
    reference = GrouperStep(method, load_method(method, {}, None), "fresh")
    fuzzed_groups = fresh_groups = None
    for _ in range(30):  # 3 s at 10 fps: long enough for the group tracker to confirm the groups
        stamp = clock.next(100_000_000)
        rt.inbox.push(KEY, _people_payload(demo, stamp))
        out = loop.run_once()
        assert out is not None
        fuzzed_groups = {frozenset(g) for g in out.member_groups()}
        fresh_groups = {frozenset(g) for g in reference(people.decode(_people_payload(demo, stamp)), 0).member_groups()}
    assert fuzzed_groups == fresh_groups
    assert fuzzed_groups == {frozenset(g) for g in demo.truth.groups}, "the demo scene's groups are found"
