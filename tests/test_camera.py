"""The camera model: projection, back-projection, pose, and the angle conventions."""

import math

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA, CameraModel, angular_error, bearing, ray_relative_from_world, world_from_ray_relative


def test_backproject_then_project_round_trips():
    cam = CameraModel(500.0, 510.0, 320.0, 240.0, 640, 480, 1.3, 0.2)
    rng = np.random.default_rng(0)
    u = rng.uniform(0, 640, 50)
    v = rng.uniform(0, 480, 50)
    d = rng.uniform(0.5, 8.0, 50)
    pts = cam.backproject(u, v, d)
    uv = cam.project(pts)
    np.testing.assert_allclose(uv[:, 0], u, atol=1e-9)
    np.testing.assert_allclose(uv[:, 1], v, atol=1e-9)
    # depth is the camera z, not the range along the ray
    np.testing.assert_allclose(cam.robot_to_camera(pts)[:, 2], d, atol=1e-9)


def test_pose_axes():
    cam = CameraModel(525.0, 525.0, 319.5, 239.5, 640, 480, 1.2, 0.15)
    # the optical axis hits the floor at x = h / tan(pitch), straight ahead
    hit = np.array([[1.2 / math.tan(0.15), 0.0, 0.0]])
    np.testing.assert_allclose(cam.project(hit)[0], [319.5, 239.5], atol=1e-6)
    # robot +y (left) is image-left, robot +z (up) is image-up
    base = np.array([[3.0, 0.0, 1.0]])
    left = cam.project(base + [0, 0.5, 0])[0]
    up = cam.project(base + [0, 0, 0.5])[0]
    centre = cam.project(base)[0]
    assert left[0] < centre[0]
    assert up[1] < centre[1]
    # a point behind the camera does not project
    assert np.isnan(cam.project(np.array([[-1.0, 0.0, 1.2]]))).all()
    # the origin is on the floor below the camera
    np.testing.assert_allclose(cam.camera_to_robot(np.zeros((1, 3)))[0], [0, 0, 1.2])


def test_dict_round_trip_and_errors():
    d = DEFAULT_CAMERA.to_dict()
    assert all(isinstance(v, (int, float)) for v in d.values())
    assert CameraModel.from_dict(d) == DEFAULT_CAMERA
    broken = dict(d)
    del broken["fy"]
    with pytest.raises(ValueError, match="fy"):
        CameraModel.from_dict(broken)
    with pytest.raises(ValueError, match="width"):
        CameraModel.from_dict({**d, "width": 640.5})
    with pytest.raises(ValueError, match="height_m"):
        CameraModel.from_dict({**d, "height_m": "high"})
    with pytest.raises(ValueError, match="pitch"):
        CameraModel.from_dict({**d, "pitch_rad": 2.0})


def test_ray_relative_convention():
    # straight ahead: facing the camera = facing -x; facing image-right = facing -y (robot right)
    assert world_from_ray_relative(0.0, 0.0) == pytest.approx(-math.pi)
    assert world_from_ray_relative(math.pi / 2, 0.0) == pytest.approx(-math.pi / 2)
    assert world_from_ray_relative(-math.pi / 2, 0.0) == pytest.approx(math.pi / 2)
    # a person 45 deg to the left facing the camera faces back along the ray
    b = bearing(2.0, 2.0)
    assert angular_error(world_from_ray_relative(0.0, b), math.radians(-135)) < 1e-9
    rng = np.random.default_rng(1)
    theta = rng.uniform(-math.pi, math.pi, 100)
    bearings = rng.uniform(-1, 1, 100)
    back = world_from_ray_relative(ray_relative_from_world(theta, bearings), bearings)
    assert angular_error(back, theta).max() < 1e-9


def test_scaled_camera_keeps_rays():
    half = DEFAULT_CAMERA.scaled(0.5)
    assert (half.width, half.height) == (320, 240)
    p = np.array([[3.0, 0.4, 1.0]])
    np.testing.assert_allclose((half.project(p) + 0.5) * 2 - 0.5, DEFAULT_CAMERA.project(p), atol=1e-9)
