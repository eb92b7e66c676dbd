"""Detector backends (depth, truth), the step function and the evaluation matching."""

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.detection import Detection
from common.synthetic import render, synthetic_scene
from common.synthetic.layout import Props, Wall
from services.detector.backends import make_backend
from services.detector.evaluation import evaluate_backend, evaluation_scenes, match_frame
from services.detector.step import detect_people


def test_unknown_backend_and_option():
    with pytest.raises(ValueError, match="unknown detector backend 'nope'"):
        make_backend("nope")
    with pytest.raises(ValueError, match="depth"):
        make_backend("depth", colour="red")


def test_truth_backend_passes_boxes_through():
    f = synthetic_scene(1)
    det = detect_people(make_backend("truth"), f.rgb, f.depth_mm, f.camera, truth_boxes=f.boxes)
    assert sorted(d.box for d in det) == sorted(f.boxes.values())
    with pytest.raises(ValueError, match="truth_boxes"):
        make_backend("truth").detect(f.rgb, f.depth_mm, f.camera)
    with pytest.raises(ValueError, match="inverted"):
        make_backend("truth").detect(None, None, f.camera, truth_boxes=[(10, 10, 5, 20)])


def test_depth_backend_finds_people_in_synthetic_scenes():
    score = evaluate_backend(make_backend("depth"), evaluation_scenes(6, 321))
    assert score.recall >= 0.85 and score.precision >= 0.85, score.as_dict()


def test_depth_backend_positions_are_metric():
    f = synthetic_scene(11)
    dets = make_backend("depth").detect(f.rgb, f.depth_mm, f.camera)
    _, _, _, matches = match_frame(dets, f.boxes, [], 0.4)
    assert len(matches) >= len(f.boxes) - 1
    actors = {a.id: a for a in f.actors}
    for i, pid in matches:
        x, y = dets[i].position
        # the detector sees the near surface: within ~0.3 m of the body centre
        assert np.hypot(x - actors[pid].x, y - actors[pid].y) < 0.35


def test_depth_backend_ignores_walls_and_floor():
    props = Props(walls=(Wall((5.0, 0.0), (-1.0, 0.0), (200, 200, 200)), Wall((0.0, 2.0), (0.0, -1.0), (180, 180, 180))))
    f = render([], DEFAULT_CAMERA, np.random.default_rng(0), props=props)
    assert make_backend("depth").detect(f.rgb, f.depth_mm, f.camera) == []


def test_depth_backend_rejects_bad_images():
    b = make_backend("depth")
    with pytest.raises(ValueError, match="shape"):
        b.detect(None, np.zeros((10, 10), np.uint16), DEFAULT_CAMERA)
    with pytest.raises(ValueError, match="uint16"):
        b.detect(None, np.zeros((480, 640), np.float32), DEFAULT_CAMERA)
    with pytest.raises(ValueError, match="required"):
        b.detect(None, None, DEFAULT_CAMERA)


def test_matching_counts():
    truth = {"a": (0, 0, 10, 20), "b": (50, 0, 60, 20)}
    dets = [Detection((0, 0, 10, 21), 0.9), Detection((0, 1, 10, 20), 0.8), Detection((100, 0, 110, 20), 0.5)]
    tp, fp, fn, matches = match_frame(dets, truth, [(98, 0, 112, 22)], 0.4)
    assert (tp, fp, fn) == (1, 1, 1) and matches == [(0, "a")]


# --- box logic of the depth backend: pieces of one person, heads versus shoulders --------------


def _facing_camera(pid: str, x: float, y: float):
    from common.synthetic.layout import SceneActor

    return SceneActor(pid, x, y, np.pi, None)


def _best_iou(dets, box) -> float:
    from common.detection import box_iou

    return max((box_iou(d.box, box) for d in dets), default=0.0)


@pytest.mark.parametrize("fill_mm", [0, 1500], ids=["depth hole", "nearer pole"])
def test_depth_backend_joins_a_person_cut_in_two_by_a_hole_or_a_nearer_object(fill_mm):
    f = render([_facing_camera("a", 3.5, 0.0)], DEFAULT_CAMERA, noise=False)
    box = f.boxes["a"]
    mid = int((box[0] + box[2]) / 2)
    depth = f.depth_mm.copy()
    depth[:, mid - 12 : mid + 12] = fill_mm  # a vertical stripe through the body: no reading, or a pole 1.5 m away
    joined = make_backend("depth").detect(None, depth, DEFAULT_CAMERA)
    assert _best_iou(joined, box) > 0.85
    # without the join (nor the widening) each side is a box of its own (neither matches at IoU 0.5)
    apart = make_backend("depth", merge_occluded=False, widen_width_m=0.0).detect(None, depth, DEFAULT_CAMERA)
    assert _best_iou(apart, box) < 0.5


def test_depth_backend_keeps_two_people_side_by_side_apart():
    # two people at the same depth with the background visible between them are never joined
    f = render([_facing_camera("a", 3.5, 0.45), _facing_camera("b", 3.5, -0.45)], DEFAULT_CAMERA, noise=False)
    dets = make_backend("depth").detect(None, f.depth_mm, DEFAULT_CAMERA)
    assert len(dets) == 2
    assert _best_iou(dets, f.boxes["a"]) > 0.8 and _best_iou(dets, f.boxes["b"]) > 0.8


def _head_points(xc: float, yc: float, top: float, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points of a standing body seen from above: a torso disc up to 0.82 of the height, a head disc on top."""
    r = np.sqrt(rng.random(600))
    a = rng.random(600) * 2 * np.pi
    torso = (xc + 0.2 * r * np.cos(a), yc + 0.2 * r * np.sin(a), 0.82 * top * (0.6 + 0.4 * rng.random(600)))
    rh = np.sqrt(rng.random(200))
    ah = rng.random(200) * 2 * np.pi
    head = (xc + 0.1 * rh * np.cos(ah), yc + 0.1 * rh * np.sin(ah), top - 0.2 * rng.random(200))
    return tuple(np.concatenate([t, h]) for t, h in zip(torso, head))


def test_depth_split_needs_a_dip_between_two_heads():
    rng = np.random.default_rng(0)
    detector = make_backend("depth")
    # one person with an arm held out sideways at shoulder height: wide, but one head
    X, Y, Z = _head_points(3.0, 0.0, 1.75, rng)
    arm_y = -0.2 - 0.35 * rng.random(150)
    X = np.concatenate([X, 3.0 + 0.04 * rng.standard_normal(150)])
    Y = np.concatenate([Y, arm_y])
    Z = np.concatenate([Z, 1.40 + 0.05 * rng.random(150)])
    idx = np.arange(len(X))
    assert len(detector._split(idx, X, Y, Z)) == 1
    assert len(make_backend("depth", split_dip_m=0.0)._split(idx, X, Y, Z)) == 2  # the shoulder as a second head
    # two people shoulder to shoulder: the height falls between their heads
    a, b = _head_points(3.0, 0.25, 1.75, rng), _head_points(3.0, -0.25, 1.65, rng)
    X, Y, Z = (np.concatenate([p, q]) for p, q in zip(a, b))
    parts = detector._split(np.arange(len(X)), X, Y, Z)
    assert len(parts) == 2
    assert sorted(round(float(np.median(Y[p])), 1) for p in parts) == [-0.2, 0.2]


def test_depth_backend_widens_a_box_that_ends_at_a_nearer_object():
    f = render([_facing_camera("a", 4.0, 0.0)], DEFAULT_CAMERA, noise=False)
    x0, _, x1, _ = f.boxes["a"]
    cut = int(x0 + 0.35 * (x1 - x0))
    depth = f.depth_mm.copy()
    depth[:, cut : int(x1) + 40] = 1500  # a nearer post hides the right two thirds of the person
    narrow = make_backend("depth", widen_width_m=0.0).detect(None, depth, DEFAULT_CAMERA)
    wide = make_backend("depth").detect(None, depth, DEFAULT_CAMERA)
    a = min(narrow, key=lambda d: abs(d.box[0] - x0)).box
    b = min(wide, key=lambda d: abs(d.box[0] - x0)).box
    assert b[0] == a[0] and b[1] == a[1] and b[3] == a[3]  # only the hidden side moves
    # widened to 0.35 m at the person's depth (about 3.9 m to the body's near surface)
    assert b[2] > a[2] + 10 and abs((b[2] - b[0]) - DEFAULT_CAMERA.fx * 0.35 / 3.9) < 6


def test_depth_backend_leaves_a_narrow_person_against_the_out_of_range_background_alone():
    # seen side-on a person is narrower than widen_width_m; in the open, the background beside the
    # body reads nothing (beyond the sensor's range), which is not a dropout hiding more of the body
    from common.synthetic.layout import SceneActor

    side_on = SceneActor("b", 5.0, -0.5, np.pi / 2, None, arm_swing=0.0, abduction=0.03)
    f = render([side_on, _facing_camera("a", 4.0, 0.8)], DEFAULT_CAMERA, noise=False)
    depth = np.where(f.depth_mm > 8000, 0, f.depth_mm).astype(np.uint16)  # the sensor's range, as with noise
    _x0, y0, x1, y1 = f.boxes["b"]
    assert not depth[int(y0 + 0.2 * (y1 - y0)) : int(y0 + 0.6 * (y1 - y0)), int(x1) + 4 : int(x1) + 8].any()
    plain = make_backend("depth", widen_width_m=0.0).detect(None, depth, DEFAULT_CAMERA)
    assert len(plain) == 2
    assert [d.box for d in make_backend("depth").detect(None, depth, DEFAULT_CAMERA)] == [d.box for d in plain]


def test_depth_backend_ignores_a_person_hidden_but_for_the_head():
    f = render([_facing_camera("a", 4.0, 0.0)], DEFAULT_CAMERA, noise=False)
    _x0, y0, _x1, y1 = f.boxes["a"]
    depth = f.depth_mm.copy()
    depth[int(y0 + 0.09 * (y1 - y0)) :, :] = 0  # only the top of the head reads
    assert 150 < np.count_nonzero(depth) < 450  # the truth would not count this person (< 800 px)
    assert make_backend("depth", min_visible_px=0.0).detect(None, depth, DEFAULT_CAMERA)  # the head alone is a blob
    assert make_backend("depth").detect(None, depth, DEFAULT_CAMERA) == []
