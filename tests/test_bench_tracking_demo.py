"""The tracking benchmark's glue: truth moved into the payload's frame, frames scored, section rendered."""

import math

import numpy as np
import pytest

from benchmarks.bench_tracking_demo import _truth_in, tracked_frame, tracking_section
from common.messages.camera_frame import FrameTruth, OdomPose
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import People, PersonEntry
from services.sources.demo_camera import DemoFrame


def _demo(odom=None):
    truth = FrameTruth(
        boxes={"a0": (0, 0, 1, 1), "a1": (1, 1, 2, 2)},
        groups=(("a0", "a1"),),
        people=({"id": "a0", "x": 2.0, "y": 0.0, "theta": 0.0}, {"id": "a1", "x": 2.0, "y": 1.0, "theta": 0.0}),
    )
    empty = np.zeros((1, 1), np.uint16)
    return DemoFrame(0, np.zeros((1, 1, 3), np.uint8), empty, truth, odom, "demo:world", ("f0.1",))


def test_truth_is_moved_into_odom_with_the_frames_pose():
    demo = _demo(OdomPose(1.0, 2.0, math.pi / 2))
    assert _truth_in("robot", demo)["a0"] == (2.0, 0.0)
    x, y = _truth_in("odom", demo)["a0"]  # 2 m ahead of a robot at (1, 2) facing +y
    assert (x, y) == pytest.approx((1.0, 4.0))
    with pytest.raises(ValueError, match="neither 'robot'"):
        _truth_in("salsa_ps", demo)


def test_a_tracked_frame_carries_the_published_groups_and_the_truth_keys():
    people = People("r", 0, 0, (PersonEntry("t1", 2.0, 0.1, 0.0), PersonEntry("t2", 2.0, 0.9, 0.0)))
    groups = Groups(
        robot="r",
        seq=0,
        stamp_ns=0,
        people=people.people,
        groups=(GroupEntry("g7", ("t1", "t2"), 0.9, (2.0, 0.5)),),
        model=GroupModel("growl", "m", "0" * 64),
        latency_ms=1.0,
    )
    f = tracked_frame(_demo(), 0.5, people, groups)
    assert f.truth_group_keys == ["f0.1"] and f.groups == {"g7": ("t1", "t2")} and f.people["t2"] == (2.0, 0.9)


def _row(variant, motion="none", **over):
    row = {
        "seed": 0, "motion": motion, "variant": variant, "idf1": 0.9, "id_switches": 1, "mota": 0.8,
        "kept_id_fraction": 0.9, "kept_id_ceiling": 0.95, "actors": 5, "actor_frames": 100, "partition_changes_per_min": 20.0,
        "truth_partition_changes_per_min": 18.0, "true_groups": 3, "true_groups_matched": 3,
        "median_group_id_switches": 0, "max_group_id_switches": 1, "groups_formed": 2, "formed_never_published": 0,
        "median_formation_delay_s": 1.2, "formation_delays_s": [1.0, 1.4], "false_group_births_per_min": 0.5,
        "published_group_ids": 4, "f1_two_thirds": 0.91, "f1_one": 0.8, "chain_ms_median": 50.0,
    }  # fmt: skip
    row.update(over)
    return row


def test_the_section_states_each_target_with_its_figure():
    data = {
        "seconds": 60.0,
        "rate": 10.0,
        "settings": {"person_tracking": {"min_hits": 3}, "group_tracking": {"confirm_s": 1.0}, "temporal_time_constant_s": 2.0},
        "results": [_row("per-frame"), _row("tracking"), _row("tracking", motion="turn:20", idf1=0.7)],
        "speed": {
            "rows": [
                {
                    "people": 18,
                    "person_tracker_ms": 0.5,
                    "group_tracker_ms": 0.1,
                    "both_ms": 0.6,
                    "both_cpu_ms": 0.6,
                    "growl_ms": 0.8,
                },
                {"people": 200, "person_tracker_ms": 9, "group_tracker_ms": 2, "both_ms": 11.0, "both_cpu_ms": 11, "growl_ms": 5},
            ],
            "frames": 300,
            "warmup": 20,
            "growl_frames": 40,
            "growl_model": "m",
        },
    }
    text = tracking_section(data)
    assert "partition changes <= 1.5x the truth's — met (20.0 against 18.0 per minute, 1.11x)" in text
    assert "robot turn:20 (deg/s): person IDF1 >= 0.8 — **not met** (0.700)" in text
    assert (
        "<= 10 ms at 200 — wall time **not met** (0.600 and 11.000 ms), thread CPU time **not met** (0.600 and 11.000 ms)" in text
    )
    assert text.count("\n| 0 | ") == 3 and "python -m benchmarks.make_results --section tracking" in text
