"""The input limits of ``common/messages/limits.py``: each one rejects a payload over it with a
``LimitError`` naming the field and the limit, before the expensive work it guards (unpacking,
image decoding, the service's step), and the version must be exactly the integer. Also: the depth
backend survives camera models the limits would refuse, and ``StepLoop`` rejects (never dies on)
an input whatever its step or decoder raises."""

from __future__ import annotations

import time
import warnings

import cv2
import msgpack
import numpy as np
import pytest

from common.camera import CameraModel
from common.detection import Detection
from common.messages import MessageError, camera_frame, detections, people, service_info
from common.messages.codec import LimitError
from common.messages.detections import Detections
from common.messages.limits import LIMITS
from common.messages.people import People, PersonEntry
from common.runtime.step_loop import StepLoop
from services.detector.backends.depth import DepthBlobDetector
from tests.test_messages import CAMERA, make_frame
from tests.test_messages_fuzz import samples
from tests.test_step_loop import KEY, payload, runtime


def _obj(data: bytes) -> dict:
    return msgpack.unpackb(data, raw=False)


def _pack(obj: object) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


def _detections(n: int) -> bytes:
    dets = tuple(Detection((float(i % 60), 1.0, float(i % 60) + 3.0, 40.0), 0.9, None) for i in range(n))
    return detections.encode(Detections("r1", 3, 99, dict(CAMERA), dets))


def _people(n: int, robot: str = "r1", pid: str = "p") -> bytes:
    return people.encode(People(robot, 4, 5, tuple(PersonEntry(f"{pid}{i}", float(i), 0.0, 0.0) for i in range(n))))


# -- version -------------------------------------------------------------------------------------


@pytest.mark.parametrize("module", [camera_frame, detections, people, service_info], ids=lambda m: m.SCHEMA)
@pytest.mark.parametrize("v", [True, 1.0, "1", 2, None], ids=repr)
def test_the_version_must_be_exactly_the_integer(module, v):
    obj = _obj(samples()[module])
    module.decode(_pack(obj))  # the sample itself is valid
    obj["v"] = v
    with pytest.raises(MessageError, match="unsupported version"):
        module.decode(_pack(obj))


# -- sizes and counts ----------------------------------------------------------------------------


def test_a_payload_over_its_byte_limit_is_refused_before_unpacking():
    data = _pack({"schema": "growl.people", "v": 1, "pad": b"\x00" * LIMITS.people_bytes})
    assert len(data) > LIMITS.people_bytes
    with pytest.raises(LimitError, match=rf"growl.people: payload {len(data)} bytes > limit {LIMITS.people_bytes}"):
        people.decode(data)


def test_detections_over_the_per_frame_limit_are_refused_naming_the_count_and_limit():
    detections.decode(_detections(LIMITS.detections))  # at the limit: fine
    with pytest.raises(LimitError, match=rf"growl.detections.detections: 1000 entries > limit {LIMITS.detections}"):
        detections.decode(_detections(1000))
    # 10,000 boxes (670 KB) are refused from their byte count already, before msgpack parses them
    with pytest.raises(LimitError, match=rf"growl.detections: payload \d+ bytes > limit {LIMITS.detections_bytes}"):
        detections.decode(_detections(10_000))


def test_people_over_the_per_frame_limit_are_refused_naming_the_count_and_limit():
    assert len(people.decode(_people(LIMITS.people)).people) == LIMITS.people
    with pytest.raises(LimitError, match=rf"growl.people.people: 1000 entries > limit {LIMITS.people}"):
        people.decode(_people(1000))
    with pytest.raises(LimitError, match=rf"growl.people: payload \d+ bytes > limit {LIMITS.people_bytes}"):
        people.decode(_people(10_000))


def test_one_msgpack_container_over_the_wire_limit_is_refused_while_parsing():
    obj = _obj(_people(1))
    obj["extra"] = [0] * (LIMITS.wire_container_len + 1)
    with pytest.raises(LimitError, match="max_array_len"):
        people.decode(_pack(obj))


def test_many_small_maps_are_refused_by_the_total_entry_budget():
    # 200,000 empty maps: 200 KB on the wire, ~13 MB of Python dicts if msgpack built them all
    obj = {"schema": "growl.people", "v": 1, "junk": [[{}] * 1000 for _ in range(200)]}
    data = _pack(obj)
    assert len(data) < LIMITS.people_bytes
    with pytest.raises(LimitError, match=rf"more than {LIMITS.wire_total_entries} list and map entries"):
        people.decode(data)


def test_deep_nesting_is_a_message_error():
    data = b"\x81\xa6schema" + b"\x91" * 100_000 + b"\x00"
    with pytest.raises(MessageError):
        people.decode(data)


def test_extension_types_are_refused():
    data = _pack({"schema": "growl.people", "v": 1, "x": msgpack.ExtType(3, b"abcd")})
    with pytest.raises(LimitError, match="max_ext_len"):
        people.decode(data)


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (("robot",), "r" * (LIMITS.id_chars + 1), rf"robot: {LIMITS.id_chars + 1} characters > limit {LIMITS.id_chars}"),
        (("source",), "s" * (LIMITS.name_chars + 1), rf"source: {LIMITS.name_chars + 1} characters > limit"),
        (("people", 0, "id"), "p" * 1000, rf"people\[0\].id: 1000 characters > limit {LIMITS.id_chars}"),
        (("people", 0, "x"), 1e300, "people\\[0\\].x: 1e\\+300 beyond the limit"),
        (("people", 0, "theta"), -1e300, "theta: -1e\\+300 beyond the limit"),
        (("people", 0, "box"), [0.0, 0.0, 1e300, 1.0], r"box\[2\]: 1e\+300 beyond the limit"),
        (("trace",), [{}] * (LIMITS.trace_stages + 1), rf"trace: {LIMITS.trace_stages + 1} entries > limit"),
        (("stamp_ns",), 2**63, "stamp_ns: .* s ahead of this clock > limit"),
    ],
)
def test_people_field_limits_name_the_field(path, value, match):
    obj = _obj(samples()[people])
    target = obj
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(LimitError, match=match):
        people.decode(_pack(obj))


def test_a_stamp_a_little_ahead_of_the_clock_is_accepted():
    obj = _obj(samples()[people])
    obj["stamp_ns"] = time.time_ns() + int(LIMITS.stamp_future_s * 1e9) // 2
    assert people.decode(_pack(obj)).stamp_ns == obj["stamp_ns"]


# -- camera --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("fx", 5e-324),
        ("fx", 1e-9),
        ("fy", 1e9),
        ("cx", 1e12),
        ("cy", -1e6),
        ("height_m", 0.0),
        ("height_m", 1e4),
        ("pitch_rad", 1.6),
        ("pitch_rad", -3.0),
        ("width", 10**6),
    ],
)
def test_camera_values_out_of_range_are_refused_naming_the_field(key, value):
    for module, data in ((camera_frame, samples()[camera_frame]), (detections, samples()[detections])):
        obj = _obj(data)
        obj["camera"][key] = value
        with pytest.raises(LimitError, match=rf"{module.SCHEMA}.camera(.{key})?: .*limit"):
            module.decode(_pack(obj))


def test_a_camera_map_with_too_many_entries_is_refused():
    obj = _obj(samples()[detections])
    obj["camera"].update({f"extra{i}": 1.0 for i in range(LIMITS.camera_entries)})
    with pytest.raises(LimitError, match=rf"camera: {LIMITS.camera_entries + 8} entries > limit {LIMITS.camera_entries}"):
        detections.decode(_pack(obj))


@pytest.mark.parametrize("fx", [5e-324, 1e-9, 1e-3, 1.0, 1e9, 1e300])
@pytest.mark.parametrize("cx", [0.0, 31.5, -1e300, 1e300])
def test_the_depth_backend_survives_extreme_camera_models(fx, cx):
    """The limits keep these out, but the backend must not overflow or allocate without bound on
    them either (fx=5e-324 raised OverflowError; fx=1e-9 asked for a floor grid of 1e14 cells)."""
    depth = np.full((48, 64), 2500, np.uint16)
    depth[8:40, 20:34] = 1500
    camera = CameraModel(fx, fx, cx, 23.5, 64, 48, 1.2, 0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # inf/NaN rays of such a model are expected
        found = DepthBlobDetector().detect(None, depth, camera)
    assert isinstance(found, list)


# -- images --------------------------------------------------------------------------------------


def _png(shape: tuple[int, int]) -> bytes:
    ok, buf = cv2.imencode(".png", np.zeros(shape, np.uint16))
    assert ok
    return buf.tobytes()


def _jpeg(shape: tuple[int, int, int]) -> bytes:
    ok, buf = cv2.imencode(".jpg", np.zeros(shape, np.uint8))
    assert ok
    return buf.tobytes()


def _with_size(image: bytes, width: int, height: int, fmt: str) -> bytes:
    """The file with its header rewritten to claim width x height (the data stays small)."""
    out = bytearray(image)
    if fmt == "png":
        out[16:20], out[20:24] = width.to_bytes(4, "big"), height.to_bytes(4, "big")
        return bytes(out)
    pos = 2
    while out[pos + 1] not in (0xC0, 0xC1, 0xC2):
        pos += 2 + int.from_bytes(out[pos + 2 : pos + 4], "big")
    out[pos + 5 : pos + 7], out[pos + 7 : pos + 9] = height.to_bytes(2, "big"), width.to_bytes(2, "big")
    return bytes(out)


@pytest.fixture
def no_image_decoding(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("cv2.imdecode ran on an image the limits should have refused first")

    monkeypatch.setattr(cv2, "imdecode", refuse)


def _frame_with(
    depth: dict | None = None, rgb: dict | None = None, camera: dict | None = None, depth_format: str = "png"
) -> bytes:
    obj = _obj(camera_frame.encode(make_frame(), depth_format=depth_format))
    obj["depth"].update(depth or {})
    if rgb is not None:
        obj["rgb"].update(rgb)
    obj["camera"].update(camera or {})
    return _pack(obj)


def test_a_png_bomb_is_refused_from_its_shape_before_decoding(no_image_decoding):
    data = _frame_with(depth={"shape": [8000, 8000], "data": _with_size(_png((48, 64)), 8000, 8000, "png")})
    with pytest.raises(LimitError, match=rf"depth.shape\[0\]: 8000 > limit {LIMITS.image_side_px}"):
        camera_frame.decode(data)


def test_a_png_whose_header_disagrees_with_its_shape_is_refused_before_decoding(no_image_decoding):
    data = _frame_with(depth={"data": _with_size(_png((48, 64)), 8000, 8000, "png")})
    with pytest.raises(MessageError, match=r"the png header says 8000x8000, the shape \[48, 64\]"):
        camera_frame.decode(data)


def test_a_jpeg_whose_header_disagrees_with_its_shape_is_refused_before_decoding(no_image_decoding):
    data = _frame_with(rgb={"data": _with_size(_jpeg((48, 64, 3)), 8000, 8000, "jpeg")}, depth_format="raw")
    with pytest.raises(MessageError, match=r"the jpeg header says 8000x8000, the shape \[48, 64, 3\]"):
        camera_frame.decode(data)


def test_pixel_count_limit_holds_below_the_side_limit(no_image_decoding):
    side = 4000  # each side within the limit, 16 M pixels in all
    data = _frame_with(
        depth={"shape": [side, side], "data": _with_size(_png((48, 64)), side, side, "png")},
        camera={"width": side, "height": side, "cx": 2000.0, "cy": 2000.0},
    )
    with pytest.raises(LimitError, match=rf"4000x4000 = 16000000 pixels > limit {LIMITS.image_pixels}"):
        camera_frame.decode(data)


def test_valid_png_and_jpeg_frames_still_decode():
    frame = camera_frame.decode(camera_frame.encode(make_frame(), depth_format="png", rgb_format="jpeg"))
    assert frame.depth_mm.shape == (48, 64) and frame.rgb is not None and frame.rgb.shape == (48, 64, 3)
    assert np.array_equal(frame.depth_mm, make_frame().depth_mm)


# -- the loop never dies -------------------------------------------------------------------------


def test_step_loop_rejects_any_exception_of_the_step_and_goes_on():
    rt = runtime()
    calls: list[int] = []

    def step(msg: People, received_ns: int) -> int:
        calls.append(msg.seq)
        if msg.seq == 1:
            raise OverflowError("cannot convert float infinity to integer")
        return msg.seq

    published: list[int] = []
    loop = StepLoop(rt, people.decode, step, published.append, wait_s=0.0)
    rt.inbox.push(KEY, payload(1))
    assert loop.run_once() is None
    assert rt.counters["rejected"] == 1 and "cannot convert float infinity" in (rt.last_rejection or "")
    rt.inbox.push(KEY, payload(2))
    assert loop.run_once() == 2 and published == [2] and rt.counters["processed"] == 1


def test_step_loop_rejects_what_a_decoder_bug_raises():
    rt = runtime()

    def buggy_decode(data: bytes) -> People:
        raise KeyError("a decoder bug")

    loop = StepLoop(rt, buggy_decode, lambda m, r: m, lambda out: None, wait_s=0.0)
    rt.inbox.push(KEY, payload(1))
    assert loop.run_once() is None
    assert rt.counters["rejected"] == 1 and "decoder failed (KeyError" in (rt.last_rejection or "")


def test_step_loop_rejects_an_output_its_publisher_refuses():
    rt = runtime()

    def refuse(out: object) -> None:
        raise MessageError("output too large")

    loop = StepLoop(rt, people.decode, lambda m, r: m, refuse, wait_s=0.0)
    rt.inbox.push(KEY, payload(1))
    assert loop.run_once() is None
    assert rt.counters["rejected"] == 1 and rt.counters["published"] == 0


def test_a_rejected_payload_is_counted_with_its_limit_reason():
    rt = runtime()
    loop = StepLoop(rt, people.decode, lambda m, r: m, lambda out: None, wait_s=0.0)
    rt.inbox.push(KEY, _people(1000))
    assert loop.run_once() is None
    assert rt.counters["rejected"] == 1
    assert f"people: 1000 entries > limit {LIMITS.people}" in (rt.last_rejection or "")


# -- the documentation -----------------------------------------------------------------------------


def test_protocol_limits_table_states_the_values_in_force():
    from common.paths import code_root

    text = (code_root() / "docs" / "PROTOCOL.md").read_text(encoding="utf-8")
    section = text.split("## Limits", 1)[1].split("\n## ", 1)[0]
    rows = {line.split("|")[1].strip(): line for line in section.splitlines() if line.startswith("| ") and "---" not in line}

    def row(label: str) -> str:
        return next(v for k, v in rows.items() if k.startswith(label))

    assert f"| {LIMITS.detections} (" in row("detections per frame")
    assert f"| {LIMITS.people} (" in row("people per frame")
    assert f"| {LIMITS.groups} |" in row("groups per frame")
    assert f"| {LIMITS.trace_stages} |" in row("trace stages")
    assert f"{LIMITS.wire_total_entries:,} entries" in row("all arrays and maps")
    assert f"{LIMITS.wire_container_len:,} entries" in row("one msgpack array")
    assert f"| {LIMITS.image_side_px}, {LIMITS.image_pixels:,} " in row("image width and height")
    assert f"camera_frame {LIMITS.camera_frame_bytes // 2**20} MiB" in row("whole payload")
    assert f"detections {LIMITS.detections_bytes // 2**10} KiB, people {LIMITS.people_bytes // 2**10} KiB" in row("whole payload")
    assert f"+ {LIMITS.stamp_future_s:g} s" in row("`stamp_ns`")
    assert f"| {LIMITS.id_chars} characters |" in row("ids:")
    assert f"{LIMITS.focal_px[0]:g} to {LIMITS.focal_px[1]:,g} pixels" in row("camera `fx`")
