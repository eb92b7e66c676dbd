"""The synthetic end-to-end pipeline: detector -> orientation -> placement -> grouping -> Setti F1."""

import json

import numpy as np
import torch

from common.cli import dispatch
from services.detector.backends import make_backend
from services.grouper.methods import make_method
from services.orientation.estimator import OrientationEstimator
from services.orientation.network import BiternionNet
from services.orientation.pipeline import perceive_scenes, score_pipeline


def _untrained() -> OrientationEstimator:
    torch.manual_seed(0)
    return OrientationEstimator(BiternionNet(), "0" * 64)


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

    class Oracle:  # groups = the true groups among the perceived people
        def predict(self, frame):
            f = next(x for x in frames if x.perceived.frame == frame.frame)
            return f.perceived.groups

    r = score_pipeline(frames, Oracle())
    assert r["detected_T1"]["f1"] == 1.0
    assert r["all_T1"]["f1"] <= 1.0 and r["perception"]["people"] >= r["perception"]["detected"] > 0


def test_pipeline_eval_cli(capsys, tmp_path):
    from services.orientation.__main__ import COMMANDS

    rc = dispatch("orientation", COMMANDS, None, ["pipeline-eval", "--scenes", "2", "--val-scenes", "0", "--backends", "truth",
                                                  "--method", "proximity", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["backends"]) == {"truth"} and "all_T2/3" in out["backends"]["truth"]
    assert dispatch("orientation", COMMANDS, None, ["pipeline-eval", "--scenes", "2", "--seed", "5", "--val-seed", "6",
                                                    "--backends", "truth", "--json"]) == 2
