"""Domain randomisation of the orientation training crops: clothing on the mannequins, the extra
sensor effects, the ``randomised`` crop style, and weight averaging (EMA) in training."""

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from common.camera import DEFAULT_CAMERA
from common.synthetic import SceneActor, render
from common.synthetic.body import person_ellipsoids
from common.synthetic.sensor import apply_depth_sensor
from services.orientation.dataset import make_synthetic_crops
from services.orientation.network import BiternionNet
from services.orientation.preprocess import CROP_SIZE
from services.orientation.training import Recipe, _ema_update, train_network


def _visible_px(actor: SceneActor) -> int:
    f = render([actor], DEFAULT_CAMERA, np.random.default_rng(0), noise=False)
    return f.visible_px[actor.id]


def test_default_clothing_is_the_plain_mannequin():
    a = SceneActor("p", 3.0, 0.2, 0.7, stride=0.3, arm_swing=-0.2)
    plain = person_ellipsoids(a)
    same = person_ellipsoids(replace(a, coat=0.0, bulk=1.0))
    np.testing.assert_array_equal(plain.radii, same.radii)
    np.testing.assert_array_equal(plain.centres, same.centres)


def test_coat_and_bulk_make_the_silhouette_fuller():
    a = SceneActor("p", 3.0, 0.0, 0.0)
    base = _visible_px(a)
    assert _visible_px(replace(a, coat=1.0)) > 1.05 * base
    assert _visible_px(replace(a, bulk=1.4)) > 1.05 * base
    assert len(person_ellipsoids(replace(a, coat=0.5)).radii) == len(person_ellipsoids(a).radii) + 2


def _step_scene() -> tuple[np.ndarray, np.ndarray]:
    """A slab at 2 m (left half) in front of a wall at 4 m, and an incidence map: frontal
    everywhere but grazing on the right quarter."""
    z = np.full((60, 80), 4.0)
    z[:, :40] = 2.0
    shade = np.ones_like(z)
    shade[:, 60:] = 0.1
    return z, shade


def test_sensor_options_default_off_and_noise_scale():
    z, _ = _step_scene()
    a = apply_depth_sensor(z, np.random.default_rng(1))
    b = apply_depth_sensor(z, np.random.default_rng(1), noise_scale=1.0, grazing_drop=0.0, mixed_edges=0.0)
    np.testing.assert_array_equal(a, b)
    quiet = apply_depth_sensor(z, np.random.default_rng(1), noise_scale=0.05, salt=0.0, edge_drop=0.0, blobs=(0, 0))
    loud = apply_depth_sensor(z, np.random.default_rng(1), noise_scale=1.5, salt=0.0, edge_drop=0.0, blobs=(0, 0))
    assert quiet[:, 45:].std() < 0.2 * loud[:, 45:].std()


def test_grazing_dropouts_hit_grazing_surfaces():
    z, shade = _step_scene()
    d = apply_depth_sensor(z, np.random.default_rng(2), salt=0.0, edge_drop=0.0, blobs=(0, 0), shade=shade, grazing_drop=1.0)
    assert (d[:, 60:] == 0).mean() > 0.6  # (1 - 0.1)^2 = 0.81
    assert (d[:, 42:58] == 0).mean() == 0.0  # frontal: no loss
    with_no_shade = apply_depth_sensor(z, np.random.default_rng(2), salt=0.0, edge_drop=0.0, blobs=(0, 0), grazing_drop=1.0)
    assert (with_no_shade == 0).mean() == 0.0


def test_mixed_pixels_lie_between_foreground_and_background():
    z, _ = _step_scene()
    d = apply_depth_sensor(
        z, np.random.default_rng(3), salt=0.0, edge_drop=0.0, blobs=(0, 0), noise_scale=0.01, mixed_edges=1.0
    ).astype(float)
    edge = d[:, 39:41]
    assert ((edge > 2100) & (edge < 3900)).mean() > 0.5
    assert np.all((d[:, :38] > 1990) & (d[:, :38] < 2010))  # away from the edge: untouched


def test_randomised_crops_are_deterministic_and_differ_from_plain():
    a, la = make_synthetic_crops(8, seed=3, chunk=4, mode="aspect", style="randomised")
    b, lb = make_synthetic_crops(8, seed=3, chunk=4, mode="aspect", style="randomised")
    p, _lp = make_synthetic_crops(8, seed=3, chunk=4, mode="aspect", style="plain")
    assert a.shape == (8, *CROP_SIZE) and a.dtype == np.uint16
    assert np.array_equal(a, b) and np.array_equal(la, lb)
    assert not np.array_equal(a, p)
    assert np.all(np.abs(la) <= math.pi + 1e-6) and (a > 0).mean() > 0.3
    with pytest.raises(ValueError, match="style"):
        make_synthetic_crops(2, seed=3, style="cartoon")


def test_ema_update_averages_weights_and_statistics():
    a, b = BiternionNet(), BiternionNet()
    before = {k: v.clone() for k, v in a.state_dict().items()}
    with torch.no_grad():
        b.features[1].running_mean.fill_(1.0)
        b.features[1].num_batches_tracked.fill_(7)
    _ema_update(a, b, 0.75)
    after = a.state_dict()
    for k, v in b.state_dict().items():
        if v.is_floating_point():
            torch.testing.assert_close(after[k], 0.75 * before[k] + 0.25 * v)
    assert int(after["features.1.num_batches_tracked"]) == 7
    torch.testing.assert_close(after["features.1.running_mean"], torch.full((16,), 0.25))


def test_training_with_ema_runs():
    x, y = make_synthetic_crops(64, seed=9, chunk=64)
    result = train_network(x, y, x[:16], y[:16], Recipe(epochs=2, batch=32, ema=0.9), log=lambda m: None, show_progress=False)
    assert len(result.history) == 2 and result.best_epoch in (1, 2)
    assert all(np.isfinite(h["train_loss"]) and h["val_mae_deg"] is not None for h in result.history)


@pytest.mark.shared_data  # the ensemble reports on the real NICR crops (--nicr default)
def test_ensemble_cli_joins_members(tmp_path, capsys):
    """Two tiny members -> one ensemble whose angle is the circular mean of theirs, in torch and,
    from its ONNX export, in cv2.dnn; bad member folders are named."""
    from common.cli import dispatch
    from services.orientation.__main__ import COMMANDS
    from services.orientation.orientation_model import OrientationModel

    folders = []
    for seed in (0, 1):
        out = tmp_path / f"m{seed}"
        argv = [
            "train",
            "--train",
            "48",
            "--val",
            "16",
            "--epochs",
            "1",
            "--batch",
            "16",
            "--seed",
            str(seed),
            "--workers",
            "1",
            "--threads",
            "1",
            "--style",
            "randomised",
            "--ema",
            "0.9",
            "--quiet",
            "--out",
            str(out),
        ]
        assert dispatch("orientation", COMMANDS, None, argv) == 0
        folders.append(str(out))
    ens_dir = tmp_path / "ens"
    argv = ["ensemble", "--members", *folders, "--out", str(ens_dir), "--plain-val", "8", "--workers", "1", "--threads", "1"]
    assert dispatch("orientation", COMMANDS, None, argv) == 0
    capsys.readouterr()
    ens = OrientationModel.load(str(ens_dir))
    assert ens.manifest["recipe"]["members"] == 2 and len(ens.manifest["members"]) == 2
    assert {"synthetic_val", "synthetic_val_plain", "nicr_real"} <= set(ens.manifest["scores"])
    members = [OrientationModel.load(f) for f in folders]
    crops, _ = make_synthetic_crops(5, seed=77, mode=ens.crop_mode)
    mean = sum(
        np.stack([np.cos(m.predict_crops(crops, flip_tta=False)), np.sin(m.predict_crops(crops, flip_tta=False))])
        for m in members
    )
    expected = np.arctan2(mean[1], mean[0])
    got = ens.predict_crops(crops, flip_tta=False)
    np.testing.assert_allclose(np.cos(got - expected), 1.0, atol=1e-3)  # fp16 weights in both
    if ens.manifest.get("onnx"):
        fast = OrientationModel.load(str(ens_dir), runtime="cv2")
        np.testing.assert_allclose(np.cos(fast.predict_crops(crops, flip_tta=False) - got), 1.0, atol=1e-4)
    assert dispatch("orientation", COMMANDS, None, ["ensemble", "--members", folders[0], "--out", str(tmp_path / "x")]) == 2
    assert (
        dispatch("orientation", COMMANDS, None, ["ensemble", "--members", folders[0], str(ens_dir), "--out", str(tmp_path / "x")])
        == 2
    )
    assert (
        dispatch(
            "orientation", COMMANDS, None, ["ensemble", "--members", folders[0], str(tmp_path), "--out", str(tmp_path / "x")]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "at least two" in err and "ensemble already" in err and "no manifest.json" in err
