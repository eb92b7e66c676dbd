"""Colour signatures (common.colour_signature) and their way through the detections message and
the detector step: worked examples on small painted images."""

import math

import numpy as np
import pytest

from common.colour_signature import (
    SIGNATURE_SIZE,
    check_signature,
    frame_signatures,
    measure_signature,
    signature_distance,
)
from common.detection import Detection
from common.messages import camera_frame, codec, detections
from services.detector.backends import make_backend
from services.detector.step_payload import DetectorStep

TOP, BOTTOM = (200, 40, 40), (20, 60, 180)


def painted(width: int = 160, height: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """A wall 5 m away (grey) and a person 2 m away in box (40, 10, 80, 110): red top, blue bottom."""
    rgb = np.full((height, width, 3), 128, np.uint8)
    depth = np.full((height, width), 5000, np.uint16)
    box_h = 100
    y_mid = 10 + int(0.53 * box_h)
    rgb[10:y_mid, 40:80] = TOP
    rgb[y_mid:110, 40:80] = BOTTOM
    depth[10:110, 40:80] = 2000
    return rgb, depth


def test_the_signature_is_the_person_bands_colours_without_the_background():
    rgb, depth = painted()
    # a box wider than the person: the wall's pixels inside it are left out by depth
    sig = measure_signature(rgb, depth, (30.0, 10.0, 90.0, 110.0))
    assert len(sig) == SIGNATURE_SIZE
    assert sig[:3] == pytest.approx(tuple(c / 255 for c in TOP))
    assert sig[3:] == pytest.approx(tuple(c / 255 for c in BOTTOM))


def test_a_band_without_enough_person_pixels_is_unknown():
    rgb, depth = painted()
    depth[60:110, 40:80] = 0  # no depth readings on the legs
    sig = measure_signature(rgb, depth, (40.0, 10.0, 80.0, 110.0))
    assert sig[:3] == pytest.approx(tuple(c / 255 for c in TOP))
    assert all(math.isnan(v) for v in sig[3:])
    assert all(math.isnan(v) for v in measure_signature(rgb, np.zeros_like(depth), (40.0, 10.0, 80.0, 110.0)))
    assert all(math.isnan(v) for v in measure_signature(rgb, depth, (40.0, 10.0, 41.0, 11.0)))  # a sliver


def test_only_the_columns_no_other_box_covers_are_used():
    rgb, depth = painted()
    # a neighbour at the same depth, in green, whose box covers the right 55 % of the person's
    rgb[10:110, 58:100] = (0, 255, 0)
    depth[10:110, 58:100] = 2000
    sigs = frame_signatures(rgb, depth, [(40.0, 10.0, 80.0, 110.0), (58.0, 10.0, 100.0, 110.0)])
    assert sigs[0] is not None and sigs[0][:3] == pytest.approx(tuple(c / 255 for c in TOP))  # no green mixed in
    assert sigs[1] is not None and sigs[1][:3] == pytest.approx((0.0, 1.0, 0.0))
    # the whole box's median would be the neighbour's green
    assert measure_signature(rgb, depth, (40.0, 10.0, 80.0, 110.0))[:3] == pytest.approx((0.0, 1.0, 0.0))
    # a box mostly covered by another has too few columns of its own: no signature
    sigs = frame_signatures(rgb, depth, [(40.0, 10.0, 80.0, 110.0), (50.0, 10.0, 110.0, 110.0)])
    assert sigs[0] is None and sigs[1] is not None
    with pytest.raises(ValueError, match="differ in size"):
        frame_signatures(rgb[:10], depth, [(40.0, 10.0, 80.0, 110.0)])


def test_signature_distance_uses_the_entries_both_know():
    a = np.array([0.5, 0.5, 0.5, 0.1, 0.1, 0.1])
    b = np.array([0.5, 0.5, 0.5, math.nan, math.nan, math.nan])
    assert signature_distance(a, b) == pytest.approx(0.0)
    assert signature_distance(a, a + 0.1) == pytest.approx(0.1)
    assert math.isnan(signature_distance(np.full(6, math.nan), a))
    many = signature_distance(np.stack([a, a + 0.2])[:, None, :], np.stack([a, a + 0.1])[None, :, :])
    assert many.shape == (2, 2) and many[1, 1] == pytest.approx(0.1)


def test_check_signature_names_what_is_wrong():
    assert check_signature(None, "x") is None
    with pytest.raises(ValueError, match=r"here: must have 6 entries, got 2"):
        check_signature([0.1, 0.2], "here")
    with pytest.raises(ValueError, match=r"here\[1\]: must be in \[0, 1\] or NaN, got 1.5"):
        check_signature([0.1, 1.5, 0, 0, 0, 0], "here")
    with pytest.raises(ValueError, match="detection colours"):
        Detection((0, 0, 5, 5), 0.9, None, (0.1,) * 5)


def _camera() -> dict[str, float]:
    return {"fx": 100.0, "fy": 100.0, "cx": 80.0, "cy": 60.0, "width": 160, "height": 120, "height_m": 1.0, "pitch_rad": 0.0}


def test_detections_carry_colours_with_nil_for_unseen_bands():
    colours = (0.1, 0.2, 0.3, math.nan, math.nan, math.nan)
    msg = detections.Detections("r", 1, 5, _camera(), (Detection((0, 0, 5, 5), 0.9, None, colours), Detection((1, 1, 5, 5), 0.5)))
    wire = detections.encode(msg)
    raw = codec.unpack(wire, detections.SCHEMA, detections.VERSION)
    assert raw["detections"][0]["colours"] == [0.1, 0.2, 0.3, None, None, None]
    assert "colours" not in raw["detections"][1]  # a detection without colours: the field is absent
    out = detections.decode(wire)
    assert out.detections[0].colours[:3] == colours[:3] and all(math.isnan(v) for v in out.detections[0].colours[3:])
    assert out.detections[1].colours is None


@pytest.mark.parametrize(
    ("colours", "message"),
    [
        ([0.1, 0.2], r"detections\[0\]\.colours: must have 6 entries, got 2"),
        ([0.1, 0.2, 0.3, 0.4, 0.5, 2.0], r"detections\[0\]\.colours\[5\]: must be in \[0, 1\] or nil, got 2.0"),
        ([0.1, 0.2, 0.3, 0.4, 0.5, "red"], r"detections\[0\]\.colours\[5\]: must be a number"),
        ("red", r"detections\[0\]\.colours: must be a list"),
    ],
)
def test_bad_colours_in_a_detections_payload_are_named(colours, message):
    msg = detections.Detections("r", 1, 5, _camera(), (Detection((0, 0, 5, 5), 0.9),))
    raw = codec.unpack(detections.encode(msg), detections.SCHEMA, detections.VERSION)
    raw["detections"][0]["colours"] = colours
    wire = codec.pack(detections.SCHEMA, detections.VERSION, {k: v for k, v in raw.items() if k not in ("schema", "v")})
    with pytest.raises(codec.MessageError, match=message):
        detections.decode(wire)


def test_the_detector_step_measures_colours_only_when_asked_and_with_a_colour_image():
    rgb, depth = painted()
    frame = camera_frame.CameraFrame("r", 1, 5, _camera(), depth, rgb)
    step = DetectorStep(make_backend("depth"))
    assert step.needs_rgb  # the colour image is decoded for the signatures
    found = step(frame, 0).detections
    assert found and found[0].colours is not None
    assert found[0].colours[:3] == pytest.approx(tuple(c / 255 for c in TOP), abs=0.02)
    off = DetectorStep(make_backend("depth"), colour_signatures=False)
    assert not off.needs_rgb and all(d.colours is None for d in off(frame, 0).detections)
    no_rgb = camera_frame.CameraFrame("r", 1, 5, _camera(), depth, None)
    assert all(d.colours is None for d in step(no_rgb, 0).detections)
