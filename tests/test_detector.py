"""Detector backends (depth, truth), the step function and the evaluation matching."""

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.synthetic import render, synthetic_scene
from common.synthetic.layout import Props, Wall
from services.detector.backends import Detection, make_backend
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
