"""The synthetic RGB-D renderer: determinism, label consistency, geometry, sensor model."""

import math

import numpy as np

from common.camera import DEFAULT_CAMERA, ray_relative_from_world
from common.synthetic import SceneActor, render, synthetic_scene
from common.synthetic.layout import sample_layout


def test_deterministic_per_seed():
    a, b, c = synthetic_scene(7), synthetic_scene(7), synthetic_scene(8)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth_mm, b.depth_mm)
    assert a.boxes == b.boxes and a.groups == b.groups
    assert not np.array_equal(a.depth_mm, c.depth_mm)


def test_types_and_labels():
    for seed in range(3):
        f = synthetic_scene(seed)
        assert f.rgb.shape == (480, 640, 3) and f.rgb.dtype == np.uint8
        assert f.depth_mm.shape == (480, 640) and f.depth_mm.dtype == np.uint16
        valid = f.depth_mm[f.depth_mm > 0]
        assert valid.min() >= 500 and valid.max() <= 8000 + 500  # range gate before noise, mm
        ids = {a.id for a in f.actors}
        assert set(f.boxes) <= ids and f.boxes
        for x0, y0, x1, y1 in f.boxes.values():
            assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480
        for g in f.groups:
            assert len(g) >= 2 and set(g) <= set(f.boxes)
            assert len({next(a.group for a in f.actors if a.id == m) for m in g}) == 1
        frame = f.scene_frame()
        assert frame.ids == [a.id for a in f.actors if a.id in f.boxes]


def test_f_formation_members_face_the_o_space():
    rng = np.random.default_rng(3)
    for _ in range(10):
        actors = sample_layout(rng, n_groups=(2, 2), n_singletons=(0, 0), n_walkers=(0, 0))
        groups = {}
        for a in actors:
            groups.setdefault(a.group, []).append(a)
        assert groups and None not in groups
        for members in groups.values():
            assert len(members) >= 2
            centre = members[0].o_space
            for a in members:
                assert a.o_space == centre
                to_centre = math.atan2(centre[1] - a.y, centre[0] - a.x)
                err = abs(math.remainder(a.theta - to_centre, 2 * math.pi))
                assert err < math.radians(40)  # facing noise is 10 deg (sd)


def test_depth_matches_geometry_without_noise():
    actor = SceneActor("p0", x=3.0, y=0.5, theta=1.0, height_m=1.8)
    f = render([actor], DEFAULT_CAMERA, noise=False)
    x0, y0, x1, y1 = f.boxes["p0"]
    # the person is 1.8 m tall: the box height matches the projection of head and feet
    top, foot = DEFAULT_CAMERA.project(np.array([[3.0, 0.5, 1.8], [3.0, 0.5, 0.0]]))
    assert abs(y0 - top[1]) < 12 and abs(y1 - foot[1]) < 12
    # torso depth ~ distance along the optical axis (camera z) minus the body's half depth
    core = f.depth_mm[int(y0 + 0.3 * (y1 - y0)), int((x0 + x1) / 2)] / 1000.0
    cam_z = DEFAULT_CAMERA.robot_to_camera(np.array([[3.0, 0.5, 1.1]]))[0, 2]
    assert cam_z - 0.3 < core < cam_z + 0.05


def test_sensor_noise_grows_with_distance_and_makes_holes():
    near = SceneActor("p0", x=1.5, y=0.0, theta=math.pi)
    far = SceneActor("p1", x=6.0, y=0.0, theta=math.pi)

    def spread(actor):
        clean = render([actor], DEFAULT_CAMERA, noise=False).depth_mm.astype(float)
        noisy = render([actor], DEFAULT_CAMERA, np.random.default_rng(1)).depth_mm.astype(float)
        body = (clean > 0) & (np.abs(clean - actor.x * 1000) < 600)
        both = body & (noisy > 0)
        return np.std(noisy[both] - clean[both]), np.mean(noisy[body] == 0)

    s_near, holes_near = spread(near)
    s_far, _ = spread(far)
    assert s_far > 5 * s_near
    assert 0.005 < holes_near < 0.4  # edge dropouts, salt and random hole blobs


def test_half_resolution_render_is_consistent():
    full = synthetic_scene(4)
    half = synthetic_scene(4, scale=0.5)
    assert half.depth_mm.shape == full.depth_mm.shape
    for pid, box in full.boxes.items():
        if pid in half.boxes:
            assert max(abs(a - b) for a, b in zip(box, half.boxes[pid])) <= 3


def test_ray_relative_label_of_a_person_facing_the_camera():
    # body turned to face the camera along the ray: ray-relative 0
    a = SceneActor("p0", x=3.0, y=3.0, theta=math.atan2(-3.0, -3.0))
    assert abs(ray_relative_from_world(a.theta, math.atan2(a.y, a.x))) < 1e-9


def test_labels_are_consistent():
    f = synthetic_scene(9)
    labels = f.labels()
    assert set(labels) == set(f.boxes)
    for pid, lab in labels.items():
        a = next(a for a in f.actors if a.id == pid)
        assert lab["box"] == f.boxes[pid] and lab["group"] == a.group
        # the body centre projects inside the box
        u, v = f.camera.project(np.array([lab["centre"]]))[0]
        x0, y0, x1, y1 = lab["box"]
        assert x0 - 5 <= u <= x1 + 5 and y0 - 5 <= v <= y1 + 5


def test_unknown_scene_option_is_named():
    import pytest

    with pytest.raises(ValueError, match="colour"):
        synthetic_scene(1, colour="red")
    few = synthetic_scene(1, n_groups=(0, 0), n_singletons=(1, 1), n_walkers=(0, 0), furniture=(0, 0), walls=False)
    assert len(few.actors) == 1 and few.groups == [] and not few.props.walls
