"""The shipped default GROWL model: loads by default, matches its manifest, predicts sensibly."""

import json

import numpy as np
import pytest

from common.scene_io import read_frames
from services.grouper.growl import checkpoint
from services.grouper.growl.config import BEST, GrowlConfig
from services.grouper.methods import make_method
from tests.conftest import dataset


def test_bundled_model_matches_its_manifest():
    manifest = json.loads(checkpoint.DEFAULT_MANIFEST.read_text())
    assert checkpoint.DEFAULT_MODEL.stat().st_size < 1_000_000
    assert manifest["sha256"] == checkpoint.sha256_file(checkpoint.DEFAULT_MODEL)
    assert manifest["configuration"] == "best" and GrowlConfig.from_dict(manifest["config"]) == BEST
    assert [m["seed"] for m in manifest["members"]] == list(range(BEST.members))
    names = {d["name"] for d in manifest["data"]}
    assert names == {"salsa_ps", "salsa_cpp", "cocktail_party", "coffeebreak"}
    for key in ("git_commit", "command", "protocol", "validation", "threshold", "config"):
        assert key in manifest


@pytest.mark.shared_data
def test_make_method_growl_loads_the_bundled_model():
    est = make_method("growl")
    frame = read_frames(dataset("salsa_ps"))[0]
    groups = est.predict(frame)
    manifest = json.loads(checkpoint.DEFAULT_MANIFEST.read_text())
    assert est.sha256 == manifest["sha256"] and est.model_id == manifest["model_id"]
    assert all(len(g) >= 2 for g in groups)
    p = est.pair_probabilities(frame)
    assert p.shape == (18, 18) and np.allclose(p, p.T) and (np.diag(p) == 0).all()


@pytest.mark.shared_data
def test_growl_handles_tiny_frames_and_bad_model_files(tmp_path):
    est = make_method("growl")
    frame = read_frames(dataset("cocktail_party"))[0]
    one = type(frame)(frame="x", people=frame.people[:1])
    assert est.predict(one) == () and est.pair_probabilities(one).shape == (1, 1)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match=r"bad\.pt"):
        make_method("growl", model=str(bad)).predict(frame)
    with pytest.raises(ValueError, match="no bundled model"):
        make_method("growl-paper").predict(frame)
