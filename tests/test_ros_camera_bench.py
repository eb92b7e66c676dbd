"""benchmarks/bench_ros_camera.py on a few frames: every variant measured, stages that add up, the
section rendered from the data alone (figures are not asserted: tests never assert timings)."""

from __future__ import annotations

from benchmarks.bench_ros_camera import VARIANTS, ros_camera_data, ros_camera_section


def test_every_variant_is_measured_and_the_section_shows_it() -> None:
    data = ros_camera_data(frames=3)
    assert data["resolution"] == "640x480" and len(data["rows"]) == len(VARIANTS)
    assert [(r["depth"], r["colour"]) for r in data["rows"]] == [
        ("16UC1", "bgr8 Image"),
        ("32FC1", "bgr8 Image"),
        ("16UC1", "JPEG CompressedImage"),
        ("32FC1", "JPEG CompressedImage"),
        ("16UC1", "none"),
    ]
    for r in data["rows"]:
        assert abs(r["added_ms"] - (r["decode_ms"] + r["pair_ms"] + r["convert_ms"])) < 0.02
        assert r["cdr_kb"] > 590  # 640x480 16-bit depth alone is 600 KiB
    text = ros_camera_section(data)
    assert text.startswith("## ROS 2 camera input (per frame)")
    assert text.count("\n| 16UC1 |") + text.count("\n| 32FC1 |") == len(VARIANTS)
    assert "python -m benchmarks.bench_ros_camera --frames 3" in text
