"""GROWL learns from real frames, and ``train`` writes a loadable model with a truthful manifest."""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from common.group_metric import TWO_THIRDS, score_frames
from common.scene_io import read_frames, write_frames
from services.grouper.growl import checkpoint
from services.grouper.growl.config import BEST, BEST_SINGLE
from services.grouper.growl.estimator import GROWL
from services.grouper.growl.inference import predict_groups
from services.grouper.growl.training import pair_loss, planned_steps, train
from services.grouper.methods import make_method
from tests.conftest import dataset

torch.set_num_threads(1)
REPO = Path(__file__).resolve().parents[1]


@pytest.mark.shared_data
def test_training_on_a_small_real_subset_beats_one_group_on_later_frames():
    frames = read_frames(dataset("cocktail_party"))
    fit, val, test = frames[:120], frames[120:160], frames[200:]
    config = replace(BEST_SINGLE, epochs=12)
    result = train(config, fit, val, seed=0)
    pred = predict_groups(result.net, config, result.threshold, test)
    truths = [f.groups for f in test]
    one_group = [(tuple(f.ids),) for f in test]
    for t in (TWO_THIRDS, 1.0):
        ours = score_frames(truths, pred, t).f1
        trivial = score_frames(truths, one_group, t).f1
        assert ours > trivial + 0.03, (t, ours, trivial)


def test_pair_loss_variants():
    logits = torch.tensor([[[0.0, 2.0, -2.0], [2.0, 0.0, -1.0], [-2.0, -1.0, 0.0]]])
    labels = torch.tensor([[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    valid = ~torch.eye(3, dtype=torch.bool).unsqueeze(0)
    pos_only = pair_loss(logits, labels, valid, "positives")
    assert torch.isclose(pos_only, torch.nn.functional.softplus(torch.tensor(-2.0)))
    bce = pair_loss(logits, labels, valid, "bce")
    balanced = pair_loss(logits, labels, valid, "balanced")
    assert bce > 0 and balanced > 0 and not torch.isclose(bce, balanced)


@pytest.mark.shared_data
def test_estimator_fit_predict_on_frames(tmp_path):
    frames = read_frames(dataset("cocktail_party"))[:40]
    est = GROWL(epochs=2).fit(frames[:30], frames[30:])
    assert est.model_id.startswith("growl-best") and len(est.sha256) == 64
    for f in frames[30:33]:
        for g in est.predict(f):
            assert len(g) >= 2 and set(g) <= set(f.ids)
        p = est.pair_probabilities(f)
        assert p.shape == (len(f), len(f)) and (p == p.T).all()


@pytest.mark.shared_data
def test_cli_train_writes_model_and_manifest(tmp_path):
    frames = read_frames(dataset("cocktail_party"))[:30]
    data = tmp_path / "small.jsonl"
    write_frames(data, frames)
    out = tmp_path / "m.pt"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.grouper",
            "train",
            "--config",
            "best",
            "--data",
            str(data),
            "--out",
            str(out),
            "--epochs",
            "2",
            "--quiet",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    manifest = json.loads(out.with_suffix(".json").read_text())
    assert manifest["sha256"] == checkpoint.sha256_file(out)
    assert manifest["configuration"] == "best" and manifest["epoch_kept"] <= 2
    assert manifest["data"][0]["frames_train"] == 24 and manifest["data"][0]["frames_validation"] == 6
    assert set(manifest["validation"]["per_file"][str(data)]) == {"f1_t23", "f1_t1", "frames"}
    est = make_method("growl", model=str(out))
    est.predict(frames[0])
    assert est.sha256 == manifest["sha256"]


def test_cli_train_rejects_bad_arguments(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "services.grouper", "train", "--data", "no_such_dataset", "--out", str(tmp_path / "m.pt")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "no_such_dataset" in proc.stderr


@pytest.mark.shared_data
def test_search_reads_epoch_budgets_off_one_run_and_uses_training_frames_only():
    from services.grouper.growl.config import PAPER
    from services.grouper.growl.search import contiguous_folds, grid_search

    frames = read_frames(dataset("cocktail_party"))[:36]
    folds = contiguous_folds(frames, 3)
    assert [len(v) for _, v in folds] == [12, 12, 12]
    assert all(not {f.frame for f in t} & {f.frame for f in v} for t, v in folds)
    found = grid_search(PAPER, frames, widths=(2, 4), epochs=(1, 2), folds=2)
    assert set(found.table) == {(2, 1), (2, 2), (4, 1), (4, 2)}
    assert found.table[(found.hidden, found.epochs)] == max(found.table.values())
    # the epoch-1 score equals a separate 1-epoch run (a shorter run is a prefix of a longer one)
    fit, val = contiguous_folds(frames, 2)[0]
    one = train(replace(PAPER, hidden=2), fit, val, seed=0, epochs=1)
    two = train(replace(PAPER, hidden=2), fit, val, seed=0, epochs=2, eval_epochs=(1,))
    assert two.history[0]["f1_t23"] == one.validation["f1_t23"]


@pytest.mark.shared_data
def test_max_steps_caps_the_epochs_of_a_large_training_set():
    frames = read_frames(dataset("coffeebreak"))[:40]
    cfg = replace(BEST_SINGLE, epochs=10, min_steps=0, batch_size=8, select_checkpoint=False)
    capped = train(cfg, frames, frames[-5:], seed=0, max_steps=12)  # 5 batches per epoch -> 3 epochs
    assert len(capped.history) == 3
    assert len(train(cfg, frames[:8], frames[-5:], seed=0, max_steps=12).history) == 10  # 1 batch per epoch: no cap


@pytest.mark.shared_data
def test_weight_ema_is_the_model_that_is_validated_and_returned():
    from services.grouper.growl.inference import build_net

    frames = read_frames(dataset("coffeebreak"))[:24]
    base = replace(BEST_SINGLE, epochs=3, min_steps=0, batch_size=8, select_checkpoint=False)
    torch.manual_seed(0)
    init = build_net(base).state_dict()  # train() seeds torch the same way before building its net

    def moved(result):
        return max(float((v - init[k]).abs().max()) for k, v in result.net.state_dict().items())

    plain = train(base, frames, frames[-6:], seed=0)
    frozen = train(replace(base, ema=1.0 - 1e-9), frames, frames[-6:], seed=0)  # the average barely leaves init
    halfway = train(replace(base, ema=0.5), frames, frames[-6:], seed=0)
    assert moved(plain) > 1e-2
    assert moved(frozen) < 1e-6
    assert moved(halfway) > 1e-2
    assert any(not torch.equal(a, b) for a, b in zip(halfway.net.state_dict().values(), plain.net.state_dict().values()))
    # the validation scores are those of the averaged (here: initial) network, not the trained one
    untrained = train(replace(base, epochs=1, lr=0.0), frames, frames[-6:], seed=0)
    assert frozen.validation == untrained.validation


def test_planned_steps_matches_the_training_budget():
    # best on 100 frames: 7 batches x 40 epochs = 280 < min_steps 1500 -> 215 epochs
    assert planned_steps(BEST, 100) == 215 * 7
    assert planned_steps(BEST, 2000) == 40 * 125
    assert planned_steps(BEST, 2000, max_steps=1500) == 12 * 125


@pytest.mark.shared_data
def test_checkpoint_by_validation_loss_keeps_the_epoch_of_lowest_validation_loss():
    from services.grouper.growl.training import validation_loss

    frames = read_frames(dataset("coffeebreak"))
    fit, val = frames[:40], frames[90:119]
    cfg = replace(BEST_SINGLE, epochs=20, min_steps=0, batch_size=8, select_by="loss")
    result = train(cfg, fit, val, seed=0)
    losses = [row["validation_loss"] for row in result.history]
    assert len(losses) == 20 and len(set(losses)) == 20  # measured after every epoch
    assert result.epoch == 1 + losses.index(min(losses))
    assert abs(validation_loss(result.net, cfg, val) - min(losses)) < 1e-6  # the kept weights are that epoch's
    # the F1 rule keeps another epoch here, so the criterion is really what decides
    by_f1 = train(replace(cfg, select_by="f1"), fit, val, seed=0)
    assert by_f1.epoch != result.epoch


@pytest.mark.shared_data
def test_unknown_checkpoint_criterion_is_named():
    frames = read_frames(dataset("coffeebreak"))[:10]
    with pytest.raises(ValueError, match=r"select_by='auc'"):
        train(replace(BEST_SINGLE, epochs=1, min_steps=0, select_by="auc"), frames[:8], frames[8:], seed=0)


@pytest.mark.shared_data
def test_threshold_window_prefers_a_plateau_to_a_spike():
    from services.grouper.growl.training import smoothed_argmax, validation_scores

    curve = [0.2, 0.9, 0.2, 0.7, 0.75, 0.7, 0.3]
    assert smoothed_argmax(curve, 0) == 1  # the spike
    assert smoothed_argmax(curve, 1) == 4  # the middle of the plateau
    assert smoothed_argmax([0.5, 0.5], 3) == 0  # ties keep the first
    frames = read_frames(dataset("coffeebreak"))[:6]
    with pytest.raises(ValueError, match="threshold_window=-1"):
        validation_scores(None, replace(BEST_SINGLE, threshold_window=-1), frames, (0.5,))
