"""Top-down placement: robust depth, metric back-projection, orientation composition, normalised mode."""

import math

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA, angular_error, ray_relative_from_world
from common.detection import Detection
from common.synthetic import SceneActor, render
from services.orientation.placement import place, robust_depth_m
from services.orientation.step import orient_and_place


@pytest.mark.parametrize(("x", "y", "theta"), [(3.0, 0.0, 0.5), (4.0, 2.0, -2.0), (2.5, -1.2, 3.0), (6.0, 1.0, 1.5)])
def test_metric_placement_recovers_position_and_orientation(x, y, theta):
    f = render([SceneActor("p0", x, y, theta)], DEFAULT_CAMERA, np.random.default_rng(0))
    det = Detection(f.boxes["p0"], 1.0)
    phi = ray_relative_from_world(theta, math.atan2(y, x))
    (p,) = place(f.depth_mm, [det], DEFAULT_CAMERA, [phi])
    assert math.hypot(p.x - x, p.y - y) < 0.15 + 0.02 * x  # depth noise grows with distance
    # the orientation uses the bearing of the *estimated* position: tiny error only
    assert angular_error(p.theta, theta) < math.radians(3)
    assert p.depth_m == pytest.approx(DEFAULT_CAMERA.robot_to_camera(np.array([[x, y, 1.1]]))[0, 2], abs=0.3)


def test_placement_keeps_each_detection_whole():
    """Box, score and floor position leave placement exactly as the detector gave them."""
    f = render([SceneActor("p0", 3.0, 0.5, 0.0), SceneActor("p1", 4.0, -1.0, 1.0)], DEFAULT_CAMERA, np.random.default_rng(0))
    dets = [Detection(f.boxes["p0"], 0.73, (3.0, 0.5)), Detection(f.boxes["p1"], 0.41)]
    placed = place(f.depth_mm, dets, DEFAULT_CAMERA, [0.0, 0.0])
    assert [p.detection for p in placed] == dets
    assert [p.score for p in placed] == [0.73, 0.41] and placed[1].box == dets[1].box
    with pytest.raises(ValueError, match=r"detection 0 must be a common\.detection\.Detection"):
        place(f.depth_mm, [f.boxes["p0"]], DEFAULT_CAMERA, [0.0])


def test_robust_depth_ignores_holes_and_background():
    d = np.zeros((100, 100), np.uint16)
    d[20:60, 30:70] = 3000
    d[20:60, 30:35] = 7000  # background seen past the torso edge
    d[30:35, 40:60] = 0  # a hole
    assert robust_depth_m(d, (0, 0, 100, 100)) == pytest.approx(3.0)
    assert robust_depth_m(np.zeros((10, 10), np.uint16), (0, 0, 10, 10)) is None


def test_normalised_mode_and_errors():
    f = render([SceneActor("p0", 4.0, 0.0, 0.0)], DEFAULT_CAMERA, np.random.default_rng(0))
    det = Detection(f.boxes["p0"], 1.0)
    (p,) = place(f.depth_mm, [det], DEFAULT_CAMERA, [math.pi], mode="normalised")  # phi = pi: back to the camera
    assert 0.45 < p.x < 0.55 and p.y == pytest.approx(p.depth_m / 8.0)
    # facing away from the camera = facing +x robot = +y in the (column, depth) plane
    assert angular_error(p.theta, math.pi / 2) < math.radians(3)
    with pytest.raises(ValueError, match="mode"):
        place(f.depth_mm, [det], DEFAULT_CAMERA, [0.0], mode="polar")
    with pytest.raises(ValueError, match="one orientation per detection"):
        place(f.depth_mm, [det], DEFAULT_CAMERA, [0.0, 1.0])
    empty = np.zeros_like(f.depth_mm)
    assert place(empty, [det], DEFAULT_CAMERA, [0.0]) == []


class _FacingCamera:
    def predict(self, depth_mm, boxes):
        return np.zeros(len(boxes))


def test_orient_and_place_composes_with_the_bearing():
    f = render([SceneActor("p0", 3.0, 1.5, 0.0)], DEFAULT_CAMERA, np.random.default_rng(0))
    (p,) = orient_and_place(f.depth_mm, [Detection(f.boxes["p0"], 1.0)], DEFAULT_CAMERA, _FacingCamera())
    # facing the camera = facing back along the ray to the person
    assert angular_error(p.theta, math.atan2(-p.y, -p.x)) < 1e-9
    with pytest.raises(ValueError, match="shape"):
        orient_and_place(f.depth_mm[:10], [], DEFAULT_CAMERA, _FacingCamera())
    assert orient_and_place(f.depth_mm, [], DEFAULT_CAMERA, _FacingCamera()) == []
