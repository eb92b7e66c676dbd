"""The grouper-step benchmark's parts: its copy of the old two-call step publishes what GrouperStep
publishes, and its section is rendered from the result dict alone."""

import numpy as np

from benchmarks.bench_grouper_step import grouper_step_section, payloads, same_groups, two_call_step
from services.grouper.estimator import GroupEstimator
from services.grouper.group_tracking import GroupTrackerParams
from services.grouper.step_payload import GrouperStep


class Halves(GroupEstimator):
    """Test double: people left of x = 5 form one group; pair probability falls with distance."""

    name = "halves"

    def predict(self, frame):
        return (tuple(p.id for p in frame.people if p.x < 5.0),)

    def pair_probabilities(self, frame):
        xy = frame.positions()
        return np.exp(-np.linalg.norm(xy[:, None] - xy[None], axis=-1))


def test_the_old_two_call_step_publishes_what_the_step_publishes():
    step = GrouperStep("halves", Halves(), clock=lambda: 7, tracking=GroupTrackerParams(confirm_s=0.0))
    for msg in payloads(6, 3, np.random.default_rng(0)):
        step.robots.clear()  # the payloads share one stamp: each from a fresh tracking state
        old, new = two_call_step(step, msg, 1), step(msg, 1)
        assert old.groups and same_groups(old, new) and old.pair_ids == new.pair_ids
        assert np.array_equal(old.pair_probabilities, new.pair_probabilities)
        assert old.trace == new.trace


def test_section_renders_from_the_data_only():
    data = {
        "command": "python -m benchmarks.bench_grouper_step",
        "model_id": "m1",
        "sha256": "",
        "torch_threads": 1,
        "repeats": 5,
        "scenes_per_size": 2,
        "seed": 3,
        "seconds": 4.0,
        "machine": {"cpus": 2, "processor": "x", "python": "3.11", "torch": "2"},
        "rows": [
            {"people": 6, "before_ms": 2.0, "after_ms": 1.0, "speedup": 2.0, "timings_per_variant": 10, "same_output": True}
        ],
    }
    text = grouper_step_section(data)
    assert "| 6 | 2.00 | 1.00 | 2.00x |" in text and "`m1`" in text
    assert "python -m benchmarks.bench_grouper_step" in text and "median over 5 repeats" in text
