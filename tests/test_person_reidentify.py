"""Person tracks at the image's sides and re-identification by height: worked examples."""

import math

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from services.orientation.tracking import MeasuredPerson, PersonTracker, TrackerParams
from services.orientation.tracking.appearance import head_height_m
from services.orientation.tracking.measurement import box_at_image_edge
from services.orientation.tracking.visibility import TrackView

STEP_NS = 100_000_000  # 10 fps


def stamp(k: int) -> int:
    return 1_700_000_000_000_000_000 + k * STEP_NS


def test_head_height_is_where_the_ray_through_the_box_top_meets_the_person():
    # A head 1.72 m up at (3.0, 0.4) m on the floor: project it, make a box whose top row is there.
    u, v = DEFAULT_CAMERA.project(np.array([[3.0, 0.4, 1.72]]))[0]
    box = (u - 25.0, v, u + 25.0, v + 250.0)
    assert head_height_m(DEFAULT_CAMERA, 3.0, 0.4, box) == pytest.approx(1.72, abs=1e-6)
    # the same box for someone placed farther away reads taller (the ray climbs with range)
    assert head_height_m(DEFAULT_CAMERA, 4.0, 0.4 * 4 / 3, box) > 1.72 + 0.05
    # a box whose top touches the image's top has lost the head; garbage gives None
    assert head_height_m(DEFAULT_CAMERA, 3.0, 0.4, (u - 25.0, 0.5, u + 25.0, 300.0)) is None
    assert head_height_m(DEFAULT_CAMERA, float("nan"), 0.4, box) is None
    assert head_height_m(DEFAULT_CAMERA, 0.0, 0.0, box) is None  # at the camera: no range


def test_box_at_image_edge_worked_examples():
    assert box_at_image_edge((0.0, 10, 50, 400), 640, 1.0)
    assert box_at_image_edge((300, 10, 639.5, 400), 640, 1.0)
    assert not box_at_image_edge((2.0, 10, 50, 400), 640, 1.0)
    assert box_at_image_edge((2.0, 10, 50, 400), 640, 3.0)


def test_with_edge_confirms_off_only_whole_views_confirm_a_track():
    tracker = PersonTracker(TrackerParams(edge_confirms=False, min_hits=3))
    for k in range(5):  # five frames cut off at the image's side: tracked, never confirmed
        r = tracker.update(stamp(k), [MeasuredPerson(3.0, 1.0, 0.0, at_image_edge=True)])
        assert len(r.tracks) == 1 and not r.confirmed()
    for k in range(5, 8):  # walks into full view: confirmed on its third whole view
        r = tracker.update(stamp(k), [MeasuredPerson(3.0, 1.0, 0.0)])
        assert bool(r.confirmed()) == (k == 7)
    # on (the old rule) every hit counts
    tracker = PersonTracker(TrackerParams(edge_confirms=True, min_hits=3))
    for k in range(3):
        r = tracker.update(stamp(k), [MeasuredPerson(3.0, 1.0, 0.0, at_image_edge=True)])
    assert len(r.confirmed()) == 1


def _seen_then_back(params: TrackerParams, back_height: float) -> tuple[str, list[str]]:
    """A 1.80 m person stands at (3, 0) for 1 s, the camera looks away for 3 s, and someone of
    ``back_height`` shows 1.3 m away (outside the gate). Returns the first id and the ids the
    newcomer is published under."""
    toward = TrackView.from_camera(DEFAULT_CAMERA)
    away = TrackView.from_camera(DEFAULT_CAMERA, yaw=math.pi)
    tracker = PersonTracker(params)
    for k in range(10):
        r = tracker.update(stamp(k), [MeasuredPerson(3.0, 0.0, 0.0, height_m=1.80)], toward)
    (first,) = [t.track_id for t in r.confirmed()]
    for k in range(10, 40):
        tracker.update(stamp(k), [], away)
    ids = []
    for k in range(40, 46):
        r = tracker.update(stamp(k), [MeasuredPerson(3.0, 1.3, 0.0, height_m=back_height)], toward)
        ids.extend(t.track_id for t in r.confirmed() if t.measurement_index == 0)
    return first, ids


def test_a_person_back_in_view_beyond_the_gate_gets_their_id_back_by_height():
    params = TrackerParams(reid_max_distance_m=1.5, reid_height_gate_m=0.05, min_hits=3)
    first, ids = _seen_then_back(params, back_height=1.81)
    assert ids and set(ids) == {first}  # published under the old id from the first confirmed frame
    # someone 0.15 m shorter is another person: a new id
    first, ids = _seen_then_back(params, back_height=1.65)
    assert ids and first not in ids
    # re-identification off: a new id as well
    first, ids = _seen_then_back(TrackerParams(reid_max_distance_m=0.0, min_hits=3), back_height=1.81)
    assert ids and first not in ids
    # and too far away for reid_max_distance_m
    first, ids = _seen_then_back(TrackerParams(reid_max_distance_m=1.0, min_hits=3), back_height=1.81)
    assert ids and first not in ids


def test_height_gate_keeps_a_lost_track_from_a_person_of_another_height():
    toward = TrackView.from_camera(DEFAULT_CAMERA)
    away = TrackView.from_camera(DEFAULT_CAMERA, yaw=math.pi)

    def back_id(params: TrackerParams, height: float) -> tuple[str, str | None]:
        tracker = PersonTracker(params)
        for k in range(10):
            r = tracker.update(stamp(k), [MeasuredPerson(3.0, 0.0, 0.0, height_m=1.80)], toward)
        (first,) = [t.track_id for t in r.confirmed()]
        for k in range(10, 30):  # 2 s out of view (> lost_after_s)
            tracker.update(stamp(k), [], away)
        r = tracker.update(stamp(30), [MeasuredPerson(3.1, 0.0, 0.0, height_m=height)], toward)
        return first, next((t.track_id for t in r.tracks if t.measurement_index == 0), None)

    gated = TrackerParams(height_gate_m=0.1, reid_max_distance_m=0.0)
    first, now = back_id(gated, 1.82)
    assert now == first  # within the gate: the same track
    first, now = back_id(gated, 1.60)
    assert now is not None and now != first  # 0.2 m shorter: someone else, a new track
    first, now = back_id(TrackerParams(height_gate_m=0.0, reid_max_distance_m=0.0), 1.60)
    assert now == first  # heights not used: position alone pairs them


def test_an_edge_measurement_pairs_through_a_wider_gate_but_barely_moves_the_track():
    def after_edge_view(params: TrackerParams) -> tuple[str, str | None, float]:
        tracker = PersonTracker(params)
        for k in range(10):
            r = tracker.update(stamp(k), [MeasuredPerson(3.0, 0.0, 0.0)])
        (first,) = [t.track_id for t in r.tracks]
        r = tracker.update(stamp(10), [MeasuredPerson(3.0, 0.9, 0.0, at_image_edge=True)])
        (t,) = [t for t in r.tracks if t.measurement_index == 0]
        return first, t.track_id, t.y

    first, now, y = after_edge_view(TrackerParams(edge_measurement_std_m=0.6))
    assert now == first and 0.0 < y < 0.3  # paired, pulled a little toward the cut-off view
    first, now, y = after_edge_view(TrackerParams(edge_measurement_std_m=0.0))
    assert now != first  # the ordinary gate: 0.9 m off is someone else


RED = (0.8, 0.1, 0.1, 0.1, 0.1, 0.5)
BLUE = (0.1, 0.2, 0.8, 0.3, 0.3, 0.3)


def _seen_then_away(params: TrackerParams, colours=RED, height: float | None = None) -> tuple[PersonTracker, str]:
    """A person in ``colours`` (and of ``height``) stands at (3, 0) for 1 s (frames 0-9), then the
    camera looks away for 2 s (frames 10-29). Returns the tracker and the person's id."""
    toward = TrackView.from_camera(DEFAULT_CAMERA)
    away = TrackView.from_camera(DEFAULT_CAMERA, yaw=math.pi)
    tracker = PersonTracker(params)
    for k in range(10):
        r = tracker.update(stamp(k), [MeasuredPerson(3.0, 0.0, 0.0, height_m=height, colours=colours)], toward)
    (first,) = [t.track_id for t in r.confirmed()]
    for k in range(10, 30):
        tracker.update(stamp(k), [], away)
    return tracker, first


def _back_with_colours(
    params: TrackerParams, back_xy: tuple[float, float], colours, height: float = 1.80
) -> tuple[str, list[list[str]]]:
    """A 1.80 m person in ``RED`` stands at (3, 0) for 1 s, the camera looks away for 3 s, and
    someone in ``colours`` shows at ``back_xy``. Returns the first id and, per frame after, the
    ids the newcomer is published under."""
    toward = TrackView.from_camera(DEFAULT_CAMERA)
    tracker, first = _seen_then_away(params, RED, 1.80)
    for k in range(30, 40):  # 3 s away in all
        tracker.update(stamp(k), [], TrackView.from_camera(DEFAULT_CAMERA, yaw=math.pi))
    published = []
    for k in range(40, 44):
        r = tracker.update(stamp(k), [MeasuredPerson(*back_xy, 0.0, height_m=height, colours=colours)], toward)
        published.append([t.track_id for t in r.confirmed() if t.measurement_index == 0])
    return first, published


def test_a_person_back_in_view_far_from_where_they_stood_gets_their_id_back_by_colours():
    params = TrackerParams(min_hits=3, reid_max_distance_m=1.0)
    first, published = _back_with_colours(params, (3.0, 2.5), RED)
    # 2.5 m away (beyond reid_max_distance_m, within reid_colour_max_distance_m): the old id, and
    # from the first frame back, before the young track had min_hits views of its own
    assert published == [[first]] * 4
    # too far for the colour distance as well: a new person
    first, published = _back_with_colours(params, (9.5, 0.0), RED)  # 6.5 m away
    assert published[-1] and first not in published[-1]
    # colours off: the height rule alone (1 m) does not reach 2.5 m
    first, published = _back_with_colours(TrackerParams(min_hits=3, reid_max_distance_m=1.0, colour_gate=0.0), (3.0, 2.5), RED)
    assert published[0] == [] and published[-1] and first not in published[-1]


def test_colours_that_disagree_forbid_a_re_identification_that_height_and_position_allow():
    params = TrackerParams(min_hits=3, reid_max_distance_m=1.5)
    first, published = _back_with_colours(params, (3.0, 1.3), BLUE, height=1.81)
    assert published[-1] and first not in published[-1]
    # the same scene without colours on the newcomer: the height rule gives the old id
    first, published = _back_with_colours(params, (3.0, 1.3), None, height=1.81)
    assert published[-1] == [first]


def test_colour_gate_keeps_a_lost_track_from_someone_else_where_it_stood():
    toward = TrackView.from_camera(DEFAULT_CAMERA)

    def back_id(params: TrackerParams, colours) -> tuple[str, str | None]:
        tracker, first = _seen_then_away(params)  # 2 s out of view (> lost_after_s)
        r = tracker.update(stamp(30), [MeasuredPerson(3.1, 0.0, 0.0, colours=colours)], toward)
        return first, next((t.track_id for t in r.tracks if t.measurement_index == 0), None)

    first, now = back_id(TrackerParams(), RED)
    assert now == first
    first, now = back_id(TrackerParams(), BLUE)
    assert now is not None and now != first  # other clothes: someone else, a new track
    first, now = back_id(TrackerParams(pairing_colour_gate=0.0), BLUE)
    assert now == first  # colours off: position alone pairs them


def test_a_bad_colour_signature_is_ignored_with_a_reason():
    tracker = PersonTracker()
    r = tracker.update(
        stamp(0), [MeasuredPerson(3.0, 0.0, 0.0, colours=(0.1, 0.2)), MeasuredPerson(2.0, 1.0, 0.0, colours=(2.0,) * 6)]
    )
    assert len(r.tracks) == 2  # both measurements kept for their positions
    assert any("measurement 0: colours: must have 6 entries, got 2: colours ignored" in x for x in r.reasons)
    assert any("measurement 1: colours[0]: must be in [0, 1] or NaN, got 2.0: colours ignored" in x for x in r.reasons)


def test_a_lost_track_stays_judged_by_colours_until_a_view_with_colours_agrees():
    """A turning robot sees a returning person first cut off at the image's side, often without
    colours: that pairing must not exempt the track from the colour check of the next views."""
    toward = TrackView.from_camera(DEFAULT_CAMERA)

    def ids_after(second: tuple, third: tuple) -> tuple[str, list[str | None]]:
        tracker, first = _seen_then_away(TrackerParams())
        out = []
        for k, colours in ((30, None), (31, second), (32, third)):
            r = tracker.update(stamp(k), [MeasuredPerson(3.05, 0.0, 0.0, colours=colours)], toward)
            out.append(next((t.track_id for t in r.tracks if t.measurement_index == 0), None))
        return first, out

    first, out = ids_after(BLUE, BLUE)
    assert out[0] == first  # no colours: paired by position
    assert out[1] != first and out[2] == out[1]  # then other colours: someone else, a track of their own
    first, out = ids_after(RED, BLUE)
    assert out == [first, first, first]  # the colours agreed once: the track is the person's again


def test_colours_in_the_pairing_cost_keep_two_people_who_pass_close_apart():
    """Two tracks 0.4 m apart; in the next frame each person's measurement lies a little nearer
    the other's track. Position alone swaps them; their colours keep them."""
    import numpy as np

    from services.orientation.tracking.association import ColourEvidence, assign

    predicted = np.array([[3.0, 0.2], [3.0, -0.2]])
    s = np.repeat(np.eye(2)[None] * 0.05, 2, axis=0)
    z = np.array([[3.0, -0.05], [3.0, 0.05]])  # red (track 0's person) now at -0.05, blue at +0.05
    tracks = np.array([RED, BLUE], dtype=float)
    measured = np.array([RED, BLUE], dtype=float)
    no_gate = np.zeros(2, dtype=bool)
    assert set(assign(predicted, s, z, 9.21, 1.5).matches) == {(0, 1), (1, 0)}  # by position: swapped
    kept = assign(predicted, s, z, 9.21, 1.5, colours=ColourEvidence(tracks, measured, no_gate, 0.1, 0.02, 9.0))
    assert set(kept.matches) == {(0, 0), (1, 1)}
    off = assign(predicted, s, z, 9.21, 1.5, colours=ColourEvidence(tracks, measured, no_gate, 0.1, 0.02, 0.0))
    assert set(off.matches) == {(0, 1), (1, 0)}  # no cost term, no gate: position decides
    gated = assign(predicted, s, z, 9.21, 1.5, colours=ColourEvidence(tracks, measured, np.ones(2, dtype=bool), 0.1, 0.02, 0.0))
    assert set(gated.matches) == {(0, 0), (1, 1)}  # the gate alone forbids the swap


def test_a_young_track_on_a_person_whose_odd_view_kept_them_from_their_track_is_merged_into_it():
    toward = TrackView.from_camera(DEFAULT_CAMERA)

    def after(params: TrackerParams) -> tuple[str, list[list[str]], int]:
        tracker, first = _seen_then_away(params)
        published = []
        # back in view: one odd view (an arm across the body) starts a young track, which then
        # takes the person's next views (it is where they are measured)
        tracker.update(stamp(30), [MeasuredPerson(3.0, 0.0, 0.0, colours=BLUE)], toward)
        for k in range(31, 36):
            r = tracker.update(stamp(k), [MeasuredPerson(3.0, 0.3, 0.0, colours=RED)], toward)
            published.append([t.track_id for t in r.confirmed() if t.measurement_index == 0])
        return first, published, len(r.tracks)

    first, published, alive = after(TrackerParams(reid_max_distance_m=0.2, reid_colour_max_distance_m=0.2))
    assert published[-1] == [first] and alive == 1
    first, published, alive = after(
        TrackerParams(reid_max_distance_m=0.2, reid_colour_max_distance_m=0.2, duplicate_distance_m=0.0)
    )
    assert published[-1] and published[-1] != [first] and alive == 2  # without the rule: two tracks, a new id


def test_the_ring_median_equals_numpys_nanmedian():
    import warnings

    import numpy as np

    from services.orientation.tracking.track_table import nan_median_over_samples

    rng = np.random.default_rng(3)
    for samples in (1, 2, 15):
        rings = rng.random((7, samples, 6))
        rings[rng.random(rings.shape) < 0.4] = np.nan
        rings[0, :, 2] = np.nan  # an entry no sample saw
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            expected = np.nanmedian(rings, axis=1)
        np.testing.assert_allclose(nan_median_over_samples(rings), expected, equal_nan=True)


def _expired_then_back(
    params: TrackerParams, back_after_frames: int, back_xy: tuple[float, float], colours
) -> tuple[str, list[str], list[str]]:
    """A person in ``RED`` stands at (3, 0) for 1 s, then is gone from where the camera looks (the
    track is missed in plain view and expires), and after ``back_after_frames`` frames someone in
    ``colours`` shows at ``back_xy``. Returns the first id, the ids ended before the return and
    the ids the newcomer is published under in its first 4 frames."""
    toward = TrackView.from_camera(DEFAULT_CAMERA)
    tracker = PersonTracker(params)
    for k in range(10):
        r = tracker.update(stamp(k), [MeasuredPerson(3.0, 0.0, 0.0, height_m=1.80, colours=RED)], toward)
    (first,) = [t.track_id for t in r.confirmed()]
    ended: list[str] = []
    for k in range(10, 10 + back_after_frames):
        ended.extend(tracker.update(stamp(k), [], toward).ended)
    published: list[str] = []
    for k in range(10 + back_after_frames, 14 + back_after_frames):
        r = tracker.update(stamp(k), [MeasuredPerson(*back_xy, 0.0, height_m=1.80, colours=colours)], toward)
        published.extend(t.track_id for t in r.confirmed() if t.measurement_index == 0)
    return first, ended, published


def test_a_person_back_long_after_their_track_expired_gets_their_id_back_from_the_gallery():
    params = TrackerParams(min_hits=3, gallery_keep_s=60.0, gallery_max_distance_m=6.0)
    first, ended, published = _expired_then_back(params, 100, (3.5, 2.0), RED)  # 10 s later, 2 m off
    assert first in ended  # the track had expired (missed in plain view for max_age_s)
    assert published and set(published) == {first}
    # without the gallery, or in other clothes, or too far, or after the gallery forgot: a new id
    for changed, back_after, xy, colours in (
        ({"gallery_keep_s": 0.0}, 100, (3.5, 2.0), RED),
        ({}, 100, (3.5, 2.0), BLUE),
        ({}, 100, (3.0, 6.5), RED),  # 6.5 m from where the track was last
        ({"gallery_keep_s": 5.0}, 100, (3.5, 2.0), RED),
        ({"colour_gate": 0.0}, 100, (3.5, 2.0), RED),
    ):
        p = TrackerParams(**{"min_hits": 3, "gallery_keep_s": 60.0, "gallery_max_distance_m": 6.0, **changed})
        first, ended, published = _expired_then_back(p, back_after, xy, colours)
        assert first in ended
        assert published and first not in published, (changed, xy, colours)


def test_the_gallery_forgets_on_a_reset_and_holds_at_most_its_size():
    from services.orientation.tracking.gallery import GALLERY_SIZE

    # each person stands 1 cm beside the last: too far for the gallery's 5 mm, so none comes back
    params = TrackerParams(min_hits=3, gallery_keep_s=600.0, gallery_max_distance_m=0.005)
    tracker = PersonTracker(params)
    toward = TrackView.from_camera(DEFAULT_CAMERA)
    k = 0
    for i in range(GALLERY_SIZE + 3):  # people who come, are confirmed, and go
        for _ in range(4):
            tracker.update(stamp(k), [MeasuredPerson(3.0, 0.01 * i, 0.0, colours=RED)], toward)
            k += 1
        for _ in range(17):
            tracker.update(stamp(k), [], toward)
            k += 1
    assert len(tracker._gallery) == GALLERY_SIZE
    # the most recent departures are the ones kept: the last person is still remembered
    assert tracker._gallery.table.state[-1, 1] == pytest.approx(0.01 * (GALLERY_SIZE + 2), abs=1e-3)
    tracker.reset("test")
    assert len(tracker._gallery) == 0
