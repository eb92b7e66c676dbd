"""End to end on Zenoh: router, detector, orientation and grouper services and the demo camera, each
a separate process on a free loopback port, with a random namespace and robot id.

Readiness is waited for on liveliness tokens, never by sleeping. One module-scoped pipeline serves
every test (each start costs seconds of CPU on the 2-core CI machine); the tests run in file order:
groups arrive and match the synthetic truth, malformed payloads stop nothing, a third-person people
payload is grouped, bad queries get reply_err, and last, one service is restarted with another backend.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import msgpack
import pytest

from common.group_metric import score_frames
from common.health import service_infos
from common.keys import ALL_GROUPS
from common.messages import MessageError, camera_frame, groups, people
from common.runtime.inbox import Inbox
from common.runtime.local_pipeline import LocalPipeline, ServiceFailed
from common.scene_io import read_frames
from common.truth_match import relabel
from services.sources.replay import people_from_frame
from tests.conftest import dataset

SERVICES = ("detector", "orientation", "grouper")


class Pipeline(LocalPipeline):
    """The running system plus what the test's subscriber collected."""

    def __init__(self, tmp: Path) -> None:
        super().__init__(tmp, prefix="it")
        self.groups: list = []  # decoded groups payloads, in arrival order
        self.truth: dict[int, object] = {}  # seq -> FrameTruth seen on the camera key
        self.camera: dict[int, object] = {}  # seq -> decoded camera frame, up to the replayed window's end
        self.tracked: set[int] = set()  # seqs the orientation service published people for (its tracker saw them)
        self.lock = threading.Lock()


def _collect(p: Pipeline, stop: threading.Event) -> None:
    """Drain the test's inbox: groups payloads, and the truth of each camera frame by seq."""
    while not stop.is_set():
        for item in p.inbox.wait(0.2):
            try:
                if item.key == p.keys.groups:
                    decoded = groups.decode(item.data)
                elif item.key == p.keys.people:
                    decoded = people.decode(item.data)
                else:
                    decoded = camera_frame.decode(item.data)  # with colour: the detector measures colour signatures
            except MessageError:  # the malformed-payload test puts garbage on the camera key too
                continue
            with p.lock:
                if item.key == p.keys.groups:
                    p.groups.append(decoded)
                elif item.key == p.keys.people:
                    if decoded.source == "orientation":
                        p.tracked.add(decoded.seq)
                else:
                    p.truth[decoded.seq] = decoded.truth
                    if decoded.seq < REPLAYED.stop:  # the offline chain replays the stream from its start
                        p.camera[decoded.seq] = decoded


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    p = Pipeline(tmp_path_factory.mktemp("pipeline"))
    stop = threading.Event()
    collector = None
    try:
        p.start_router()
        p.start("detector", "-m", "services.detector", "--backend", "depth")
        # The scene world teleports everyone every 0.5 s: a track published through a miss would be a ghost of
        # the last scene (and, without a box, unmatched by the box-based score), so off, as --confirm-s 0 below;
        # and a teleport within a track's gate reads as a walk of metres per second, so the grouper's rule
        # that walkers are in no group (--max-member-speed-mps) is off too. Nobody in it comes back into view
        # (each scene draws new people), so re-identifying by colours (--track-colours) can only join two
        # strangers of like clothes: off as well (the detector still sends the colours).
        p.start("orientation", "-m", "services.orientation", "--publish-coasting-s", "0", "--track-colours", "off")
        p.start("grouper", "-m", "services.grouper", "--method", "growl", "--confirm-s", "0", "--max-member-speed-mps", "0")
        wait_services(p, set(SERVICES), 90)
        p.inbox = Inbox()
        p.subs = [
            p.session.declare_subscriber(p.keys.groups, p.inbox.add(p.keys.groups, 64)),
            p.session.declare_subscriber(p.keys.camera_frame, p.inbox.add(p.keys.camera_frame, 64)),
            p.session.declare_subscriber(p.keys.people, p.inbox.add(p.keys.people, 64)),
        ]
        collector = threading.Thread(target=_collect, args=(p, stop), daemon=True)
        collector.start()
        p.start("demo", "-m", "services.sources", "demo", "--rate", "10", "--hold", "0.5", "--seed", "7", "--duration", "120")
        yield p
    finally:
        stop.set()
        if collector is not None:
            collector.join(5)
        for sub in getattr(p, "subs", []):
            sub.undeclare()
        p.stop_all()


def wait_services(p: Pipeline, names: set[str], timeout_s: float) -> None:
    try:
        p.wait_services(names, timeout_s)
    except ServiceFailed as exc:
        pytest.fail(str(exc))


def wait_for(predicate, timeout_s: float, what: str, p: Pipeline):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    logs = "\n".join(f"--- {n}\n{p.log_text(n)[-1500:]}" for n in p.logs)
    pytest.fail(f"timed out after {timeout_s} s waiting for {what}\n{logs}")


def robot_groups(p: Pipeline, after: int = 0) -> list:
    with p.lock:
        return [g for g in p.groups[after:] if g.frame_id == "robot"]


def test_groups_arrive_on_the_key_and_through_a_query(pipeline):
    p = pipeline
    wait_for(lambda: len(robot_groups(p)) >= 20, 60, "20 groups payloads", p)
    got = robot_groups(p)
    seqs = [g.seq for g in got]
    assert seqs == sorted(seqs), "groups payloads out of order"
    last = got[-1]
    assert [s.service for s in last.trace] == ["detector", "orientation", "grouper"]
    assert last.model.method == "growl" and len(last.model.sha256) == 64
    assert last.pair_probabilities is not None and last.pair_probabilities.shape == (len(last.people),) * 2
    replies = list(p.session.get(ALL_GROUPS, timeout=3.0))
    mine = [groups.decode(r.ok.payload.to_bytes()) for r in replies if r.ok is not None and str(r.ok.key_expr) == p.keys.groups]
    assert len(mine) == 1 and mine[0].seq >= last.seq


# Scored window, fixed before looking at results: skip the first 10 frames (links still forming),
# then 100 frames = 20 scenes of 5 frames (groups of 2-4, singletons, walkers in changing layouts).
SCORED = range(10, 110)
# The frames the test keeps for the offline chain's replay (the comparison window may start later than
# SCORED when the test missed one of the stream's first frames, see below).
REPLAYED = range(140)


def _scored_pairs(p: Pipeline) -> list:
    wait_for(lambda: any(g.seq >= SCORED[-1] for g in robot_groups(p)), 60, f"the groups of frame {SCORED[-1]}", p)
    with p.lock:
        pairs = [(g, p.camera[g.seq]) for g in p.groups if g.frame_id == "robot" and g.seq in SCORED and g.seq in p.camera]
    assert len(pairs) >= 90, f"only {len(pairs)} of {len(SCORED)} frames were grouped and seen"
    return pairs


def _in_truth_ids(g, truth, rename: dict[str, str] | None = None) -> set[frozenset[str]]:
    """Groups in truth ids; a person no truth box matches keeps its own id (``unmatched:<id>``), renamed by
    ``rename`` (service track id -> offline track id: the two trackers' id counters differ)."""
    rename = rename or {}
    groups = relabel(g.member_groups(), {x.id: x.box for x in g.people}, truth.boxes)
    prefix = "unmatched:"
    return {
        frozenset(prefix + rename.get(m[len(prefix) :], m[len(prefix) :]) if m.startswith(prefix) else m for m in group)
        for group in groups
    }


def test_the_services_group_exactly_as_the_offline_chain(pipeline):
    """Zenoh, the codecs, the joiner and the queues lose nothing: every groups payload equals what the
    offline chain of the three services' payload steps (services.pipeline.chain) gives on the same
    camera frame in this process.

    The orientation step tracks people, so the chain tracks too and replays the stream: its tracker
    is given exactly the frames the service's tracker was given (those it published people for; a
    latest-only queue may have dropped others). When this test's subscriber missed one of those (the
    very first frame can race the subscription), the replay starts after it, and frames are compared
    once every track the missed frame could have touched has ended or been confirmed in both
    (``HISTORY`` frames: a coasting track's lifetime plus its confirmation)."""
    import math
    from dataclasses import replace

    from services.detector.backends import make_backend
    from services.grouper.group_tracking import GroupTrackerParams
    from services.grouper.methods import make_method
    from services.orientation.orientation_model import OrientationModel
    from services.orientation.tracking import TrackerParams
    from services.pipeline.chain import build_chain

    # the orientation service's defaults but --publish-coasting-s 0 --track-colours off; the grouper's as started above
    tracking = replace(TrackerParams().without_colours(), publish_coasting_s=0.0)
    history = math.ceil(tracking.max_age_s * 10) + tracking.min_hits  # frames at the demo's 10 fps
    parts = (make_backend("depth"), OrientationModel.load(), "growl", make_method("growl"))
    chain = build_chain(*parts, tracking=tracking, group_tracking=GroupTrackerParams(confirm_s=0.0, max_member_speed_mps=0.0))
    p = pipeline
    wait_for(lambda: any(g.seq >= REPLAYED[-1] for g in robot_groups(p)), 60, f"the groups of frame {REPLAYED[-1]}", p)
    with p.lock:
        tracked = sorted(s for s in p.tracked if s in REPLAYED)
        frames = dict(p.camera)
        grouped = {g.seq: g for g in p.groups if g.frame_id == "robot" and g.seq in REPLAYED}
    missing = [s for s in tracked if s not in frames]
    replay_from = missing[-1] + 1 if missing else 0
    compared_window = range(max(SCORED.start, replay_from + history if missing else 0), REPLAYED.stop)
    assert len(compared_window) >= 100, f"this test missed tracked frames {missing}: too few left to compare"
    differing, compared = [], 0
    same_track: dict[str, str] = {}  # service track id -> offline track id (the id counters differ)
    for seq in (s for s in tracked if s >= replay_from):
        frame = frames[seq]
        offline_people = chain.perceive(frame)
        if seq not in grouped:
            continue  # the grouper's latest-only queue dropped it
        g, offline = grouped[seq], chain.group_people(offline_people)
        if seq not in compared_window:
            continue
        compared += 1
        if [(x.box, x.score) for x in offline.people] != [(x.box, x.score) for x in g.people]:
            differing.append((g.seq, "people: a box or score, or who is published"))
        elif any(same_track.setdefault(x.id, y.id) != y.id for x, y in zip(g.people, offline.people)):
            differing.append((g.seq, "a person's track id is not the one it had in the earlier frames"))
        elif _in_truth_ids(offline, frame.truth) != _in_truth_ids(g, frame.truth, same_track):
            service_groups = sorted(map(sorted, _in_truth_ids(g, frame.truth, same_track)))
            offline_groups = sorted(map(sorted, _in_truth_ids(offline, frame.truth)))
            differing.append((g.seq, f"groups: service {service_groups}, offline {offline_groups}"))
    assert compared >= 0.9 * len(compared_window), f"only {compared} of {len(compared_window)} frames compared"
    assert len(set(same_track.values())) == len(same_track), "two service tracks are one offline track"
    assert not differing, f"frames whose groups or detections differ from the offline chain: {differing}"


# Target of the distributed-system issue (seed 7, window SCORED): the offline chain gives 0.869 on this seed
# (`python -m benchmarks.bench_demo_accuracy --seeds 7 0 1 2 --oracle none theta`; 0.797 before the depth
# detector joined and widened partly hidden people, 0.850 with the previous orientation model), and the services
# equal the offline chain (test above).
def test_groups_match_the_synthetic_truth(pipeline):
    pairs = _scored_pairs(pipeline)
    truths = [frame.truth.groups for _, frame in pairs]
    found = [relabel(g.member_groups(), {x.id: x.box for x in g.people}, frame.truth.boxes) for g, frame in pairs]
    score = score_frames(truths, found)
    assert score.f1 >= 0.8, (
        f"Setti F1@2/3 {score.f1:.3f} (P {score.precision:.3f}, R {score.recall:.3f}) over {score.frames} frames"
    )


def test_malformed_payloads_stop_nothing(pipeline):
    p = pipeline
    before = {name: info.counters["rejected"] for name, info in service_infos(p.session, p.keys).items()}
    valid = camera_frame.encode(camera_frame.decode(_any_camera_payload(p)), depth_format="png")
    garbage = [
        b"",
        b"\xc1\xc1",
        b"not msgpack at all",
        msgpack.packb({"schema": "growl.people", "v": 99}),
        msgpack.packb([1, 2, 3]),
        valid[: len(valid) // 2],
    ]
    keys = (p.keys.camera_frame, p.keys.detections, p.keys.people)

    def every_service_rejected() -> bool:
        # Inputs are latest-only queues: a valid frame arriving before a busy worker reads the garbage
        # legitimately replaces it, so the burst is repeated until each service has seen (and counted) one.
        for key in keys:
            for data in garbage:
                p.session.put(key, data)
        now = service_infos(p.session, p.keys)
        return all(name in now and now[name].counters["rejected"] > before.get(name, 0) for name in SERVICES)

    wait_for(every_service_rejected, 30, "every service counting a rejected payload", p)
    seen = len(p.groups)
    wait_for(lambda: len(robot_groups(p, seen)) >= 10, 30, "groups after the malformed payloads", p)
    for name in SERVICES:
        assert p.procs[name].poll() is None, f"{name} died:\n{p.log_text(name)[-2000:]}"
    after = service_infos(p.session, p.keys)
    for name in SERVICES:
        assert after[name].counters["rejected"] > before.get(name, 0), f"{name} counted no rejection: {after[name].counters}"
        assert after[name].last_rejection
    assert "rejected a payload" in p.log_text("grouper")


def _any_camera_payload(p: Pipeline) -> bytes:
    """One real camera payload, captured from the demo stream."""
    box: list[bytes] = []
    sub = p.session.declare_subscriber(p.keys.camera_frame, lambda s: box.append(s.payload.to_bytes()))
    try:
        wait_for(lambda: box, 10, "a camera frame", p)
    finally:
        sub.undeclare()
    return box[0]


@pytest.mark.shared_data
def test_third_person_people_from_an_external_tracker_are_grouped(pipeline):
    p = pipeline
    frame = read_frames(dataset("salsa_ps"))[100]
    msg = people_from_frame(frame, p.keys.robot, 424242, "salsa_ps")
    pub = p.session.declare_publisher(p.keys.people)
    try:
        for _ in range(3):  # latest-only input: the orientation stream may overwrite one
            pub.put(people.encode(msg))
            time.sleep(0.1)

        def found():
            with p.lock:
                return [g for g in p.groups if g.frame_id == "salsa_ps" and g.seq == 424242]

        g = wait_for(found, 15, "the groups of the replayed frame", p)[0]
    finally:
        pub.undeclare()
    assert {x.id for x in g.people} == set(frame.ids)
    assert score_frames([frame.groups], [g.member_groups()]).f1 >= 0.5


def test_bad_query_parameters_get_reply_err(pipeline):
    p = pipeline
    for selector, reason in ((f"{p.keys.groups}?last=abc", "integer"), (f"{p.keys.groups}?frame=3", "unknown query parameter")):
        replies = list(p.session.get(selector, timeout=3.0))
        assert len(replies) == 1 and replies[0].err is not None, selector
        assert reason in replies[0].err.payload.to_string()
    import zenoh

    history = [
        r for r in p.session.get(f"{p.keys.groups}?last=5", timeout=3.0, consolidation=zenoh.ConsolidationMode.NONE) if r.ok
    ]
    published = [groups.decode(r.ok.payload.to_bytes()).trace[-1].published_ns for r in history]
    assert len(published) == 5 and published == sorted(published), "history is not oldest first"


def test_restarting_one_service_with_another_backend_is_visible(pipeline):
    p = pipeline
    infos = service_infos(p.session, p.keys)
    assert infos["detector"].model["id"] == "depth"
    others = {name: infos[name].incarnation for name in ("orientation", "grouper")}
    assert p.stop("detector") == 0
    wait_for(
        lambda: (
            "detector"
            not in {
                str(r.ok.key_expr).rsplit("/", 1)[-1] for r in p.session.liveliness().get(p.keys.alive_all, timeout=1.0) if r.ok
            }
        ),
        10,
        "the detector's token to go",
        p,
    )
    p.start("detector", "-m", "services.detector", "--backend", "truth")
    wait_services(p, {"detector"}, 60)
    infos = service_infos(p.session, p.keys)
    assert infos["detector"].model["id"] == "truth"
    assert {name: infos[name].incarnation for name in others} == others, "another service restarted"
    seen = len(p.groups)

    def truth_payloads():
        return [g for g in robot_groups(p, seen) if g.trace and g.trace[0].model_id == "truth"]

    wait_for(lambda: len(truth_payloads()) >= 5, 30, "groups computed from the truth backend", p)
    assert all(proc.poll() is None for name, proc in p.procs.items() if name != "demo")


def test_sigterm_stops_each_service_cleanly(pipeline):
    p = pipeline
    for name in SERVICES:
        assert p.stop(name) == 0, f"{name} did not exit cleanly:\n{p.log_text(name)}"
    left = [r for r in p.session.liveliness().get(p.keys.alive_all, timeout=1.0) if r.ok]
    assert left == [], f"tokens left: {[str(r.ok.key_expr) for r in left]}"
