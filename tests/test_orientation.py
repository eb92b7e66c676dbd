"""The orientation network: preprocessing, loss, training smoke step, loading errors, and the bundled
model's accuracy — including the angle convention pinned on the 39 real NICR Kinect crops."""

import json
import math

import numpy as np
import pytest
import torch

from common.cli import dispatch
from services.orientation.dataset import load_crop_folder, make_synthetic_crops, sample_training_crop
from services.orientation.metrics import angular_errors_deg, orientation_scores
from services.orientation.network import BiternionNet, biternion, von_mises_loss
from services.orientation.orientation_model import DEFAULT_MODEL_DIR, MANIFEST_NAME, WEIGHTS_NAME, OrientationModel
from services.orientation.preprocess import CROP_SIZE, crop_depth, crop_grid, net_input
from services.orientation.training import Recipe, train_network
from tests.conftest import shared_fixture

NICR = "nicr_orientation_examples"  # the real Kinect crops in ../shared/fixtures


def test_network_shapes_and_size():
    net = BiternionNet().eval()
    out = net(torch.zeros(3, 2, *CROP_SIZE))
    assert out.shape == (3, 2)
    np.testing.assert_allclose(out.norm(dim=1).detach().numpy(), 1.0, atol=1e-5)
    assert sum(p.numel() for p in net.parameters()) < 300_000


def test_von_mises_loss():
    a = torch.tensor([0.3, -2.0])
    assert float(von_mises_loss(biternion(a), biternion(a))) == pytest.approx(0.0, abs=1e-7)
    worse = [float(von_mises_loss(biternion(a + d), biternion(a))) for d in (0.1, 1.0, math.pi)]
    assert worse[0] < worse[1] < worse[2] == pytest.approx(1 - math.exp(-2), rel=1e-5)


def test_crop_grid_and_net_input():
    us, vs = crop_grid((10, 20, 58, 146), 640, 480)
    assert len(us) == CROP_SIZE[1] and len(vs) == CROP_SIZE[0]
    assert us.min() >= 10 and us.max() < 58 and vs.min() >= 20 and vs.max() < 146
    with pytest.raises(ValueError, match="positive size"):
        crop_grid((10, 10, 10, 20), 640, 480)
    crop, _ = sample_training_crop(np.random.default_rng(5))
    x = net_input(crop)
    assert x.shape == (1, 2, *CROP_SIZE) and x.dtype == np.float32
    # distance-invariant: moving everything 1 m back changes nothing (valid pixels)
    far = np.where(crop > 0, crop + 1000, 0).astype(np.uint16)
    np.testing.assert_allclose(net_input(far), x, atol=1e-5)
    # the mask keeps the person, not the far background
    frame = np.full((200, 100), 6000, np.uint16)
    frame[40:180, 30:70] = 3000
    y = net_input(crop_depth(frame, (0, 0, 100, 200)))[0]
    assert y[1].mean() == pytest.approx(40 * 140 / (100 * 200), abs=0.03)


def test_synthetic_crops_are_deterministic_and_labelled():
    a, la = make_synthetic_crops(6, seed=3, chunk=3)
    b, lb = make_synthetic_crops(6, seed=3, chunk=3)
    assert a.shape == (6, *CROP_SIZE) and a.dtype == np.uint16
    assert np.array_equal(a, b) and np.array_equal(la, lb)
    assert np.all(np.abs(la) <= math.pi + 1e-6)
    assert (a > 0).mean() > 0.3


def test_training_smoke_step():
    x, y = make_synthetic_crops(64, seed=9, chunk=64)
    result = train_network(x, y, x[:16], y[:16], Recipe(epochs=1, batch=32), log=lambda m: None, show_progress=False)
    assert result.best_epoch == 1 and np.isfinite(result.history[0]["train_loss"])


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="manifest"):
        OrientationModel.load(str(tmp_path))
    (tmp_path / MANIFEST_NAME).write_text(json.dumps({"weights": WEIGHTS_NAME}))
    with pytest.raises(FileNotFoundError, match="weights"):
        OrientationModel.load(str(tmp_path))
    (tmp_path / WEIGHTS_NAME).write_bytes(b"garbage")
    with pytest.raises(ValueError, match="state dict"):
        OrientationModel.load(str(tmp_path))
    (tmp_path / MANIFEST_NAME).write_text(json.dumps({"weights": WEIGHTS_NAME, "sha256": "0" * 64}))
    with pytest.raises(ValueError, match="sha256"):
        OrientationModel.load(str(tmp_path))


@pytest.fixture(scope="module")
def bundled():
    return OrientationModel.load()


def test_bundled_model_is_small_and_documented(bundled):
    manifest = json.loads((DEFAULT_MODEL_DIR / MANIFEST_NAME).read_text())
    assert (DEFAULT_MODEL_DIR / WEIGHTS_NAME).stat().st_size < 2_000_000
    assert manifest["sha256"] == bundled.sha256 and bundled.model_id.endswith(bundled.sha256[:12])
    assert {"data", "recipe", "scores", "made_by"} <= set(manifest)


def test_bundled_model_on_fresh_synthetic_crops(bundled):
    crops, labels = make_synthetic_crops(150, seed=4242, mode=bundled.crop_mode)  # training used seeds 0 and 1
    scores = orientation_scores(bundled.predict_crops(crops), labels)
    assert scores["mae_deg"] < 15.0, scores


@pytest.mark.shared_data
def test_angle_convention_on_real_nicr_crops(bundled):
    """0 = facing the camera, +90 deg = facing image-right: the real Kinect crops pin it. With the
    mirrored convention (phi -> -phi) the same network is far off (most labels are near 100 deg)."""
    crops, labels, names = load_crop_folder(shared_fixture(NICR), mode=bundled.crop_mode)
    assert len(names) == 39
    pred = bundled.predict_crops(crops)
    scores = orientation_scores(pred, labels)
    # a convention test, not the accuracy target (docs/RESULTS.md has the figures): right vs mirrored
    assert scores["median_deg"] < 25.0 and scores["mae_deg"] < 35.0, scores
    assert angular_errors_deg(-pred, labels).mean() > 60.0
    assert angular_errors_deg(pred + math.pi, labels).mean() > 100.0  # nor front/back swapped


def test_predict_on_a_frame(bundled):
    from common.camera import DEFAULT_CAMERA, ray_relative_from_world
    from common.synthetic import SceneActor, render

    actors = [SceneActor("a", 3.0, 0.8, 0.0), SceneActor("b", 3.5, -1.0, 2.5)]
    f = render(actors, DEFAULT_CAMERA, np.random.default_rng(2))
    pred = bundled.predict(f.depth_mm, [f.boxes["a"], f.boxes["b"]])
    truth = [ray_relative_from_world(a.theta, math.atan2(a.y, a.x)) for a in actors]
    assert angular_errors_deg(pred, truth).max() < 45
    assert bundled.predict(f.depth_mm, []).shape == (0,)
    with pytest.raises(ValueError, match="uint16"):
        bundled.predict(f.depth_mm.astype(np.float32), [f.boxes["a"]])


@pytest.mark.shared_data
def test_evaluate_cli_prints_scores(capsys):
    from services.orientation.__main__ import COMMANDS

    assert dispatch("orientation", COMMANDS, None, ["evaluate", "--crops", str(shared_fixture(NICR)), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"mae_deg", "median_deg", "flips", "n"} and out["n"] == 39
    assert dispatch("orientation", COMMANDS, None, ["evaluate", "--crops", str(shared_fixture(NICR) / "json"), "--json"]) == 2


def test_cv2_runtime_matches_torch(bundled):
    """The committed ONNX export, run by cv2.dnn without torch, gives the same angles."""
    cv2_est = OrientationModel.load(runtime="cv2")
    crops, _ = make_synthetic_crops(8, seed=77, mode=bundled.crop_mode)
    np.testing.assert_allclose(cv2_est.predict_crops(crops), bundled.predict_crops(crops), atol=1e-3)
    with pytest.raises(ValueError, match="runtime"):
        OrientationModel.load(runtime="tpu")


def test_orientation_service_flags_choose_the_runtime(monkeypatch):
    import argparse

    from services.orientation.cli import serve
    from services.orientation.orientation_model import RUNTIMES

    assert serve.RUNTIMES == RUNTIMES
    parser = argparse.ArgumentParser()
    serve.add_arguments(parser)
    assert parser.parse_args([]).runtime == "torch"
    assert parser.parse_args(["--runtime", "cv2"]).runtime == "cv2"
    monkeypatch.setenv("GROWL_ORIENTATION_RUNTIME", "cv2")
    parser = argparse.ArgumentParser()
    serve.add_arguments(parser)
    assert parser.parse_args([]).runtime == "cv2"
    with pytest.raises(SystemExit):
        parser.parse_args(["--runtime", "tensorrt"])


def test_reference_depth_of_an_all_hole_crop_is_zero_and_silent():
    import warnings

    from services.orientation.preprocess import reference_depth

    z = np.zeros((3, 20, 10))
    z[1] = 2.0
    z[2, :2] = 3.0  # core empty, a little valid depth elsewhere: falls back to the whole crop
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref = reference_depth(z)
    np.testing.assert_allclose(ref, [0.0, 2.0, 3.0])
