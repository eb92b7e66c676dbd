"""The ROS 2 camera input without Zenoh: pairing by stamp, conversions, the step's refusals.

Messages are built with common/ros/images.py and, for the step, serialised to CDR with rosbags
(common/ros/types.py), exactly the bytes zenoh-bridge-ros2dds forwards.
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.messages import camera_frame, service_info
from common.ros.images import array_to_image, camera_info, jpeg_to_compressed, rgb_to_compressed
from common.ros.types import RosMessageError, cdr_encoding, header, message_class, serialize
from services.sources.ros_camera_step import IMAGE_TYPE, INFO_TYPE, RosCameraStep, RosCameraTopics
from services.sources.ros_rgbd import COMPRESSED_TYPE, RgbdPairer, RgbdSet, frame_from_ros

MS = 1_000_000
T0 = 1_700_000_000 * 1_000_000_000  # a plausible epoch stamp
H, W = 48, 64
CAMERA = DEFAULT_CAMERA.scaled(0.1).to_dict()  # 64x48
PERIOD = 33 * MS


def depth_mm(seed: int = 0, h: int = H, w: int = W) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = rng.integers(300, 9000, size=(h, w)).astype(np.uint16)
    out[0, :5] = 0  # no reading
    return out


def rgb(seed: int = 0, h: int = H, w: int = W) -> np.ndarray:
    return np.random.default_rng(seed + 100).integers(0, 256, size=(h, w, 3)).astype(np.uint8)


def depth_msg(stamp: int, seed: int = 0) -> object:
    return array_to_image(depth_mm(seed), "16UC1", stamp, "cam")


def colour_msg(stamp: int, seed: int = 0) -> object:
    return array_to_image(rgb(seed), "rgb8", stamp, "cam")


def info_msg(camera: dict | None = None) -> object:
    return camera_info(camera or CAMERA, T0, "cam")


def stamps(sets: list[RgbdSet]) -> list[tuple[int, int | None]]:
    return [(s.depth.header.stamp.sec * 10**9 + s.depth.header.stamp.nanosec - T0, None if s.colour is None else
             s.colour.header.stamp.sec * 10**9 + s.colour.header.stamp.nanosec - T0) for s in sets]  # fmt: skip


# -- pairing -----------------------------------------------------------------------------------
def test_pairs_equal_stamps_at_once_and_latches_the_info() -> None:
    p = RgbdPairer()
    info = info_msg()
    assert p.push_info(info) == []
    assert p.push_colour(colour_msg(T0)) == []
    out = p.push_depth(depth_msg(T0))
    assert stamps(out) == [(0, 0)] and out[0].info is info
    later = info_msg({**CAMERA, "fx": 60.0})
    p.push_info(later)
    out = p.push_depth(depth_msg(T0 + PERIOD)) + p.push_colour(colour_msg(T0 + PERIOD))
    assert stamps(out) == [(PERIOD, PERIOD)] and out[0].info is later
    assert p.counters["paired"] == 2 and p.waiting == (0, 0)


def test_pairs_the_nearest_colour_not_the_first_within_the_gap() -> None:
    p = RgbdPairer(max_gap_ns=20 * MS)
    p.push_info(info_msg())
    p.push_colour(colour_msg(T0))
    p.push_colour(colour_msg(T0 + 33 * MS))
    # depth at +18 ms: both colours are within 20 ms; +33 is nearer (15 ms vs 18 ms)
    out = p.push_depth(depth_msg(T0 + 18 * MS))
    assert stamps(out) == [(18 * MS, 33 * MS)]
    assert p.counters["unpaired_colour"] == 1  # the one at 0, older than the chosen one


def test_a_depth_waits_while_a_nearer_colour_may_come() -> None:
    p = RgbdPairer(max_gap_ns=20 * MS)
    p.push_info(info_msg())
    # colour steps of 10 ms: after a colour at +0, the next may come at +10, nearer to a depth at +8
    for t in (-20, -10, 0):
        p.push_colour(colour_msg(T0 + t * MS))
    assert p.push_depth(depth_msg(T0 + 8 * MS)) == []
    assert stamps(p.push_colour(colour_msg(T0 + 10 * MS))) == [(8 * MS, 10 * MS)]


def test_a_colour_one_period_away_pairs_without_waiting_for_the_next() -> None:
    p = RgbdPairer(max_gap_ns=20 * MS)
    p.push_info(info_msg())
    out = []
    for k in range(4):  # colour 5 ms before each depth, 33 ms apart: each depth pairs on arrival
        late = p.push_colour(colour_msg(T0 + k * PERIOD - 5 * MS))
        got = p.push_depth(depth_msg(T0 + k * PERIOD))
        out += late + got
        if k >= 1:  # from the second colour on, its period is known: no depth waits for the next colour
            assert len(got) == 1 and len(late) == (1 if k == 1 else 0)
    assert stamps(out) == [(k * PERIOD, k * PERIOD - 5 * MS) for k in range(4)]


def test_jittery_stamps_pair_whichever_image_comes_first() -> None:
    # a step (100 ms) shorter than every recent one (140 ms), depth delivered before its colour: the
    # pairer must wait for that colour, not predict that none can come near enough (it dropped it once)
    p = RgbdPairer(max_gap_ns=20 * MS)
    p.push_info(info_msg())
    out = []
    for t in (0, 140, 280, 420, 520, 660):
        out += p.push_depth(depth_msg(T0 + t * MS)) + p.push_colour(colour_msg(T0 + t * MS))
    assert stamps(out) == [(t * MS, t * MS) for t in (0, 140, 280, 420, 520, 660)]
    assert p.counters["unpaired_depth"] == 0 and p.counters["unpaired_colour"] == 0


def test_frames_beyond_the_gap_are_counted_unpaired() -> None:
    p = RgbdPairer(max_gap_ns=10 * MS)
    p.push_info(info_msg())
    p.push_colour(colour_msg(T0))
    p.push_depth(depth_msg(T0 + 15 * MS))  # 15 ms away: too far
    out = p.push_colour(colour_msg(T0 + 40 * MS))  # past the depth by more than the gap: it can never pair
    assert out == [] and p.counters["unpaired_depth"] == 1 and p.counters["unpaired_colour"] == 1
    assert stamps(p.push_depth(depth_msg(T0 + 40 * MS))) == [(40 * MS, 40 * MS)]
    assert p.counters["paired"] == 1


def test_a_stream_that_stops_pushes_frames_out_of_the_buffer_as_unpaired() -> None:
    p = RgbdPairer(buffer=3)
    p.push_info(info_msg())
    for k in range(5):
        assert p.push_depth(depth_msg(T0 + k * PERIOD)) == []
    assert p.counters["unpaired_depth"] == 2 and p.waiting == (3, 0)
    out = p.push_colour(colour_msg(T0 + 3 * PERIOD))  # the oldest waiting one (2) has no colour near it
    assert stamps(out) == [(3 * PERIOD, 3 * PERIOD)] and p.counters["unpaired_depth"] == 3


def test_no_camera_info_yet_counts_and_emits_nothing() -> None:
    p = RgbdPairer()
    p.push_colour(colour_msg(T0))
    assert p.push_depth(depth_msg(T0)) == []
    assert p.counters["waiting_for_info"] == 1 and p.counters["paired"] == 0
    p.push_info(info_msg())
    p.push_colour(colour_msg(T0 + PERIOD))
    assert stamps(p.push_depth(depth_msg(T0 + PERIOD))) == [(PERIOD, PERIOD)]


def test_stamp_going_back_resets_and_repeats_are_dropped() -> None:
    p = RgbdPairer()
    p.push_info(info_msg())
    p.push_depth(depth_msg(T0 + 10 * PERIOD))  # waits for colour
    p.push_depth(depth_msg(T0 + 10 * PERIOD))
    assert p.counters["duplicate_depth"] == 1
    p.push_colour(colour_msg(T0))  # colour from an earlier time: no reset (its own stream goes forward)
    out = p.push_depth(depth_msg(T0))  # depth went back: a bag played again
    assert p.counters["stamp_reset"] == 1 and p.counters["unpaired_depth"] == 1 and p.counters["unpaired_colour"] == 1
    assert out == [] and p.waiting == (1, 0)
    assert stamps(p.push_colour(colour_msg(T0))) == [(0, 0)]


def test_depth_only_emits_every_depth_image() -> None:
    p = RgbdPairer(need_colour=False)
    p.push_info(info_msg())
    assert p.push_colour(colour_msg(T0)) == [] and p.counters["colour_ignored"] == 1
    assert stamps(p.push_depth(depth_msg(T0)) + p.push_depth(depth_msg(T0 + PERIOD))) == [(0, None), (PERIOD, None)]
    assert p.counters["depth_only"] == 2


# -- conversions -------------------------------------------------------------------------------
def frame(depth: object, colour: object | None, info: object | None = None) -> camera_frame.CameraFrame:
    rgbd = RgbdSet(depth, colour, info or info_msg())
    return frame_from_ros(rgbd, robot="r1", seq=7, height_m=1.1, pitch_rad=0.2, source="ros")


def test_16uc1_and_bgr8_become_the_camera_frame() -> None:
    bgr = np.ascontiguousarray(rgb(1)[:, :, ::-1])
    f = frame(depth_msg(T0 + 5, 1), array_to_image(bgr, "bgr8", T0, "cam"))
    assert f.stamp_ns == T0 + 5 and f.seq == 7 and f.robot == "r1" and f.source == "ros"
    np.testing.assert_array_equal(f.depth_mm, depth_mm(1))
    np.testing.assert_array_equal(f.rgb, rgb(1))
    assert f.camera == {**{k: CAMERA[k] for k in ("fx", "fy", "cx", "cy", "width", "height")}, "height_m": 1.1, "pitch_rad": 0.2}
    back = camera_frame.decode(camera_frame.encode(f, rgb_format="raw"))
    np.testing.assert_array_equal(back.depth_mm, depth_mm(1))
    assert back.camera == f.camera


def test_mono16_is_millimetres_too() -> None:
    mono16 = message_class(IMAGE_TYPE)(**{**_fields(depth_msg(T0, 2)), "encoding": "mono16"})
    np.testing.assert_array_equal(frame(mono16, None).depth_mm, depth_mm(2))


def _fields(msg: object) -> dict:
    return {k: getattr(msg, k) for k in ("header", "height", "width", "encoding", "is_bigendian", "step", "data")}


def test_32fc1_metres_become_millimetres_and_invalid_readings_zero() -> None:
    metres = depth_mm(3).astype(np.float32) / 1000.0
    metres[1, 0], metres[1, 1], metres[1, 2], metres[1, 3] = np.nan, np.inf, -1.0, 70.0  # 70 m: beyond uint16 mm
    f = frame(array_to_image(metres, "32FC1", T0, "cam"), colour_msg(T0))
    want = depth_mm(3).copy()
    want[1, :4] = 0
    np.testing.assert_array_equal(f.depth_mm, want)


def test_padded_rows_and_big_endian_depth() -> None:
    mm = depth_mm(4)
    step = W * 2 + 6  # six padding bytes per row
    data = np.zeros((H, step), np.uint8)
    data[:, : W * 2] = mm.astype(">u2").view(np.uint8).reshape(H, W * 2)
    msg = message_class(IMAGE_TYPE)(
        header=header(T0, "cam"), height=H, width=W, encoding="16UC1", is_bigendian=1, step=step, data=data.ravel()
    )
    colour = rgb(4)
    cstep = W * 3 + 4
    cdata = np.full((H, cstep), 255, np.uint8)
    cdata[:, : W * 3] = colour.reshape(H, W * 3)
    cmsg = message_class(IMAGE_TYPE)(
        header=header(T0, "cam"), height=H, width=W, encoding="rgb8", is_bigendian=0, step=cstep, data=cdata.ravel()
    )
    f = frame(msg, cmsg)
    np.testing.assert_array_equal(f.depth_mm, mm)
    np.testing.assert_array_equal(f.rgb, colour)


@pytest.mark.parametrize("fmt", ["jpeg", "png"])
def test_compressed_colour(fmt: str) -> None:
    import cv2

    colour = np.zeros((H, W, 3), np.uint8)
    colour[:, : W // 2] = (200, 30, 10)  # flat halves: JPEG keeps them nearly unchanged
    colour[:, W // 2 :] = (10, 40, 220)
    if fmt == "jpeg":
        msg = rgb_to_compressed(colour, T0, "cam", jpeg_quality=95)
    else:
        ok, png = cv2.imencode(".png", colour[:, :, ::-1])
        assert ok
        msg = jpeg_to_compressed(png.tobytes(), T0, "cam")
    f = frame(depth_msg(T0), msg)
    assert f.rgb is not None and f.rgb.shape == (H, W, 3)
    error = np.abs(f.rgb.astype(int) - colour.astype(int))
    if fmt == "png":
        assert error.max() == 0
    else:  # JPEG rings at the edge between the halves (chroma subsampling); away from it the colours hold (RGB order)
        away = np.r_[0 : W // 2 - 8, W // 2 + 8 : W]
        assert error[:, away].max() <= 12


# -- conversion refusals -----------------------------------------------------------------------
def test_colour_of_another_size_says_to_register_depth() -> None:
    big = array_to_image(rgb(0, 2 * H, 2 * W), "rgb8", T0, "cam")
    with pytest.raises(RosMessageError, match=r"colour image is 128x96 but the depth image is 64x48: publish depth registered"):
        frame(depth_msg(T0), big)


def test_info_of_another_size_is_named() -> None:
    with pytest.raises(RosMessageError, match=r"camera_info is for a 640x480 image but the depth image is 64x48"):
        frame(depth_msg(T0), None, info_msg(DEFAULT_CAMERA.to_dict()))


@pytest.mark.parametrize(
    ("field", "value", "pattern"),
    [
        ("encoding", "8UC1", r"depth image: depth encoding '8UC1' is not a depth image"),
        ("encoding", "yuv422", r"depth image: depth encoding 'yuv422'"),
        ("width", 100_000, r"depth image: 100000x48 pixels, a side > limit 4096"),
        ("step", 10, r"step 10 is shorter than a row of 64 16UC1 pixels"),
    ],
)
def test_bad_depth_image_is_named(field: str, value: object, pattern: str) -> None:
    bad = message_class(IMAGE_TYPE)(**{**_fields(depth_msg(T0)), field: value})
    with pytest.raises(RosMessageError, match=pattern):
        frame(bad, None)


def test_truncated_pixel_data_is_named() -> None:
    bad = message_class(IMAGE_TYPE)(**{**_fields(depth_msg(T0)), "data": np.zeros(100, np.uint8)})
    with pytest.raises(RosMessageError, match=r"100 data bytes for a 64x48 16UC1 image with step 128"):
        frame(bad, None)


def test_unknown_colour_encoding_is_named() -> None:
    bad = message_class(IMAGE_TYPE)(**{**_fields(colour_msg(T0)), "encoding": "yuv422"})
    with pytest.raises(RosMessageError, match=r"colour image: colour encoding 'yuv422' is not supported"):
        frame(depth_msg(T0), bad)


def test_compressed_garbage_is_named() -> None:
    bad = jpeg_to_compressed(b"not an image at all", T0, "cam")
    with pytest.raises(RosMessageError, match=r"colour image \(CompressedImage\)"):
        frame(depth_msg(T0), bad)


def test_mount_out_of_limits_and_stamp_far_ahead_are_named() -> None:
    rgbd = RgbdSet(depth_msg(T0), None, info_msg())
    with pytest.raises(RosMessageError, match=r"camera.height_m.*from camera_info and the mount"):
        frame_from_ros(rgbd, robot="r", seq=0, height_m=50.0, pitch_rad=0.1, source="ros")
    with pytest.raises(RosMessageError, match=r"camera.pitch_rad"):
        frame_from_ros(rgbd, robot="r", seq=0, height_m=1.0, pitch_rad=math.pi / 2, source="ros")
    ahead = RgbdSet(depth_msg(T0 * 2), None, info_msg())  # year ~2077
    with pytest.raises(RosMessageError, match=r"depth image header.stamp: .* s ahead of this clock"):
        frame_from_ros(ahead, robot="r", seq=0, height_m=1.0, pitch_rad=0.1, source="ros")


# -- the step: CDR bytes by key in, payloads out -----------------------------------------------
TOPICS = RosCameraTopics(depth="cam/depth", info="cam/info", colour="cam/colour")


def step(topics: RosCameraTopics = TOPICS) -> RosCameraStep:
    return RosCameraStep(topics, robot="r1", height_m=1.2, pitch_rad=0.1)


def feed_frame(s: RosCameraStep, stamp: int, seed: int) -> list[tuple[int, bytes]]:
    out = s.feed(TOPICS.colour or "", serialize(colour_msg(stamp, seed)), cdr_encoding(IMAGE_TYPE)).payloads
    return out + s.feed(TOPICS.depth, serialize(depth_msg(stamp, seed)), cdr_encoding(IMAGE_TYPE)).payloads


def test_step_publishes_frames_with_increasing_seq_and_the_sent_depth() -> None:
    s = step()
    assert s.feed(TOPICS.info, serialize(info_msg()), "").errors == []  # a bridge that sets no encoding is fine
    got = [p for k in range(3) for p in feed_frame(s, T0 + k * PERIOD, k)]
    assert [seq for seq, _ in got] == [0, 1, 2]
    for k, (seq, payload) in enumerate(got):
        f = camera_frame.decode(payload)
        assert f.seq == seq and f.stamp_ns == T0 + k * PERIOD and f.robot == "r1"
        np.testing.assert_array_equal(f.depth_mm, depth_mm(k))
        assert f.rgb is not None and f.rgb.shape == (H, W, 3)  # JPEG colour
    assert s.counters["paired"] == 3


@pytest.mark.parametrize(
    ("key", "data", "encoding", "counter", "pattern"),
    [
        (
            "cam/depth",
            b"\x00\x01\x00\x00garbage",
            "",
            "bad_sample",
            r"cam/depth: not a valid CDR sample of sensor_msgs/msg/Image",
        ),
        ("cam/depth", b"\xff\xfe", "", "bad_sample", r"cam/depth: not a CDR sample of sensor_msgs/msg/Image \(bad encapsulation"),
        ("cam/depth", b"", "", "bad_sample", r"cam/depth: not a CDR sample .*empty"),
        ("cam/info", "depth", "", "bad_sample", r"cam/info: not a valid CDR sample of sensor_msgs/msg/CameraInfo"),
        (
            "cam/depth",
            "info",
            cdr_encoding(INFO_TYPE),
            "wrong_type",
            r"cam/depth: the sample is sensor_msgs/msg/CameraInfo .*this key carries sensor_msgs/msg/Image",
        ),
        ("cam/colour", "compressed", "", "bad_sample", r"cam/colour: .*give it with --compressed-topic"),
        ("cam/depth", "depth8", "", "bad_encoding", r"cam/depth: depth image encoding '8UC1' is not supported"),
        ("cam/info", "nofocal", "", "bad_info", r"cam/info: k .* has no usable focal lengths"),
    ],
)
def test_step_refuses_a_bad_sample_by_key_and_keeps_going(
    key: str, data: bytes | str, encoding: str, counter: str, pattern: str
) -> None:
    samples: dict[str, Callable[[], bytes]] = {
        "depth": lambda: serialize(depth_msg(T0)),
        "info": lambda: serialize(info_msg()),
        "compressed": lambda: serialize(rgb_to_compressed(rgb(0), T0, "cam")),
        "depth8": lambda: serialize(message_class(IMAGE_TYPE)(**{**_fields(depth_msg(T0)), "encoding": "8UC1"})),
        "nofocal": lambda: serialize(message_class(INFO_TYPE)(**{**_info_fields(info_msg()), "k": np.zeros(9)})),
    }
    raw: bytes = samples[data]() if isinstance(data, str) else data
    s = step()
    s.feed(TOPICS.info, serialize(info_msg()))
    first = feed_frame(s, T0, 0)
    fed = s.feed(key, raw, encoding)
    assert fed.payloads == [] and len(fed.errors) == 1
    assert isinstance(fed.errors[0], RosMessageError)
    assert re.search(pattern, str(fed.errors[0])), str(fed.errors[0])
    assert s.counters[counter] == 1
    after = feed_frame(s, T0 + PERIOD, 1)
    assert [seq for seq, _ in first + after] == [0, 1]  # the frames around it are kept
    np.testing.assert_array_equal(camera_frame.decode(after[0][1]).depth_mm, depth_mm(1))


def _info_fields(msg: object) -> dict:
    names = ("header", "height", "width", "distortion_model", "d", "k", "r", "p", "binning_x", "binning_y", "roi")
    return {k: getattr(msg, k) for k in names}


def test_step_counts_a_pair_that_does_not_convert_and_names_the_frame() -> None:
    s = step()
    s.feed(TOPICS.info, serialize(info_msg()))
    big = array_to_image(rgb(0, 2 * H, 2 * W), "rgb8", T0, "cam")
    s.feed(TOPICS.colour or "", serialize(big))
    fed = s.feed(TOPICS.depth, serialize(depth_msg(T0)))
    assert fed.payloads == [] and s.counters["bad_frame"] == 1
    assert "frame of 1700000000000000000 ns (depth cam/depth, colour cam/colour, info cam/info)" in str(fed.errors[0])
    assert "publish depth registered (aligned) to the colour camera" in str(fed.errors[0])
    assert [seq for seq, _ in feed_frame(s, T0 + PERIOD, 1)] == [0]  # seq counts published frames only


def test_step_with_compressed_colour_topic() -> None:
    topics = RosCameraTopics(depth="d", info="i", colour="c", colour_type=COMPRESSED_TYPE)
    s = step(topics)
    s.feed("i", serialize(info_msg()))
    assert s.feed("c", serialize(rgb_to_compressed(rgb(0), T0, "cam")), cdr_encoding(COMPRESSED_TYPE)).errors == []
    (seq, payload), = s.feed("d", serialize(depth_msg(T0))).payloads  # fmt: skip
    assert seq == 0 and camera_frame.decode(payload).rgb is not None


def test_topics_refuse_repeated_keys_and_other_types() -> None:
    with pytest.raises(ValueError, match="must differ"):
        RosCameraTopics(depth="a", info="a")
    with pytest.raises(ValueError, match="colour_type must be"):
        RosCameraTopics(depth="a", info="b", colour="c", colour_type="sensor_msgs/msg/PointCloud2")


def test_service_info_carries_a_service_s_own_counters() -> None:
    info = service_info.ServiceInfo(
        service="ros-camera", robot="r", namespace="n", incarnation="1@h:0", pid=1, host="h", started_ns=0, now_ns=1,
        model={"id": "ros-camera", "sha256": ""}, versions={}, counters={"received": 3, "paired": 2, "unpaired_depth": 1},
    )  # fmt: skip
    back = service_info.decode(service_info.encode(info))
    assert back.counters["paired"] == 2 and back.counters["unpaired_depth"] == 1 and back.counters["received"] == 3
    assert back.counters["rejected"] == 0


def test_converted_images_are_copies_not_views_of_the_cdr_buffer() -> None:
    from common.ros.images import colour_to_rgb, depth_to_mm
    from common.ros.types import deserialize

    depth = deserialize(serialize(depth_msg(T0)), IMAGE_TYPE, "d")
    colour = deserialize(serialize(colour_msg(T0)), IMAGE_TYPE, "c")
    for pixels, msg in ((depth_to_mm(depth), depth), (colour_to_rgb(colour), colour)):
        assert pixels.flags.writeable and not np.shares_memory(pixels, msg.data)


def test_an_empty_image_is_refused_by_name() -> None:
    empty = array_to_image(np.zeros((0, W), np.uint16), "16UC1", T0, "cam")
    with pytest.raises(RosMessageError, match=r"depth image: 64x0 pixels, an empty image"):
        frame(empty, None)


@pytest.mark.parametrize("encoding", ["rgb8", "bgr8", "rgba8", "bgra8", "mono8"])
def test_every_colour_layout_becomes_rgb(encoding: str) -> None:
    want = rgb(5)
    layouts = {
        "rgb8": want,
        "bgr8": want[:, :, ::-1],
        "rgba8": np.dstack([want, np.full((H, W), 7, np.uint8)]),
        "bgra8": np.dstack([want[:, :, ::-1], np.full((H, W), 7, np.uint8)]),
        "mono8": want[:, :, 1],
    }
    pixels = np.ascontiguousarray(layouts[encoding])
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    msg = message_class(IMAGE_TYPE)(
        header=header(T0, "cam"), height=H, width=W, encoding=encoding, is_bigendian=0, step=W * channels, data=pixels.ravel()
    )
    expected = np.repeat(want[:, :, 1:2], 3, axis=2) if encoding == "mono8" else want
    np.testing.assert_array_equal(frame(depth_msg(T0), msg).rgb, expected)


# -- the command line ----------------------------------------------------------------------------
def cli_args(*argv: str) -> argparse.Namespace:
    from services.sources.cli import ros_camera as cli

    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_cli_requires_the_mount_and_converts_degrees(monkeypatch: pytest.MonkeyPatch) -> None:
    from common.cli import UserError
    from services.sources.cli.ros_camera import mount_from_args

    for env in ("GROWL_CAMERA_HEIGHT", "GROWL_CAMERA_PITCH"):
        monkeypatch.delenv(env, raising=False)
    with pytest.raises(UserError, match=r"height of the camera's optical centre above the floor in metres"):
        mount_from_args(cli_args("--pitch-deg", "5"))
    with pytest.raises(UserError, match=r"downward tilt .*0 = level, positive = looking down"):
        mount_from_args(cli_args("--camera-height", "1.2"))
    with pytest.raises(UserError, match=r"give the pitch once"):
        mount_from_args(cli_args("--camera-height", "1.2", "--pitch-deg", "5", "--camera-pitch", "0.1"))
    height, pitch = mount_from_args(cli_args("--camera-height", "1.2", "--pitch-deg", "10"))
    assert height == 1.2 and pitch == pytest.approx(math.radians(10))
    assert mount_from_args(cli_args("--camera-height", "0.9", "--camera-pitch", "-0.05")) == (0.9, -0.05)


def test_cli_refuses_a_mount_outside_the_camera_frame_limits_by_flag(monkeypatch: pytest.MonkeyPatch) -> None:
    from common.cli import UserError
    from services.sources.cli.ros_camera import mount_from_args

    for env in ("GROWL_CAMERA_HEIGHT", "GROWL_CAMERA_PITCH"):
        monkeypatch.delenv(env, raising=False)
    # a camera frame refuses these (common/messages/limits.py): at start, not one warning per frame
    for argv, pattern in (
        (
            ("--camera-height", "20", "--pitch-deg", "5"),
            r"--camera-height \(or env GROWL_CAMERA_HEIGHT\) 20: .* within 0.01-10 m",
        ),
        (("--camera-height", "0.001", "--pitch-deg", "5"), r"--camera-height .*0.001: .* within 0.01-10 m"),
        (("--camera-height", "-1", "--pitch-deg", "5"), r"--camera-height .*-1: .* within 0.01-10 m"),
        (("--camera-height", "1.2", "--pitch-deg", "88"), r"--pitch-deg: a downward tilt of 1.536 rad \(88.0 deg\) is outside"),
        (("--camera-height", "1.2", "--camera-pitch", "1.55"), r"--camera-pitch \(or env GROWL_CAMERA_PITCH\): .*1.55 rad"),
        (("--camera-height", "1.2", "--camera-pitch", "nan"), r"--camera-pitch .*nan rad"),
    ):
        with pytest.raises(UserError, match=pattern):
            mount_from_args(cli_args(*argv))
    assert mount_from_args(cli_args("--camera-height", "10", "--camera-pitch", "-1.5")) == (10.0, -1.5)  # the limits pass


def test_cli_help_says_the_mount_is_required_and_bad_pairing_options_are_named() -> None:
    from common.cli import UserError
    from services.sources.cli import ros_camera as cli

    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    text = parser.format_help()
    assert "default: from each frame" not in text and "GROWL_CAMERA_HEIGHT; required" in text, text
    mount = ("--camera-height", "1.2", "--pitch-deg", "5")
    with pytest.raises(UserError, match=r"^ros-camera: --max-gap-ms must be >= 0 milliseconds, got -1.0$"):
        cli.run(cli_args(*mount, "--max-gap-ms", "-1"))
    with pytest.raises(UserError, match=r"^ros-camera: --buffer must be >= 1 message per topic, got 0$"):
        cli.run(cli_args(*mount, "--buffer", "0"))


def test_cli_topic_keys() -> None:
    from common.cli import UserError
    from services.sources.cli.ros_camera import COLOUR_TOPIC, topic_key

    assert topic_key("/camera/camera/color/image_raw", "--colour-topic") == COLOUR_TOPIC
    for bad in ("", "/", "a//b", "a b", "a/#", "camera/*/image_raw", "camera/**"):
        with pytest.raises(UserError, match=r"--depth-topic: .* is not a topic name or Zenoh key"):
            topic_key(bad, "--depth-topic")
    with pytest.raises(SystemExit):  # argparse: one colour source at most
        cli_args("--colour-topic", "a", "--compressed-topic", "b")
