"""The offline chain (services/pipeline): the three services' payload steps on synthetic camera frames,
scored with Setti F1 ("detected" and "all" people), and the ``python -m services.pipeline evaluate`` command."""

import json

import numpy as np
import pytest
import torch

from common.cli import dispatch
from common.synthetic import synthetic_scene
from services.detector.backends import make_backend
from services.grouper.estimator import GroupEstimator
from services.grouper.methods import make_method
from services.orientation.network import BiternionNet
from services.orientation.orientation_model import OrientationModel
from services.pipeline.chain import build_chain
from services.pipeline.frames import camera_frame_of
from services.pipeline.scoring import perceive_scenes, score_pipeline


def _untrained() -> OrientationModel:
    torch.manual_seed(0)
    return OrientationModel(BiternionNet(), "0" * 64)


class FacingCamera:
    """Test double for the orientation network: everyone faces the camera (ray-relative 0)."""

    model_id = "facing-camera"

    def predict(self, depth_mm, boxes):
        return np.zeros(len(boxes))


def test_truth_backend_keeps_every_visible_person_with_its_id():
    frames = perceive_scenes(range(500, 503), make_backend("truth"), _untrained())
    for f in frames:
        assert not f.false_positive_ids
        assert sorted(f.perceived.ids) == sorted(f.truth_all.ids)
        assert f.perceived.groups == f.truth_all.groups
        truth = {p.id: p for p in f.truth_all.people}
        for p in f.perceived.people:
            assert np.hypot(p.x - truth[p.id].x, p.y - truth[p.id].y) < 0.4
    r = score_pipeline(frames, make_method("proximity"))
    assert r["detected_T2/3"] == r["all_T2/3"]
    assert r["perception"]["detected"] == r["perception"]["people"]


def test_depth_backend_scores_and_perfect_grouping_upper_bound():
    frames = perceive_scenes(range(600, 603), make_backend("depth"), _untrained())
    by_seq = {f.people.seq: f for f in frames}

    class Oracle(GroupEstimator):  # groups = the true groups among the perceived people, in payload ids
        name = "oracle"

        def predict(self, frame):
            f = by_seq[int(frame.frame)]
            payload_id = {truth_id: pid for pid, truth_id in f.truth_ids.items()}
            return tuple(tuple(payload_id[m] for m in g) for g in f.perceived.groups)

    r = score_pipeline(frames, Oracle())
    assert r["detected_T1"]["f1"] == 1.0
    assert r["all_T1"]["f1"] <= 1.0 and r["perception"]["people"] >= r["perception"]["detected"] > 0


def test_the_chain_carries_each_detection_whole_to_the_groups_payload():
    """Box, score and floor position of every placed person are the detector's own detection."""
    scene = synthetic_scene(3)
    chain = build_chain(make_backend("depth"), FacingCamera(), "proximity", make_method("proximity", tune=False))
    frame = camera_frame_of(scene, seq=11)
    detections = chain.detect(frame, 0).detections
    out = chain(frame)
    assert out.seq == 11 and [s.service for s in out.trace] == ["detector", "orientation", "grouper"]
    assert len(out.people) >= len(scene.boxes) - 1
    for person in out.people:
        assert person.detection in detections
        assert person.detection.position is not None  # the depth backend measures one; placement keeps it
    assert len({p.detection for p in out.people}) == len(out.people)


def test_a_chain_without_a_grouper_only_perceives():
    chain = build_chain(make_backend("truth"), FacingCamera())
    frame = camera_frame_of(synthetic_scene(4), seq=1)
    assert len(chain.perceive(frame).people) == len(synthetic_scene(4).boxes)
    with pytest.raises(RuntimeError, match="no grouper step"):
        chain(frame)
    with pytest.raises(ValueError, match="both"):
        build_chain(make_backend("truth"), FacingCamera(), "proximity")


def test_evaluate_cli(capsys):
    from services.pipeline.__main__ import COMMANDS

    rc = dispatch(
        "pipeline",
        COMMANDS,
        None,
        ["evaluate", "--scenes", "2", "--val-scenes", "0", "--backends", "truth", "--method", "proximity", "--json"],
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["backends"]) == {"truth"} and "all_T2/3" in out["backends"]["truth"]
    assert (
        dispatch(
            "pipeline",
            COMMANDS,
            None,
            ["evaluate", "--scenes", "2", "--seed", "5", "--val-seed", "6", "--backends", "truth", "--json"],
        )
        == 2
    )
