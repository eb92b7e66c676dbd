"""Person tracking on the floor plane: worked examples of identity, life cycle, velocity, facing, bad input, odom."""

import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from services.orientation.tracking import (
    ExternalIdTracker,
    MeasuredPerson,
    PersonTracker,
    Pose2D,
    TrackerParams,
    association,
    people_to_odom,
    pose_jump_reason,
)
from services.orientation.tracking.kalman import predict, process_noise
from services.orientation.tracking.odom import odom_to_robot_points, robot_to_odom_points

FPS = 10
STEP_NS = 1_000_000_000 // FPS


def stamp(k: int) -> int:
    return 1_700_000_000_000_000_000 + k * STEP_NS


def nearest_track(result, x: float, y: float, within: float = 0.5):
    """The id of the confirmed track nearest (x, y), if one is within ``within`` metres."""
    best = min(result.confirmed(), key=lambda t: math.hypot(t.x - x, t.y - y), default=None)
    if best is None or math.hypot(best.x - x, best.y - y) > within:
        return None
    return best.track_id


def test_two_people_crossing_paths_keep_their_ids():
    # A walks from (-3, -3) to (3, 3), B from (-3, 3) to (3, -3), 1.2 m/s along each diagonal: they meet
    # at the origin at the same instant. Noisy positions, measurements in random order each frame.
    rng = np.random.default_rng(3)
    tracker = PersonTracker()
    speed = 1.2 / math.sqrt(2)
    ids: dict[str, set] = {"A": set(), "B": set()}
    for k in range(int(6 / (speed * 2) * FPS) + 1):
        s = k / FPS
        truth = {"A": (-3 + speed * s, -3 + speed * s), "B": (-3 + speed * s, 3 - speed * s)}
        order = list(truth)
        rng.shuffle(order)
        people = [MeasuredPerson(truth[n][0] + rng.normal(0, 0.05), truth[n][1] + rng.normal(0, 0.05), 0.0) for n in order]
        r = tracker.update(stamp(k), people)
        assert not r.reasons
        if k >= 3:  # confirmed from the third hit
            for n, (x, y) in truth.items():
                ids[n].add(nearest_track(r, x, y))
    assert len(ids["A"]) == 1 and len(ids["B"]) == 1, ids
    assert ids["A"] != ids["B"] and None not in ids["A"] | ids["B"]


def test_occlusion_of_a_few_frames_keeps_the_id():
    tracker = PersonTracker()
    seen = []
    for k in range(30):
        x, y = 1.0 + 0.1 * k, 2.0  # 1 m/s along +x
        occluded = 10 <= k < 16  # 0.6 s unseen, under max_age_s = 1.5
        r = tracker.update(stamp(k), [] if occluded else [MeasuredPerson(x, y, 0.0)])
        (t,) = r.tracks
        seen.append(t.track_id)
        if occluded:
            assert t.coasting and t.confirmed
            assert t.x == pytest.approx(x, abs=0.05)  # coasts along its velocity
        else:
            assert t.measurement_index == 0
    assert len(set(seen)) == 1
    assert t.hits == 30 - 6


def test_confirmed_track_expires_after_max_age():
    params = TrackerParams(max_age_s=1.0)
    tracker = PersonTracker(params)
    for k in range(5):
        r = tracker.update(stamp(k), [MeasuredPerson(2.0, 0.0, 0.0)])
    (t,) = r.tracks
    for k in range(5, 5 + 10):  # last hit at k=4: 1.0 s unseen at k=14
        r = tracker.update(stamp(k), [])
        assert [x.track_id for x in r.tracks] == [t.track_id] and not r.ended
    r = tracker.update(stamp(15), [])
    assert r.tracks == () and r.ended == (t.track_id,)
    r = tracker.update(stamp(16), [MeasuredPerson(2.0, 0.0, 0.0)])  # back: a new person, a new id
    assert r.tracks[0].track_id != t.track_id and not r.tracks[0].confirmed


def test_new_person_is_tentative_until_min_hits_and_a_missed_tentative_is_deleted():
    tracker = PersonTracker(TrackerParams(min_hits=3))
    states = [tracker.update(stamp(k), [MeasuredPerson(3.0, 1.0, 0.5)]).tracks[0].confirmed for k in range(4)]
    assert states == [False, False, True, True]
    assert tracker.update(stamp(4), []).tracks[0].confirmed  # a confirmed track coasts
    tracker = PersonTracker(TrackerParams(min_hits=3))
    tracker.update(stamp(0), [MeasuredPerson(3.0, 1.0, 0.5)])
    r = tracker.update(stamp(1), [])
    assert r.tracks == () and len(r.ended) == 1  # a one-frame false detection does not linger


def test_velocity_converges_on_a_constant_velocity_walker():
    v = (0.8, -0.4)
    tracker = PersonTracker()
    for k in range(31):  # noise-free: exact within 0.01 m/s after 3 s
        r = tracker.update(stamp(k), [MeasuredPerson(1 + v[0] * k / FPS, 2 + v[1] * k / FPS, 0.0)])
    assert math.hypot(r.tracks[0].vx - v[0], r.tracks[0].vy - v[1]) < 0.01
    errors = []
    for seed in range(20):  # 5 cm position noise: median error under 0.15 m/s after 5 s
        rng = np.random.default_rng(seed)
        tracker = PersonTracker()
        for k in range(51):
            s = k / FPS
            r = tracker.update(
                stamp(k), [MeasuredPerson(1 + v[0] * s + rng.normal(0, 0.05), 2 + v[1] * s + rng.normal(0, 0.05), 0.0)]
            )
        errors.append(math.hypot(r.tracks[0].vx - v[0], r.tracks[0].vy - v[1]))
    assert np.median(errors) < 0.15


def test_process_noise_is_the_exact_discretisation():
    # Two predictions of dt/2 must give the same covariance as one of dt (a wrong Q, e.g. dt^2 in the
    # velocity term, fails this).
    x = np.zeros((1, 4))
    p = np.eye(4)[None] * 0.1
    _, one = predict(x, p, 0.2, 0.7)
    _, half = predict(*predict(x, p, 0.1, 0.7), 0.1, 0.7)
    np.testing.assert_allclose(one, half, atol=1e-12)
    assert process_noise(1.0, 2.0)[2, 2] == pytest.approx(2.0)


def test_orientation_is_smoothed_on_the_circle():
    tracker = PersonTracker(TrackerParams(orientation_time_constant_s=0.2))
    for k in range(20):  # alternating 179 deg and -179 deg: the circular mean is 180 deg, the numeric one 0
        theta = math.radians(179 if k % 2 else -179)
        r = tracker.update(stamp(k), [MeasuredPerson(2.0, 0.0, theta)])
    assert abs(abs(r.tracks[0].theta) - math.pi) < math.radians(1.5)
    # a step of the measured facing is followed with the time constant: after 0.2 s, 1 - 1/e of the way
    tracker = PersonTracker(TrackerParams(orientation_time_constant_s=0.2))
    tracker.update(stamp(0), [MeasuredPerson(2.0, 0.0, 0.0)])
    r = tracker.update(stamp(2), [MeasuredPerson(2.0, 0.0, 0.2)])  # a small step: vector blend ~ angle blend
    assert r.tracks[0].theta == pytest.approx(0.2 * (1 - math.exp(-1)), abs=1e-3)
    # a measurement of confidence 0 does not move the facing
    r = tracker.update(stamp(3), [MeasuredPerson(2.0, 0.0, 2.0, confidence=0.0)])
    assert r.tracks[0].theta == pytest.approx(0.2 * (1 - math.exp(-1)), abs=1e-3)


def test_heading_fusion_pulls_the_facing_toward_the_motion_only_when_on_and_walking():
    def run(params, speed):
        tracker = PersonTracker(params)
        for k in range(40):  # walking along +x, facing measured at +90 deg (sideways)
            r = tracker.update(stamp(k), [MeasuredPerson(speed * k / FPS, 0.0, math.pi / 2)])
        return r.tracks[0].theta

    off = TrackerParams(fuse_heading=False)
    on = TrackerParams(fuse_heading=True, heading_fusion_min_speed_mps=0.5, heading_fusion_weight=0.5)
    assert run(off, 1.0) == pytest.approx(math.pi / 2, abs=1e-6)
    assert run(on, 1.0) == pytest.approx(math.pi / 4, abs=math.radians(2))  # half way between facing and heading
    assert run(on, 0.2) == pytest.approx(math.pi / 2, abs=1e-6)  # too slow: the measurement alone


def test_bad_input_older_and_repeated_frames_are_skipped_with_a_reason():
    tracker = PersonTracker()
    for k in range(3):
        before = tracker.update(stamp(k), [MeasuredPerson(1.0, 1.0, 0.0)])
    for bad in (stamp(1), stamp(2)):
        r = tracker.update(bad, [MeasuredPerson(5.0, 5.0, 0.0)])
        assert r.skipped and r.tracks == before.tracks
        assert len(r.reasons) == 1 and "skipped" in r.reasons[0] and str(bad) in r.reasons[0]
    assert "older" in tracker.update(stamp(1), []).reasons[0]
    assert "repeats" in tracker.update(stamp(2), []).reasons[0]
    r = tracker.update(1.5e18, [])  # not an integer
    assert r.skipped and "not an integer" in r.reasons[0]
    r = tracker.update(stamp(3), [MeasuredPerson(1.0, 1.0, 0.0)])
    assert not r.skipped and r.tracks[0].hits == 4  # the skipped frames counted no hit


def test_bad_input_time_jump_resets_tracks_and_ids_are_never_reused():
    tracker = PersonTracker()
    for k in range(4):
        r = tracker.update(stamp(k), [MeasuredPerson(1.0, 1.0, 0.0), MeasuredPerson(3.0, 0.0, 0.0)])
    old = {t.track_id for t in r.tracks}
    r = tracker.update(stamp(3 + 25), [MeasuredPerson(1.0, 1.0, 0.0)])  # 2.5 s later > max_time_jump_s = 2
    assert set(r.ended) == old
    assert len(r.reasons) == 1 and "tracks reset" in r.reasons[0] and "max_time_jump_s" in r.reasons[0]
    (t,) = r.tracks
    assert t.track_id not in old and t.hits == 1 and t.age_s == 0.0
    assert PersonTracker().update(stamp(0), [MeasuredPerson(0.0, 0.0, 0.0)]).tracks[0].track_id not in old | {t.track_id}


def test_bad_input_duplicate_external_id_keeps_both_people_without_the_id():
    tracker = PersonTracker()
    r = tracker.update(
        stamp(0),
        [
            MeasuredPerson(1.0, 0.0, 0.0, external_id="d1"),
            MeasuredPerson(3.0, 0.0, 0.0, external_id="d1"),
            MeasuredPerson(5.0, 0.0, 0.0, external_id="d2"),
        ],
    )
    assert len(r.tracks) == 3
    assert [t.external_id for t in r.tracks] == [None, None, "d2"]
    assert len(r.reasons) == 1 and "'d1'" in r.reasons[0] and "[0, 1]" in r.reasons[0]


def test_bad_input_non_finite_measurements_and_bad_confidence():
    tracker = PersonTracker()
    r = tracker.update(
        stamp(0),
        [
            MeasuredPerson(math.nan, 0.0, 0.0),
            MeasuredPerson(1.0, math.inf, 0.0),
            MeasuredPerson(2.0, 0.0, math.nan),
            MeasuredPerson(4.0, 0.0, 0.0, confidence=1.5),
            "not a person",
        ],
    )  # type: ignore[list-item]
    assert [(t.x, t.theta, t.measurement_index) for t in r.tracks] == [(2.0, None, 2)]
    text = "\n".join(r.reasons)
    assert len(r.reasons) == 5
    for needle in (
        "measurement 0: position (nan",
        "measurement 1: position",
        "measurement 2: theta nan",
        "measurement 3: confidence 1.5",
        "measurement 4: not a MeasuredPerson",
    ):
        assert needle in text
    r = tracker.update(stamp(1), None)  # type: ignore[arg-type]
    assert "frame treated as empty" in r.reasons[0]


def test_bad_input_empty_frame_lets_tracks_coast_and_says_so():
    tracker = PersonTracker()
    for k in range(10):  # 1 m/s along +x, velocity settled
        tracker.update(stamp(k), [MeasuredPerson(1.0 + 0.1 * k, 0.0, 0.0)])
    r = tracker.update(stamp(10), [])
    (t,) = r.tracks
    assert t.coasting and t.x == pytest.approx(2.0, abs=0.02) and t.time_since_update_s == pytest.approx(0.1)
    assert len(r.reasons) == 1 and "no measured people" in r.reasons[0] and "1 track(s) coast" in r.reasons[0]
    assert PersonTracker().update(stamp(0), []).reasons == ()  # nobody tracked, nobody seen: nothing to say


def test_params_are_validated_by_name():
    with pytest.raises(ValueError, match=r"TrackerParams\.max_age_s"):
        TrackerParams(max_age_s=0)
    with pytest.raises(ValueError, match=r"TrackerParams\.gate_chi2"):
        TrackerParams(gate_chi2=math.nan)
    with pytest.raises(ValueError, match=r"TrackerParams\.min_hits"):
        TrackerParams(min_hits=0)
    with pytest.raises(ValueError, match=r"TrackerParams\.heading_fusion_weight"):
        TrackerParams(heading_fusion_weight=1.5)


def test_external_id_tracker_keeps_ids_and_adds_age_and_velocity():
    tracker = ExternalIdTracker()
    for k in range(21):
        s = k / FPS
        people = [
            MeasuredPerson(2.0 + 0.5 * s, 1.0, 0.3, external_id="alice"),
            MeasuredPerson(4.0, -1.0 - 1.0 * s, -0.7, external_id="bob"),
        ]
        r = tracker.update(stamp(k), people[::-1] if k % 2 else people)
        assert [t.track_id for t in r.tracks] == [p.external_id for p in (people[::-1] if k % 2 else people)]
    alice, bob = r.tracks  # input order, own ids
    assert (alice.x, alice.y, alice.theta) == (people[0].x, people[0].y, 0.3)  # passes through as measured
    assert alice.age_s == pytest.approx(2.0) and alice.hits == 21 and alice.confirmed
    assert alice.vx == pytest.approx(0.5, abs=0.02) and alice.vy == pytest.approx(0.0, abs=0.02)
    assert bob.vy == pytest.approx(-1.0, abs=0.02)


def test_external_id_tracker_bad_input_and_expiry():
    tracker = ExternalIdTracker(TrackerParams(max_age_s=0.5))
    tracker.update(stamp(0), [MeasuredPerson(1.0, 0.0, 0.0, external_id="a")])
    r = tracker.update(
        stamp(1),
        [
            MeasuredPerson(1.0, 0.0, 0.0, external_id="a"),
            MeasuredPerson(3.0, 0.0, 0.0, external_id="a"),
            MeasuredPerson(5.0, 0.0, 0.0),
        ],
    )
    assert r.tracks == ()
    assert any("'a' appears in measurements [0, 1]" in x for x in r.reasons)
    assert sum("no usable external id" in x for x in r.reasons) == 3
    r = tracker.update(stamp(7), [MeasuredPerson(1.0, 0.0, 0.0, external_id="a")])  # 0.7 s unseen > 0.5
    assert r.ended == ("a",) and r.tracks[0].age_s == 0.0 and r.tracks[0].hits == 1
    assert tracker.update(stamp(6), []).skipped


def test_odom_transform_worked_example_and_round_trip():
    pose = Pose2D(1.0, 2.0, math.pi / 2)  # robot at (1, 2) facing odom +y
    np.testing.assert_allclose(
        robot_to_odom_points(pose, np.array([[1.0, 0.0], [0.0, 1.0]])), [[1.0, 3.0], [0.0, 2.0]], atol=1e-12
    )  # ahead of it is +y, its left is -x
    (p,) = people_to_odom(pose, [MeasuredPerson(1.0, 0.0, math.pi, confidence=0.4, external_id="e")])
    assert (p.x, p.y) == pytest.approx((1.0, 3.0)) and p.theta == pytest.approx(-math.pi / 2)
    assert (p.confidence, p.external_id) == (0.4, "e")
    rng = np.random.default_rng(0)
    xy = rng.normal(0, 3, (10, 2))
    pose = Pose2D(-0.3, 4.2, 2.5)
    np.testing.assert_allclose(odom_to_robot_points(pose, robot_to_odom_points(pose, xy)), xy, atol=1e-12)


def test_pose_jump_reason():
    a = Pose2D(0.0, 0.0, 0.0)
    assert pose_jump_reason(a, 0, Pose2D(0.1, 0.0, math.radians(2)), STEP_NS) is None  # 1 m/s, 20 deg/s
    assert "jumped 1.00 m" in pose_jump_reason(a, 0, Pose2D(1.0, 0.0, 0.0), STEP_NS)
    assert "turned 90.0 deg" in pose_jump_reason(a, 0, Pose2D(0.0, 0.0, math.pi / 2), STEP_NS)
    assert "not finite" in pose_jump_reason(a, 0, Pose2D(math.nan, 0.0, 0.0), STEP_NS)


def test_robot_turning_at_20_deg_per_s_keeps_ids_in_odom():
    # Four people stand still in the room; the robot turns on the spot at 20 deg/s for 6 s (120 deg)
    # while driving slowly forward. Measured in the robot frame (noisy), moved into odom with the
    # robot's pose, tracked there: each person keeps one id, and the tracks sit still where the people stand.
    rng = np.random.default_rng(7)
    people_odom = np.array([[3.0, 0.5], [3.2, -0.6], [2.0, 2.5], [-1.0, 3.0]])
    tracker = PersonTracker()
    ids: list[set] = [set() for _ in people_odom]
    yaw_rate = math.radians(20)
    for k in range(6 * FPS + 1):
        s = k / FPS
        yaw = yaw_rate * s
        pose = Pose2D(0.1 * s * math.cos(yaw), 0.1 * s * math.sin(yaw), yaw)
        in_robot = odom_to_robot_points(pose, people_odom) + rng.normal(0, 0.05, people_odom.shape)
        thetas = [0.0 - yaw] * len(people_odom)  # everyone faces odom +x
        measured = [MeasuredPerson(float(x), float(y), th) for (x, y), th in zip(in_robot, thetas)]
        r = tracker.update(stamp(k), people_to_odom(pose, measured))
        assert not r.ended
        if k >= 3:
            for i, (x, y) in enumerate(people_odom):
                ids[i].add(nearest_track(r, x, y, within=0.2))
    assert all(len(s) == 1 and None not in s for s in ids), ids
    assert len(set().union(*ids)) == len(people_odom)
    for t in r.tracks:
        assert t.speed_mps < 0.15  # static in odom: a wrong rotation would make them circle the robot
        assert abs(t.theta) < math.radians(1)  # facings brought into odom: all +x


def test_a_coasting_track_does_not_take_a_measurement_a_well_measured_track_explains():
    # A stands at (0, 0), measured every frame; B stood at (0.6, 0) and has coasted for 1 s (its covariance
    # grew). One measurement at (0.25, 0): closer to B in Mahalanobis terms (B is vague), far likelier under A.
    # The cost d2 + ln det S gives it to A; d2 alone would give it to B, and A would start to coast.
    tracker = PersonTracker()
    for k in range(10):
        r = tracker.update(stamp(k), [MeasuredPerson(0.0, 0.0, 0.0), MeasuredPerson(0.6, 0.0, 0.0)])
    a, b = (t.track_id for t in r.tracks)
    for k in range(10, 20):
        r = tracker.update(stamp(k), [MeasuredPerson(0.0, 0.0, 0.0)])
    r = tracker.update(stamp(20), [MeasuredPerson(0.25, 0.0, 0.0)])
    by_id = {t.track_id: t for t in r.tracks}
    assert by_id[a].measurement_index == 0 and by_id[b].coasting


def test_the_euclidean_gate_keeps_a_vague_track_from_taking_a_far_measurement():
    tracker = PersonTracker(TrackerParams(gate_max_distance_m=1.0, max_age_s=3.0))
    for k in range(5):
        r = tracker.update(stamp(k), [MeasuredPerson(0.0, 0.0, 0.0)])
    (old,) = r.tracks
    for k in range(5, 25):  # 2 s of coasting: the covariance now spans metres
        tracker.update(stamp(k), [])
    r = tracker.update(stamp(25), [MeasuredPerson(1.3, 0.0, 0.0)])  # inside the chi-square gate, beyond 1 m
    assert {t.track_id for t in r.tracks if t.coasting} == {old.track_id}
    assert [t.measurement_index for t in r.tracks if t.track_id != old.track_id] == [0]


def test_reset_ends_every_track_and_names_the_cause():
    tracker = PersonTracker()
    r = tracker.update(stamp(0), [MeasuredPerson(1.0, 0.0, 0.0), MeasuredPerson(2.0, 0.0, 0.0)])
    ids = {t.track_id for t in r.tracks}
    r = tracker.reset("robot pose jumped 3.00 m in 0.100 s")
    assert set(r.ended) == ids and r.tracks == () and r.reasons == ("robot pose jumped 3.00 m in 0.100 s: tracks reset",)
    assert tracker.update(stamp(0), []).skipped  # the clock remembers the last stamp: still no going back
    (t,) = tracker.update(stamp(1), [MeasuredPerson(1.0, 0.0, 0.0)]).tracks
    assert t.track_id not in ids and t.hits == 1


def test_numpy_scalars_are_numbers_and_garbage_never_raises():
    tracker = PersonTracker()
    r = tracker.update(np.int64(stamp(0)), [MeasuredPerson(np.float32(1.0), np.float64(2.0), np.float32(0.5))])
    assert not r.reasons and r.tracks[0].x == pytest.approx(1.0) and r.tracks[0].theta == pytest.approx(0.5)
    assert type(r.tracks[0].age_s) is float
    # a stream of random garbage mixed with good people: every frame returns, every bad value is named
    rng = np.random.default_rng(11)
    junk = [math.nan, math.inf, -math.inf, None, "1.0", 1e308, -1e308, True, [1.0], 0.0]
    trackers = (PersonTracker(), ExternalIdTracker())
    for k in range(1, 60):
        people = []
        for _ in range(int(rng.integers(0, 6))):
            values = [junk[int(rng.integers(len(junk)))] if rng.random() < 0.3 else float(rng.normal(0, 3)) for _ in range(3)]
            conf = junk[int(rng.integers(len(junk)))] if rng.random() < 0.2 else None
            ext = [None, "a", "b", 7][int(rng.integers(4))]
            people.append(MeasuredPerson(*values, confidence=conf, external_id=ext))  # type: ignore[arg-type]
        s = stamp(k) if rng.random() > 0.1 else stamp(k - 2)
        for t in trackers:
            r = t.update(s, people)
            assert all(isinstance(x, str) and x for x in r.reasons)
            for tr in r.tracks:
                assert math.isfinite(tr.x) and math.isfinite(tr.y) and math.isfinite(tr.vx)


def _dense_reference(predicted, s, z, gate_chi2, gate_max_distance_m):
    """The assignment written the plain way: every pair's cost in one dense matrix."""
    inv = np.linalg.inv(s)
    diff = z[None, :, :] - predicted[:, None, :]
    d2 = np.einsum("nmi,nij,nmj->nm", diff, inv, diff)
    allowed = (d2 <= gate_chi2) & (np.linalg.norm(diff, axis=2) <= gate_max_distance_m)
    cost = np.where(allowed, d2 + np.log(np.linalg.det(s))[:, None], 1e9)
    rows, cols = linear_sum_assignment(cost)
    return sorted((int(r), int(c)) for r, c in zip(rows, cols) if allowed[r, c])


@pytest.mark.parametrize("n", [1, 7, 40, 120])
def test_sparse_gating_gives_the_dense_assignment(n, monkeypatch):
    rng = np.random.default_rng(n)
    side = math.sqrt(2.0 * n)  # crowded: many pairs compete inside the gates
    predicted = rng.uniform(0, side, (n, 2))
    z = np.concatenate([predicted + rng.normal(0, 0.3, (n, 2)), rng.uniform(0, side, (n // 3, 2))])[rng.permutation(n + n // 3)]
    a = rng.uniform(0.02, 0.5, n)
    s = np.stack([np.diag([x, y]) for x, y in zip(a, a * rng.uniform(0.5, 2, n))])
    s[:, 0, 1] = s[:, 1, 0] = 0.3 * np.sqrt(s[:, 0, 0] * s[:, 1, 1])
    expected = _dense_reference(predicted, s, z, 9.21, 1.5)
    assert expected  # the scene does pair people
    for limit in (0, 10**9):  # k-d tree candidates, dense candidates
        monkeypatch.setattr(association, "DENSE_PAIR_LIMIT", limit)
        got = association.assign(predicted, s, z, 9.21, 1.5)
        assert sorted(got.matches) == expected
        assert set(got.unmatched_tracks) == set(range(n)) - {r for r, _ in expected}
        assert set(got.unmatched_measurements) == set(range(len(z))) - {c for _, c in expected}


# --- where the camera could see: out of view and occluded tracks (visibility.TrackView) ---------------------------

from common.camera import DEFAULT_CAMERA  # noqa: E402
from services.orientation.tracking.kalman import cap_uncertainty  # noqa: E402
from services.orientation.tracking.visibility import TrackView  # noqa: E402


def test_track_view_field_of_view_and_occlusion_worked_examples():
    view = TrackView.from_camera(DEFAULT_CAMERA)  # +-31.3 deg, camera at the origin looking along +x
    assert view.left_rad == pytest.approx(math.atan2(319.5, 525.0))
    pts = np.array([[3.0, 0.0], [3.0, 1.5], [3.0, 1.9], [-3.0, 0.0], [3.0, -1.5], [3.0, -1.9]])
    # 1.5 m aside at 3 m is 26.6 deg, inside by more than the 0.4 m margin (6.8 deg at 3.35 m)? 26.6 + 6.8 > 31.3: no
    np.testing.assert_array_equal(view.in_field_of_view(pts), [True, False, False, False, False, False])
    assert view.in_field_of_view(np.array([[3.0, 1.0]]))[0]  # 18.4 deg + 7.2 deg margin < 31.3 deg
    turned = TrackView.from_camera(DEFAULT_CAMERA, 1.0, 2.0, math.pi / 2)  # at (1, 2) looking along +y
    assert turned.in_field_of_view(np.array([[1.0, 5.0]]))[0] and not turned.in_field_of_view(np.array([[4.0, 2.0]]))[0]
    # behind a measured person (same bearing, 1.5 m nearer): occluded; beside them, or nearer, not
    behind = np.array([[4.0, 0.1], [4.0, 1.5], [2.0, 0.0]])
    np.testing.assert_array_equal(view.occluded(behind, np.array([[2.5, 0.0]])), [True, False, False])
    np.testing.assert_array_equal(view.could_see(behind, np.array([[2.5, 0.0]])), [False, True, True])
    assert not view.occluded(behind, np.zeros((0, 2))).any()


def test_a_person_out_of_view_keeps_their_track_for_unseen_max_age_and_gets_the_id_back():
    # The robot looks away (a turning robot): a standing person is out of view for 10 s, far beyond
    # max_age_s = 1.5 s. In view again, they are paired with their old track at once.
    params = TrackerParams(unseen_max_age_s=30.0)
    tracker = PersonTracker(params)
    toward = TrackView.from_camera(DEFAULT_CAMERA)
    away = TrackView.from_camera(DEFAULT_CAMERA, yaw=math.pi)
    for k in range(5):
        r = tracker.update(stamp(k), [MeasuredPerson(3.0, 0.5, 0.0)], toward)
    (t,) = r.tracks
    for k in range(5, 105):
        r = tracker.update(stamp(k), [], away)
        assert [x.track_id for x in r.tracks] == [t.track_id]
        assert not r.tracks[0].in_view and not r.tracks[0].seeable
    r = tracker.update(stamp(105), [MeasuredPerson(3.1, 0.45, 0.0)], toward)
    assert [(x.track_id, x.measurement_index) for x in r.tracks] == [(t.track_id, 0)]
    # without a view the same gap is a miss in plain view: the track ended after max_age_s
    tracker = PersonTracker(params)
    for k in range(5):
        tracker.update(stamp(k), [MeasuredPerson(3.0, 0.5, 0.0)])
    for k in range(5, 105):
        r = tracker.update(stamp(k), [])
    assert r.tracks == ()
    # and an out-of-view track still ends after unseen_max_age_s
    tracker = PersonTracker(TrackerParams(unseen_max_age_s=5.0))
    for k in range(5):
        tracker.update(stamp(k), [MeasuredPerson(3.0, 0.5, 0.0)], toward)
    alive = [bool(tracker.update(stamp(k), [], away).tracks) for k in range(5, 60)]
    assert alive.index(False) == 50  # the last hit at k=4; 5.0 s later (k=54) it still lives, at k=55 it ends


def test_a_missed_track_in_plain_view_still_ends_after_max_age_even_with_a_long_unseen_max_age():
    tracker = PersonTracker(TrackerParams(max_age_s=1.0, unseen_max_age_s=30.0))
    view = TrackView.from_camera(DEFAULT_CAMERA)
    for k in range(5):
        tracker.update(stamp(k), [MeasuredPerson(3.0, 0.0, 0.0)], view)
    alive = [bool(tracker.update(stamp(k), [], view).tracks) for k in range(5, 20)]
    assert alive.index(False) == 10  # 1.0 s after the last hit


def test_a_person_hidden_behind_a_nearer_one_keeps_their_track():
    params = TrackerParams(unseen_max_age_s=30.0)
    tracker = PersonTracker(params)
    view = TrackView.from_camera(DEFAULT_CAMERA)
    front, back = MeasuredPerson(2.0, 0.0, 0.0), MeasuredPerson(4.0, 0.1, 0.0)
    for k in range(5):
        r = tracker.update(stamp(k), [front, back], view)
    ids = {round(t.x): t.track_id for t in r.tracks}
    for k in range(5, 55):  # 5 s behind the front person, who stays measured
        r = tracker.update(stamp(k), [front], view)
        assert len(r.tracks) == 2
    r = tracker.update(stamp(55), [front, MeasuredPerson(4.0, 0.2, 0.0)], view)
    assert {round(t.x): t.track_id for t in r.tracks} == ids


def test_out_of_view_velocity_decays_and_uncertainty_is_capped():
    # A walker (1 m/s) goes out of view: with coast_velocity_time_constant_s = 1 s the track moves at
    # most about 1 m more, not 10 m in 10 s; its position uncertainty stays at max_position_std_m.
    params = TrackerParams(unseen_max_age_s=30.0, coast_velocity_time_constant_s=1.0, max_position_std_m=0.3)
    tracker = PersonTracker(params)
    toward, away = TrackView.from_camera(DEFAULT_CAMERA), TrackView.from_camera(DEFAULT_CAMERA, yaw=math.pi)
    for k in range(30):
        r = tracker.update(stamp(k), [MeasuredPerson(2.0, -1.0 + 0.1 * k, 0.0)], toward)
    y_last = r.tracks[0].y
    for k in range(30, 130):
        r = tracker.update(stamp(k), [], away)
    assert 0.5 < r.tracks[0].y - y_last < 1.2 and r.tracks[0].speed_mps < 0.01
    cov = tracker._table.cov[0]
    assert max(cov[0, 0], cov[1, 1]) == pytest.approx(0.09, rel=1e-6)


def test_cap_uncertainty_scales_only_what_exceeds_the_caps_and_stays_positive_definite():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(6, 4, 4))
    p = a @ np.swapaxes(a, 1, 2) * 5 + np.eye(4) * 0.01
    capped = cap_uncertainty(p, 0.09, 1.0)
    assert (np.maximum(capped[:, 0, 0], capped[:, 1, 1]) <= 0.09 + 1e-12).all()
    assert (np.maximum(capped[:, 2, 2], capped[:, 3, 3]) <= 1.0 + 1e-12).all()
    assert (np.linalg.eigvalsh(capped) > 0).all()
    np.testing.assert_allclose(capped, np.swapaxes(capped, 1, 2))
    small = np.eye(4)[None] * 0.01
    np.testing.assert_array_equal(cap_uncertainty(small, 0.09, 1.0), small)  # under the caps: unchanged
