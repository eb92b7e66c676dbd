"""The camera model and every frame and angle convention, written once.

Frames
------
* **Robot frame**: x forward, y left, z up, metres; origin on the floor directly below the camera.
* **Camera frame** (OpenCV): x right, y down, z along the optical axis. The camera sits at height
  ``height_m`` above the origin, with no roll and no yaw; it is tilted by ``pitch_rad`` about the
  robot's y axis (positive = looking down).
* **Depth images** store the z coordinate in the camera frame (Kinect convention, not the range
  along the ray), in millimetres, 0 = no reading.

Angles
------
* **World/robot orientation** ``theta``: radians, counter-clockwise from +x (atan2 convention),
  the direction a person's body faces. Same as ``common.scene.Person.theta``.
* **Bearing** of a point: ``atan2(y, x)`` of its floor position in the robot frame (0 = straight
  ahead, positive = to the left, i.e. image-left).
* **Ray-relative orientation** ``phi`` (NICR RGB-D orientation data set convention): 0 = facing the
  camera, +pi/2 = facing image-right, pi = back to the camera, -pi/2 (= 270 deg) = facing
  image-left. It is what a crop shows, independent of where in the image the person stands.
  ``theta = bearing + pi + phi`` (see ``world_from_ray_relative``): facing the camera means facing
  back along the ray; facing image-right means turning towards the robot's -y side.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from common.angles import angle_difference, wrap_angle


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera (intrinsics) mounted at ``height_m`` with downward ``pitch_rad``.

    Args:
        fx, fy, cx, cy: intrinsics in pixels (OpenCV: pixel centres at integer coordinates).
        width, height: image size in pixels.
        height_m: optical centre height above the floor, metres.
        pitch_rad: tilt of the optical axis below the horizontal, radians (positive = down).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    height_m: float
    pitch_rad: float

    def __post_init__(self) -> None:
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"camera focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if not (self.width > 0 and self.height > 0):
            raise ValueError(f"camera image size must be positive, got {self.width}x{self.height}")
        if not (self.height_m > 0):
            raise ValueError(f"camera height_m must be positive, got {self.height_m}")
        if not (-math.pi / 2 < self.pitch_rad < math.pi / 2):
            raise ValueError(f"camera pitch_rad must be within (-pi/2, pi/2), got {self.pitch_rad}")

    # -- pose ---------------------------------------------------------------------------------
    @property
    def rotation(self) -> np.ndarray:
        """Camera-to-robot rotation, shape (3, 3): columns are the camera's x, y, z axes in robot
        coordinates (``p_robot = R @ p_cam + t``)."""
        c, s = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        right = (0.0, -1.0, 0.0)
        down = (-s, 0.0, -c)
        forward = (c, 0.0, -s)
        return np.array([right, down, forward], dtype=np.float64).T

    @property
    def translation(self) -> np.ndarray:
        """Optical centre in the robot frame, shape (3,)."""
        return np.array([0.0, 0.0, self.height_m])

    def robot_to_camera(self, points_robot: np.ndarray) -> np.ndarray:
        """Robot-frame points (n, 3) -> camera-frame points (n, 3)."""
        p = np.asarray(points_robot, dtype=np.float64).reshape(-1, 3)
        return (p - self.translation) @ self.rotation

    def camera_to_robot(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (n, 3) -> robot-frame points (n, 3)."""
        p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        return p @ self.rotation.T + self.translation

    # -- projection ---------------------------------------------------------------------------
    def project(self, points_robot: np.ndarray) -> np.ndarray:
        """Robot-frame points (n, 3) -> pixel coordinates (n, 2) as (u, v); points behind the
        camera get NaN."""
        pc = self.robot_to_camera(points_robot)
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.fx * pc[:, 0] / z + self.cx
            v = self.fy * pc[:, 1] / z + self.cy
        behind = z <= 1e-9
        u[behind] = np.nan
        v[behind] = np.nan
        return np.stack([u, v], axis=1)

    def backproject(self, u: np.ndarray | float, v: np.ndarray | float, depth_m: np.ndarray | float) -> np.ndarray:
        """Pixels (u, v) with depth (camera z, metres) -> robot-frame points (n, 3)."""
        u = np.asarray(u, dtype=np.float64).reshape(-1)
        v = np.asarray(v, dtype=np.float64).reshape(-1)
        z = np.asarray(depth_m, dtype=np.float64).reshape(-1)
        if not (u.shape == v.shape == z.shape):
            raise ValueError(f"backproject: u, v, depth_m must have the same length, got {u.shape}, {v.shape}, {z.shape}")
        pc = np.stack([(u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z], axis=1)
        return self.camera_to_robot(pc)

    def pixel_rays(self, us: np.ndarray, vs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised image coordinates for a separable pixel grid: (xn (W,), yn (H,)) so that the
        camera-frame ray of pixel (v_j, u_i) is (xn[i], yn[j], 1) and depth = the ray parameter."""
        return (np.asarray(us, dtype=np.float64) - self.cx) / self.fx, (np.asarray(vs, dtype=np.float64) - self.cy) / self.fy

    def scaled(self, factor: float) -> CameraModel:
        """The same camera at another resolution (``factor`` 0.5 = half width and height)."""
        return CameraModel(
            fx=self.fx * factor,
            fy=self.fy * factor,
            cx=(self.cx + 0.5) * factor - 0.5,
            cy=(self.cy + 0.5) * factor - 0.5,
            width=int(round(self.width * factor)),
            height=int(round(self.height * factor)),
            height_m=self.height_m,
            pitch_rad=self.pitch_rad,
        )

    # -- messages -----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("fx", "fy", "cx", "cy", "height_m", "pitch_rad"):
            d[k] = float(d[k])
        d["width"] = int(d["width"])
        d["height"] = int(d["height"])
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> CameraModel:
        """Inverse of ``to_dict``; ``ValueError`` names a missing or malformed field."""
        if not isinstance(d, Mapping):
            raise ValueError(f"camera: expected a mapping, got {type(d).__name__}")
        fields = {
            "fx": float,
            "fy": float,
            "cx": float,
            "cy": float,
            "width": int,
            "height": int,
            "height_m": float,
            "pitch_rad": float,
        }
        values: dict[str, Any] = {}
        for name, kind in fields.items():
            if name not in d:
                raise ValueError(f"camera: missing field '{name}'")
            raw = d[name]
            if isinstance(raw, bool) or not isinstance(raw, (int, float)):
                raise ValueError(f"camera: field '{name}' must be a number, got {raw!r}")
            if kind is int and float(raw) != int(raw):
                raise ValueError(f"camera: field '{name}' must be an integer, got {raw!r}")
            if not math.isfinite(float(raw)):
                raise ValueError(f"camera: field '{name}' must be finite, got {raw!r}")
            values[name] = kind(raw)
        return cls(**values)


#: The Kinect-like camera used by the synthetic scenes and the demo source.
DEFAULT_CAMERA = CameraModel(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=640, height=480, height_m=1.2, pitch_rad=0.1)


# -- angle conventions --------------------------------------------------------------------------
def bearing(x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray | float:
    """Bearing of floor point(s) (x, y) in the robot frame, radians, CCW from +x."""
    return np.arctan2(y, x)


def world_from_ray_relative(phi: np.ndarray | float, ray_bearing: np.ndarray | float) -> np.ndarray | float:
    """Robot-frame orientation from the ray-relative one (NICR convention), wrapped to [-pi, pi)."""
    return wrap_angle(np.asarray(ray_bearing) + math.pi + np.asarray(phi))


def ray_relative_from_world(theta: np.ndarray | float, ray_bearing: np.ndarray | float) -> np.ndarray | float:
    """Ray-relative orientation (NICR convention) from the robot-frame one, wrapped to [-pi, pi)."""
    return wrap_angle(np.asarray(theta) - np.asarray(ray_bearing) - math.pi)


def angular_error(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Absolute angular difference in radians, in [0, pi]."""
    return np.abs(angle_difference(a, b))
