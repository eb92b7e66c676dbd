"""common/ros: the type store, CDR round trips and refusals, and the sensor_msgs image conversions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.ros import images, types
from common.ros.types import RosMessageError

STAMP = 1_766_000_000_123_456_789


def test_custom_messages_are_registered_from_the_msg_files() -> None:
    names = set(types.custom_msg_files())
    assert names == {
        "hri_msgs/msg/Group",
        "growl_msgs/msg/Payload",
        "growl_msgs/msg/TrackedGroup",
        "growl_msgs/msg/TrackedGroupArray",
        "growl_msgs/msg/TrackedPerson",
        "growl_msgs/msg/TrackedPersonArray",
    }
    for name in names:
        assert types.message_class(name).__msgtype__ == name
    # the definition stored in a bag names the dependencies, so a reader without our .msg files can decode it
    text = types.message_definition("growl_msgs/msg/TrackedGroupArray")
    assert "growl_msgs/TrackedGroup[] groups" in text and "MSG: growl_msgs/TrackedGroup" in text


def test_tracked_groups_round_trip_through_cdr() -> None:
    group = types.message_class("growl_msgs/msg/TrackedGroup")(
        group_id="g3",
        age=types.ros_duration(2_500_000_000),
        center=types.message_class("geometry_msgs/msg/Point")(x=1.5, y=-0.5, z=0.0),
        member_ids=["t1", "t7"],
        confidence=math.nan,
        tentative=False,
    )
    array = types.message_class("growl_msgs/msg/TrackedGroupArray")(header=types.header(STAMP, "odom"), seq=41, groups=[group])
    data = types.serialize(array)
    assert data[:2] == b"\x00\x01"  # CDR little-endian encapsulation, as ROS 2 sends it
    back = types.deserialize(data, "growl_msgs/msg/TrackedGroupArray")
    assert types.stamp_ns_of(back.header.stamp) == STAMP and back.header.frame_id == "odom" and back.seq == 41
    assert back.groups[0].member_ids == ["t1", "t7"] and math.isnan(back.groups[0].confidence)
    assert types.stamp_ns_of(back.groups[0].age) == 2_500_000_000


def test_hri_group_has_the_ros4hri_layout() -> None:
    cls = types.message_class("hri_msgs/msg/Group")
    assert list(cls.__dataclass_fields__)[:3] == ["header", "group_id", "members"]


def test_encoding_names_the_type() -> None:
    enc = types.cdr_encoding("visualization_msgs/msg/MarkerArray")
    assert enc == "application/cdr;visualization_msgs/msg/MarkerArray"
    assert types.typename_of_encoding(enc) == "visualization_msgs/msg/MarkerArray"
    assert types.typename_of_encoding("application/msgpack;growl.groups.v2") is None


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (b"", "bad encapsulation header empty"),
        (b"\x7b\x22a\x22", "bad encapsulation header"),
        (b"\x00\x01\x00\x00\x05", "not a valid CDR sample of sensor_msgs/msg/Image"),
    ],
)
def test_bad_cdr_is_refused_naming_the_key_and_type(data: bytes, needle: str) -> None:
    with pytest.raises(RosMessageError) as err:
        types.deserialize(data, "sensor_msgs/msg/Image", "ros/robot/camera")
    assert str(err.value).startswith("ros/robot/camera: ") and needle in str(err.value)


def test_unknown_type_is_named() -> None:
    with pytest.raises(RosMessageError, match="unknown ROS message type 'nope_msgs/msg/X'"):
        types.message_class("nope_msgs/msg/X")


def _cdr(message: object) -> object:
    """The message as a ROS 2 peer would send it: serialised and parsed again."""
    return types.deserialize(types.serialize(message), message.__msgtype__)  # type: ignore[attr-defined]


def test_depth_16uc1_and_32fc1_become_millimetres() -> None:
    depth = (np.arange(48 * 64) % 7000).astype(np.uint16).reshape(48, 64)
    assert np.array_equal(images.depth_to_mm(_cdr(images.array_to_image(depth, "16UC1", STAMP, "cam"))), depth)
    metres = depth.astype(np.float32) / 1000.0
    metres[0, :4] = (np.nan, np.inf, -1.0, 70.0)  # no reading, no reading, invalid, beyond uint16 mm
    mm = images.depth_to_mm(_cdr(images.array_to_image(metres, "32FC1", STAMP, "cam")))
    assert mm.dtype == np.uint16 and list(mm[0, :4]) == [0, 0, 0, 0]
    assert np.abs(mm[1:].astype(int) - depth[1:]).max() <= 1


def test_padded_big_endian_rows_are_read() -> None:
    depth = (np.arange(6 * 5) * 100).astype(np.uint16).reshape(6, 5)
    rows = np.zeros((6, 16), np.uint8)  # step 16 > 10 bytes of pixels per row
    rows[:, :10] = depth.astype(">u2").view(np.uint8).reshape(6, 10)
    msg = types.message_class("sensor_msgs/msg/Image")(
        header=types.header(STAMP, "cam"), height=6, width=5, encoding="16UC1", is_bigendian=1, step=16, data=rows.ravel()
    )
    assert np.array_equal(images.depth_to_mm(_cdr(msg)), depth)


def test_colour_orders_and_jpeg() -> None:
    rgb = np.random.default_rng(1).integers(0, 256, (24, 32, 3), dtype=np.uint8)
    assert np.array_equal(images.colour_to_rgb(_cdr(images.array_to_image(rgb, "rgb8", STAMP, "cam"))), rgb)
    bgr = np.ascontiguousarray(rgb[:, :, ::-1])
    assert np.array_equal(images.colour_to_rgb(_cdr(images.array_to_image(bgr, "bgr8", STAMP, "cam"))), rgb)
    flat = np.full((24, 32, 3), (200, 40, 10), np.uint8)  # a flat colour survives JPEG almost exactly
    back = images.compressed_to_rgb(_cdr(images.rgb_to_compressed(flat, STAMP, "cam", jpeg_quality=95)))
    assert back.shape == flat.shape and np.abs(back.astype(int) - flat).max() <= 3


def test_camera_info_round_trip() -> None:
    camera = {"fx": 525.0, "fy": 520.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480}
    info = _cdr(images.camera_info(camera, STAMP, "cam"))
    assert images.intrinsics_from_camera_info(info) == {k: float(v) for k, v in camera.items()}


def test_bad_images_are_refused_with_the_reason() -> None:
    image = images.array_to_image(np.zeros((4, 4), np.uint16), "16UC1", STAMP, "cam")
    with pytest.raises(RosMessageError, match="depth: depth encoding 'rgb8' is not a depth image"):
        images.depth_to_mm(images.array_to_image(np.zeros((4, 4, 3), np.uint8), "rgb8", STAMP, "cam"))
    image.encoding = "yuv422"
    with pytest.raises(RosMessageError, match="image encoding 'yuv422' is not supported"):
        images.image_to_array(image)
    image.encoding, image.width, image.height, image.step = "16UC1", 100_000, 100_000, 200_000
    with pytest.raises(RosMessageError, match="100000"):  # refused by size before any allocation
        images.depth_to_mm(image)
    image.width, image.height, image.step = 4, 4, 8
    image.data = image.data[:20]
    with pytest.raises(RosMessageError, match="20 data bytes for a 4x4 16UC1 image with step 8"):
        images.depth_to_mm(image)
    image.step = 6
    with pytest.raises(RosMessageError, match="step 6 is shorter than a row"):
        images.depth_to_mm(image)
    info = images.camera_info({"fx": 0.0, "fy": 1.0, "cx": 0.0, "cy": 0.0, "width": 4, "height": 4}, STAMP, "cam")
    with pytest.raises(RosMessageError, match="no usable focal lengths"):
        images.intrinsics_from_camera_info(info)
    broken = images.rgb_to_compressed(np.zeros((8, 8, 3), np.uint8), STAMP, "cam")
    broken.data = np.frombuffer(b"not an image at all", np.uint8)
    with pytest.raises(RosMessageError, match="neither a PNG nor a JPEG"):
        images.compressed_to_rgb(broken)
