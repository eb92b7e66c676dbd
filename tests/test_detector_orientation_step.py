"""The detector's and the orientation service's pure steps and the depth/detections join (no Zenoh)."""

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.detection import Detection
from common.messages import camera_frame, detections
from common.messages.camera_frame import CameraFrame, FrameTruth
from common.messages.detections import Detections
from services.orientation.step_payload import Joiner
from services.orientation.tracking import TrackerParams


def frame(seq: int, depth=None, truth=None) -> CameraFrame:
    d = np.zeros((DEFAULT_CAMERA.height, DEFAULT_CAMERA.width), np.uint16) if depth is None else depth
    return CameraFrame("r1", seq, 1000 + seq, DEFAULT_CAMERA.to_dict(), d, None, "test", truth)


def dets(seq: int) -> Detections:
    return Detections("r1", seq, 1000 + seq, DEFAULT_CAMERA.to_dict(), (Detection((10, 10, 50, 200), 0.9),))


def test_joiner_pairs_by_sequence_number():
    j = Joiner(capacity=3)
    for s in (1, 2, 3):
        assert j.add_depth(frame(s), s).ready == []
    r = j.add_detections(dets(2), 99)
    assert [(d.seq, rn, f.seq) for d, rn, f in r.ready] == [(2, 99, 2)] and r.unmatched == []


def test_joiner_waits_for_a_late_depth_frame():
    j = Joiner(capacity=3)
    j.add_depth(frame(1), 1)
    assert j.add_detections(dets(2), 5).ready == []  # depth 2 not here yet
    r = j.add_depth(frame(2), 6)
    assert [d.seq for d, _, _ in r.ready] == [2] and j.pending is None


def test_joiner_gives_up_on_missing_or_evicted_frames_with_a_reason():
    j = Joiner(capacity=2)
    for s in (1, 2, 3, 4):
        j.add_depth(frame(s), s)
    r = j.add_detections(dets(1), 9)  # evicted
    assert r.ready == [] and "seq 1" in r.unmatched[0] and "3..4" in r.unmatched[0]
    j.add_detections(dets(7), 9)  # waits
    r = j.add_detections(dets(8), 9)  # replaces the pending one
    assert "seq 7 replaced by seq 8" in r.unmatched[0]
    j2 = Joiner(capacity=4)
    j2.add_depth(frame(1), 1)
    j2.add_depth(frame(3), 3)  # frame 2 was dropped upstream
    r = j2.add_detections(dets(2), 9)
    assert r.ready == [] and "without it" in r.unmatched[0]


def test_detector_step_truth_backend_returns_the_truth_boxes():
    from services.detector.backends import make_backend
    from services.detector.step_payload import DetectorStep

    truth = FrameTruth(boxes={"a": (100.0, 50.0, 180.0, 400.0), "b": (300.0, 60.0, 360.0, 380.0)})
    step = DetectorStep(make_backend("truth"), "1@h:1", clock=lambda: 5000)
    wire = camera_frame.decode(camera_frame.encode(frame(4, truth=truth)))
    out = step(wire, received_ns=4000)
    assert out.seq == 4 and out.stamp_ns == 1004
    assert sorted(d.box for d in out.detections) == sorted(truth.boxes.values())
    assert out.trace[0].service == "detector" and out.trace[0].received_ns == 4000 and out.trace[0].published_ns == 5000
    assert detections.decode(detections.encode(out)) == out


def test_detector_step_depth_backend_finds_the_synthetic_people():
    from common.detection import box_iou
    from common.synthetic import synthetic_scene
    from services.detector.backends import make_backend
    from services.detector.step_payload import DetectorStep

    sf = synthetic_scene(3)
    msg = CameraFrame("r1", 0, 0, DEFAULT_CAMERA.to_dict(), sf.depth_mm, sf.rgb)
    out = DetectorStep(make_backend("depth"))(camera_frame.decode(camera_frame.encode(msg)), 0)
    matched = sum(any(box_iou(d.box, t) >= 0.5 for d in out.detections) for t in sf.boxes.values())
    assert matched >= len(sf.boxes) - 1 and len(out.detections) <= len(sf.boxes) + 1


def test_detector_step_rejects_a_frame_whose_camera_is_impossible():
    from services.detector.backends import make_backend
    from services.detector.step_payload import DetectorStep

    bad = frame(1)
    bad = CameraFrame(bad.robot, 1, 1, {**bad.camera, "fx": -5.0}, bad.depth_mm)
    with pytest.raises(ValueError, match="focal"):
        DetectorStep(make_backend("depth"))(bad, 0)


def test_camera_pose_override_reaches_the_detector_and_its_payload():
    from services.detector.backends import make_backend
    from services.detector.step_payload import DetectorStep

    truth = FrameTruth(boxes={"a": (100.0, 50.0, 180.0, 400.0)})
    out = DetectorStep(make_backend("truth"), camera_pose={"height_m": 0.9, "pitch_rad": 0.0})(frame(1, truth=truth), 0)
    assert out.camera["height_m"] == 0.9 and out.camera["pitch_rad"] == 0.0
    assert out.camera["fx"] == DEFAULT_CAMERA.fx


class FacingCamera:
    """Test double for the orientation network: everyone faces the camera (ray-relative 0)."""

    model_id = "facing-camera"
    sha256 = ""

    def predict(self, depth_mm, boxes):
        return np.zeros(len(boxes))


def test_orientation_step_places_detections_on_the_floor():
    from common.synthetic import synthetic_scene
    from services.detector.backends import make_backend
    from services.detector.step_payload import DetectorStep
    from services.orientation.step_payload import OrientationStep

    sf = synthetic_scene(3)
    cam = CameraFrame("r1", 5, 77, DEFAULT_CAMERA.to_dict(), sf.depth_mm, None, "test", FrameTruth(boxes=dict(sf.boxes)))
    dets = DetectorStep(make_backend("truth"))(cam, 0)
    # min_hits=1: a single frame's people are published (tracks are confirmed on their first measurement)
    single = TrackerParams(min_hits=1)
    out = OrientationStep(FacingCamera(), incarnation="2@h:1", clock=lambda: 999, tracking=single)(dets, cam, received_ns=500)
    assert out.seq == 5 and out.stamp_ns == 77 and len(out.people) == len(sf.boxes)
    assert [s.service for s in out.trace] == ["detector", "orientation"] and out.trace[-1].received_ns == 500
    truth = {a.id: a for a in sf.visible_actors}
    for person in out.people:
        actor = next(truth[k] for k, b in sf.boxes.items() if tuple(b) == person.box)
        assert abs(person.x - actor.x) < 0.5 and abs(person.y - actor.y) < 0.5  # placed near the true position
        # facing the camera = facing back along the ray towards the robot
        assert np.cos(person.theta - np.arctan2(-person.y, -person.x)) > 0.99
        assert person.detection in dets.detections  # box and score are the detector's, not looked up
    with pytest.raises(ValueError, match="does not match"):
        OrientationStep(FacingCamera(), tracking=single)(dets, frame(6), 0)


def test_orientation_step_keeps_scores_of_detections_with_equal_boxes():
    """Two detections with the same box but different scores keep their own score (no lookup by box)."""
    from common.synthetic import synthetic_scene
    from services.orientation.step_payload import OrientationStep

    sf = synthetic_scene(3)
    box = next(iter(sf.boxes.values()))
    cam = CameraFrame("r1", 2, 7, DEFAULT_CAMERA.to_dict(), sf.depth_mm)
    found = (Detection(box, 0.9, (2.0, 0.1)), Detection(box, 0.3))
    out = OrientationStep(FacingCamera(), tracking=TrackerParams(min_hits=1))(
        Detections("r1", 2, 7, DEFAULT_CAMERA.to_dict(), found), cam, 0
    )
    assert [p.detection for p in out.people] == list(found)
    assert [p.score for p in out.people] == [0.9, 0.3]
