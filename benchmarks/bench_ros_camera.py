"""What the ROS 2 camera input costs per frame at 640x480: CDR decode + pairing + conversion + camera frame encode.

    python -m benchmarks.bench_ros_camera [--frames 100] [--save]

One rendered 640x480 demo frame (synthetic RGB-D: realistic depth and colour, so JPEG costs what it
costs on a camera image) is serialised to CDR as a ROS 2 driver would publish it, in each variant:
depth ``16UC1`` (mm) or ``32FC1`` (m), colour raw ``bgr8`` or a JPEG ``CompressedImage`` (and depth
only). Each frame gets its own stamp, so the pairer works as on a live stream. Per variant:

* **total**: ``RosCameraStep.feed`` of the colour and the depth sample, i.e. everything the
  ros-camera process does per frame from the bytes it receives to the payload it publishes;
* the stages, timed one by one on the same bytes: **decode** (CDR -> messages, both samples),
  **pair** (``RgbdPairer``), **convert** (``frame_from_ros``: depth to mm, colour to RGB, checks),
  **encode** (``camera_frame.encode``, JPEG colour + raw depth);
* **added** = decode + pair + convert: what the ROS input adds over a source that already holds the
  arrays, since every source pays for the camera frame encode (the demo camera too).

Medians over ``--frames`` frames after a warm-up, one process, one thread. ``--save`` writes
``benchmarks/results/ros-camera.json`` (the ``ros-camera`` section of docs/RESULTS.md), which
``ros_camera_data()`` measures and ``ros_camera_section(data)`` renders.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from benchmarks.results_common import machine
from common.camera import DEFAULT_CAMERA
from common.messages import camera_frame
from common.ros.images import array_to_image, camera_info, jpeg_to_compressed
from common.ros.types import serialize
from services.sources.ros_camera_step import IMAGE_TYPE, RosCameraStep, RosCameraTopics
from services.sources.ros_rgbd import COMPRESSED_TYPE, frame_from_ros

RESULT_FILE = Path(__file__).resolve().parent / "results" / "ros-camera.json"
COMMAND = "python -m benchmarks.bench_ros_camera"
FRAMES = 100
WARMUP = 10
TARGET_MS = 5.0  # issue 16: the ROS 2 camera input adds at most 5 ms per frame at 640x480
PERIOD_NS = 33_333_333
VARIANTS: tuple[tuple[str, str | None], ...] = (
    ("16UC1", "bgr8"),
    ("32FC1", "bgr8"),
    ("16UC1", "compressed"),
    ("32FC1", "compressed"),
    ("16UC1", None),
)
STAGES = ("decode", "pair", "convert", "encode")


def demo_frame() -> tuple[np.ndarray, np.ndarray]:
    """(depth mm (480, 640) uint16, rgb (480, 640, 3) uint8) of one rendered demo frame."""
    from services.sources.demo_camera import DemoScenario

    frame = next(DemoScenario(seed=0).frames())
    return frame.depth_mm, frame.rgb


def topics_of(colour: str | None) -> RosCameraTopics:
    colour_type = COMPRESSED_TYPE if colour == "compressed" else IMAGE_TYPE
    return RosCameraTopics(
        depth="camera/depth", info="camera/info", colour=None if colour is None else "camera/colour", colour_type=colour_type
    )


def cdr_samples(
    depth_kind: str, colour: str | None, depth_mm: np.ndarray, rgb: np.ndarray, n: int
) -> list[list[tuple[str, bytes]]]:
    """Per frame, the (key, CDR bytes) samples a bridge delivers (colour first, then depth), stamps one
    period apart. A compressed colour is the same JPEG file every frame (its encode is the driver's)."""
    topics = topics_of(colour)
    depth = depth_mm if depth_kind == "16UC1" else (depth_mm.astype(np.float32) / 1000.0)
    bgr = np.ascontiguousarray(rgb[:, :, ::-1])
    ok, jpeg = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 85])
    if not ok:
        raise RuntimeError("bench_ros_camera: could not JPEG-encode the benchmark frame")
    t0 = time.time_ns() - n * PERIOD_NS
    frames = []
    for k in range(n):
        stamp = t0 + k * PERIOD_NS
        samples = []
        if colour == "bgr8":
            samples.append((str(topics.colour), serialize(array_to_image(bgr, "bgr8", stamp, "cam"))))
        elif colour == "compressed":
            samples.append((str(topics.colour), serialize(jpeg_to_compressed(jpeg.tobytes(), stamp, "cam"))))
        samples.append((topics.depth, serialize(array_to_image(depth, depth_kind, stamp, "cam"))))
        frames.append(samples)
    return frames


def new_step(colour: str | None) -> RosCameraStep:
    step = RosCameraStep(topics_of(colour), robot="bench", height_m=DEFAULT_CAMERA.height_m, pitch_rad=DEFAULT_CAMERA.pitch_rad)
    fed = step.feed("camera/info", serialize(camera_info(DEFAULT_CAMERA.to_dict(), 0, "cam")))
    if fed.errors:
        raise RuntimeError(f"bench_ros_camera: camera info refused: {fed.errors[0]}")
    return step


def time_variant(depth_kind: str, colour: str | None, depth_mm: np.ndarray, rgb: np.ndarray, frames: int) -> dict[str, Any]:
    """Medians (ms) of the whole step and of each stage over ``frames`` frames after ``WARMUP``."""
    samples = cdr_samples(depth_kind, colour, depth_mm, rgb, WARMUP + frames)
    # two steps fed the same frames, interleaved so that both see the machine in the same state: one
    # whole (as the process runs it), one stage by stage
    whole, staged = new_step(colour), new_step(colour)
    total: list[float] = []
    stages: dict[str, list[float]] = {s: [] for s in STAGES}
    for k, frame in enumerate(samples):
        t0 = time.perf_counter()
        payloads = [p for key, data in frame for p in whole.feed(key, data).payloads]
        dt = (time.perf_counter() - t0) * 1e3
        if len(payloads) != 1:
            raise AssertionError(f"{depth_kind}/{colour}: frame {k} gave {len(payloads)} payloads (counters {whole.counters})")
        t0 = time.perf_counter()
        msgs = [(key, staged.decode(key, data)) for key, data in frame]
        t1 = time.perf_counter()
        sets = [s for key, msg in msgs for s in staged.push(key, msg)]
        t2 = time.perf_counter()
        if len(sets) != 1:
            raise AssertionError(f"{depth_kind}/{colour}: frame {k} paired {len(sets)} sets")
        cf = frame_from_ros(sets[0], robot="bench", seq=k, height_m=1.2, pitch_rad=0.1, source="ros")
        t3 = time.perf_counter()
        camera_frame.encode(cf, rgb_format="jpeg")
        t4 = time.perf_counter()
        if k >= WARMUP:
            total.append(dt)
            for name, (a, b) in zip(STAGES, ((t0, t1), (t1, t2), (t2, t3), (t3, t4)), strict=True):
                stages[name].append((b - a) * 1e3)
    if not np.array_equal(camera_frame.decode(payloads[0][1]).depth_mm, depth_mm):
        raise AssertionError(f"{depth_kind}/{colour}: the published depth differs from the one sent")
    med = {name: statistics.median(values) for name, values in stages.items()}
    return {
        "depth": depth_kind,
        "colour": {"bgr8": "bgr8 Image", "compressed": "JPEG CompressedImage", None: "none"}[colour],
        "cdr_kb": round(sum(len(d) for _, d in samples[0]) / 1024, 1),
        "total_ms": round(statistics.median(total), 2),
        "total_p95_ms": round(float(np.percentile(total, 95)), 2),
        **{f"{name}_ms": round(value, 3) for name, value in med.items()},
        "added_ms": round(med["decode"] + med["pair"] + med["convert"], 2),
    }


def ros_camera_data(frames: int = FRAMES) -> dict[str, Any]:
    """Measure every variant; the dict the ``ros-camera`` section renders."""
    if frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    cv2.setNumThreads(1)
    t_start = time.perf_counter()
    depth_mm, rgb = demo_frame()
    rows = [time_variant(d, c, depth_mm, rgb, frames) for d, c in VARIANTS]
    return {
        "command": COMMAND if frames == FRAMES else f"{COMMAND} --frames {frames}",
        "resolution": f"{depth_mm.shape[1]}x{depth_mm.shape[0]}",
        "frames": frames,
        "warmup": WARMUP,
        "target_ms": TARGET_MS,
        "rows": rows,
        "machine": machine(opencv=cv2.__version__, numpy=np.__version__),
        "seconds": round(time.perf_counter() - t_start, 1),
    }


def ros_camera_section(data: dict[str, Any]) -> str:
    """The ``ros-camera`` section of docs/RESULTS.md, from :func:`ros_camera_data`'s dict only."""
    worst = max(r["added_ms"] for r in data["rows"])
    lines = [
        "## ROS 2 camera input (per frame)",
        "",
        f"What `python -m services.sources ros-camera` does per {data['resolution']} frame, from the CDR bytes of the",
        "bridged topics to the `growl.camera_frame` payload it publishes (one process, one thread, a rendered demo",
        f"frame serialised as a ROS 2 driver would publish it; medians over {data['frames']} frames). *Added* is CDR",
        "decode + pairing + conversion: what the ROS input costs beyond the camera frame encode (JPEG colour) that",
        f"every source pays. Target: at most {data['target_ms']:g} ms added; worst variant here {worst:.2f} ms.",
        "",
        "| depth | colour | CDR in (KiB) | decode | pair | convert | added | encode | total (p95) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    lines += [
        f"| {r['depth']} | {r['colour']} | {r['cdr_kb']:.0f} | {r['decode_ms']:.2f} | {r['pair_ms']:.3f} | "
        f"{r['convert_ms']:.2f} | **{r['added_ms']:.2f}** | {r['encode_ms']:.2f} | "
        f"{r['total_ms']:.2f} ({r['total_p95_ms']:.2f}) |"
        for r in data["rows"]
    ]
    m = data["machine"]
    lines += [
        "",
        "Times in ms. The latency the ROS input adds end to end, through Zenoh and a ros-camera process, is in",
        "the pipeline benchmark (`python -m benchmarks.bench_pipeline --ros-camera`).",
        "",
        f"Machine: {m['cpus']} CPUs ({m['processor']}), Python {m['python']}, OpenCV {m['opencv']}, numpy {m['numpy']}; "
        f"{data['seconds']:.0f} s.",
        "",
        f"    {data['command']}",
        "",
    ]
    return "\n".join(lines)


def print_report(data: dict[str, Any]) -> None:
    print(f"ros-camera per frame at {data['resolution']}, medians over {data['frames']} frames (ms):")
    heads = ("decode", "pair", "convert", "added", "encode", "total", "p95")
    print(f"  {'depth':6s} {'colour':22s} " + " ".join(f"{h:>7s}" for h in heads))
    for r in data["rows"]:
        print(
            f"  {r['depth']:6s} {r['colour']:22s} {r['decode_ms']:7.2f} {r['pair_ms']:7.3f} {r['convert_ms']:7.2f} "
            f"{r['added_ms']:7.2f} {r['encode_ms']:7.2f} {r['total_ms']:7.2f} {r['total_p95_ms']:7.2f}"
        )
    print(f"  target: added <= {data['target_ms']:g} ms; {data['seconds']:.0f} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=FRAMES, help="timed frames per variant (default %(default)s)")
    parser.add_argument("--save", action="store_true", help=f"write {RESULT_FILE.relative_to(RESULT_FILE.parents[2])}")
    args = parser.parse_args(argv)
    data = ros_camera_data(args.frames)
    print_report(data)
    if args.save:
        from benchmarks.make_results import write_document

        path = write_document("ros-camera", data, data["command"])
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
