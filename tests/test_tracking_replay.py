"""The tracking benchmark's replay of stored perception gives exactly the frames a full run gives."""

from __future__ import annotations

import pytest

pytest.importorskip("motmetrics")


def canonical(frames) -> list[tuple]:
    """Frames with track and group ids renamed in order of first appearance (the id counters are the
    process's, so two runs in one process hand out different ids to the same tracks)."""
    names: dict[str, str] = {}

    def name(kind: str, key: str) -> str:
        return names.setdefault(kind + key, f"{kind}{len(names)}")

    out = []
    for f in frames:
        people = sorted((name("p", k), xy) for k, xy in f.people.items())
        groups = sorted((name("g", k), tuple(sorted(name("p", m) for m in ms))) for k, ms in f.groups.items())
        out.append((f.t_s, sorted(f.truth.items()), people, groups))
    return out


def test_a_replay_of_stored_perception_equals_the_full_run(tmp_path):
    from benchmarks import bench_tracking_demo as demo_bench
    from benchmarks import tracking_replay

    models = demo_bench.load_models()
    seconds, rate = 3.0, 10.0
    full = demo_bench.run_world(3, "turn:20", seconds, rate, models)["tracking"].frames
    tracking_replay.record(3, "turn:20", seconds, rate, models, tmp_path)
    frames = tracking_replay.load(3, "turn:20", seconds, rate, tmp_path)
    again = tracking_replay.replay(frames, models["person_tracking"], models["options"]["tracking"], models).frames
    assert len(again) == len(full) == 30
    assert any(f.people for f in full) and any(f.truth for f in full)
    assert canonical(again) == canonical(full)
    # and other parameters change what the replay gives (the parameters reach the trackers)
    no_publish = tracking_replay.params_with(["person.min_hits=30"], models["person_tracking"], models["options"]["tracking"])
    assert not any(f.people for f in tracking_replay.replay(frames, *no_publish, models).frames)
