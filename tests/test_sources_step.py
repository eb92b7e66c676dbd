"""The sources' pure parts: the demo scenario and the dataset replay conversion (no Zenoh)."""

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.messages import camera_frame, people
from common.scene_io import read_frames
from services.sources.demo_camera import DemoScenario, camera_frame_message
from services.sources.replay import dataset_path, people_from_frame
from tests.conftest import dataset


def test_demo_scenario_is_deterministic_and_changes_scenes():
    a = DemoScenario(seed=3, rate_hz=10, hold_s=0.3).frames()
    b = DemoScenario(seed=3, rate_hz=10, hold_s=0.3).frames()
    fa = [next(a) for _ in range(7)]
    fb = [next(b) for _ in range(7)]
    assert [f.scene for f in fa] == [0, 0, 0, 1, 1, 1, 2]
    assert all(np.array_equal(x.depth_mm, y.depth_mm) for x, y in zip(fa, fb))
    assert fa[0].truth.groups != fa[3].truth.groups or fa[0].truth.people != fa[3].truth.people
    f = fa[0]
    assert f.depth_mm.shape == (480, 640) and f.rgb.shape == (480, 640, 3)
    assert set(f.truth.boxes) == {p["id"] for p in f.truth.people}
    assert all(m in f.truth.boxes for g in f.truth.groups for m in g)
    msg = camera_frame.decode(camera_frame.encode(camera_frame_message(f, "r1", 12, 34, DEFAULT_CAMERA)))
    assert msg.seq == 12 and msg.truth.groups == f.truth.groups and msg.source == "demo:scene0"


def test_demo_rejects_bad_rates():
    with pytest.raises(ValueError, match="rate_hz"):
        DemoScenario(rate_hz=0)


@pytest.mark.shared_data
def test_replay_sends_dataset_positions_and_ids_but_not_the_groups():
    frame = read_frames(dataset("cocktail_party"))[0]
    msg = people.decode(people.encode(people_from_frame(frame, "r1", 0, "cocktail_party", stamp_ns=5)))
    assert [p.id for p in msg.people] == frame.ids and msg.frame_id == "cocktail_party" and msg.stamp_ns == 5
    assert msg.to_frame().groups == ()
    assert np.allclose(msg.to_frame().positions(), frame.positions())


@pytest.mark.shared_data
def test_replay_names_unknown_datasets():
    assert dataset_path("salsa_ps").name == "frames.jsonl"
    with pytest.raises(FileNotFoundError, match=r"known: .*salsa_ps"):
        dataset_path("no_such_set")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--hold", "1", "--robot-motion", "turn:20"], "continuous world"),
        (["--world", "continuous", "--hold", "1"], "--world scenes only"),
        (["--robot-motion", "spin:3"], "robot motion 'spin:3'"),
    ],
)
def test_demo_cli_refuses_contradictory_worlds_before_connecting(argv, message):
    import argparse

    from services.sources.cli import demo

    parser = argparse.ArgumentParser()
    demo.add_arguments(parser)
    with pytest.raises(SystemExit, match=message):
        demo.run(parser.parse_args(argv))
