"""Synthetic F-formation scenes: valid frames, groups that face their o-space, deterministic by seed."""

import math

import numpy as np
import pytest

from common.cli import dispatch
from common.scene_io import read_frames
from services.grouper.__main__ import COMMANDS
from services.grouper.synthetic_formations import FormationSampler


def test_frames_are_valid_and_deterministic_in_the_seed():
    a = FormationSampler().frames(60, seed=3)
    assert a == FormationSampler().frames(60, seed=3)
    assert a != FormationSampler().frames(60, seed=4)
    sizes = set(FormationSampler().group_sizes)
    for f in a:
        ids = f.ids
        assert len(ids) == len(set(ids))
        members = [pid for g in f.groups for pid in g]
        assert len(members) == len(set(members)) and set(members) <= set(ids)
        assert all(len(g) in sizes for g in f.groups)
        assert all(-math.pi <= p.theta <= math.pi for p in f.people)
    # people alone are drawn too, and most people stand in a group
    alone = sum(len(f) for f in a) - sum(len(g) for f in a for g in f.groups)
    assert 0 < alone < 0.5 * sum(len(f) for f in a)


def test_group_members_face_into_their_group_and_onlookers_stand_outside():
    sampler = FormationSampler(heading_noise_deg=(0.0, 0.0), snap=0.0)
    worst, gap_to_group = 0.0, []
    for f in sampler.frames(100, seed=0):
        pos, theta = f.positions(), f.orientations()
        index = {pid: i for i, pid in enumerate(f.ids)}
        grouped = set()
        for g in f.groups:
            idx = [index[p] for p in g]
            grouped |= set(idx)
            centroid = pos[idx].mean(axis=0)
            for i in idx:
                to_centroid = math.atan2(*(centroid - pos[i])[::-1])
                worst = max(worst, abs(math.remainder(to_centroid - theta[i], 2 * math.pi)))
        for i in set(range(len(f))) - grouped:
            gap_to_group.append(min((np.hypot(*(pos[i] - pos[j])) for j in grouped), default=np.inf))
    assert worst < math.radians(80)  # noiseless members look into the group (arc ends look across it)
    assert np.median(gap_to_group) > 0.6


def test_snapped_scenes_have_coarse_headings():
    for f in FormationSampler(snap=1.0).frames(20, seed=1):
        steps = f.orientations() / (math.pi / 4)
        assert np.allclose(steps, np.round(steps), atol=1e-9)


@pytest.mark.parametrize(("field", "value"), [("groups", (3, 1)), ("density", (0.0, 0.3)), ("group_sizes", (1, 2))])
def test_bad_ranges_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        FormationSampler(**{field: value})


def test_synthesize_command_writes_a_readable_frames_file(tmp_path, capsys):
    out = tmp_path / "synthetic.jsonl"
    assert (
        dispatch(
            "python -m services.grouper",
            COMMANDS,
            default="serve",
            argv=["synthesize", "--frames", "15", "--seed", "2", "--out", str(out)],
        )
        == 0
    )
    assert "wrote 15 synthetic frames" in capsys.readouterr().out
    frames = read_frames(out)
    assert frames == FormationSampler().frames(15, seed=2)
    assert (
        dispatch("python -m services.grouper", COMMANDS, default="serve", argv=["synthesize", "--frames", "0", "--out", str(out)])
        == 2
    )
    assert "--frames must be at least 1" in capsys.readouterr().err
