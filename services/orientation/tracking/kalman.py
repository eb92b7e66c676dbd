"""A constant-velocity Kalman filter on the floor plane, for a stack of tracks at once.

State per track: ``[x, y, vx, vy]`` (m, m/s); the measurement is the position ``[x, y]``. Every
function takes the states of all live tracks as one ``(n, 4)`` array and their covariances as one
``(n, 4, 4)`` array, so that a frame costs a few batched numpy calls whatever the number of people
(a Python loop over 200 tracks would cost more than the whole frame budget).

The velocity is driven by white-noise acceleration of spectral density ``q`` (m^2/s^3): over a step
of ``dt`` seconds each axis gains the covariance ``q * [[dt^3/3, dt^2/2], [dt^2/2, dt]]`` (the
exact discretisation of the continuous model, so that two steps of dt/2 add up to one of dt).
"""

from __future__ import annotations

import numpy as np

STATE_DIM = 4
POSITION = slice(0, 2)


def transition(dt: float) -> np.ndarray:
    """The (4, 4) constant-velocity transition over ``dt`` seconds."""
    f = np.eye(STATE_DIM)
    f[0, 2] = f[1, 3] = dt
    return f


def process_noise(dt: float, acceleration_psd: float) -> np.ndarray:
    """The (4, 4) covariance the white-noise acceleration adds over ``dt`` seconds."""
    q = np.zeros((STATE_DIM, STATE_DIM))
    for p, v in ((0, 2), (1, 3)):
        q[p, p] = dt**3 / 3.0
        q[p, v] = q[v, p] = dt**2 / 2.0
        q[v, v] = dt
    return q * acceleration_psd


def initial_state(
    positions: np.ndarray, position_std_m: float | np.ndarray, velocity_std_mps: float
) -> tuple[np.ndarray, np.ndarray]:
    """States and covariances of tracks born at ``positions`` (m, 2) with unknown (zero-mean) velocity
    (``position_std_m``: one for all, or one per track)."""
    n = len(positions)
    x = np.zeros((n, STATE_DIM))
    x[:, POSITION] = positions
    p = np.zeros((n, STATE_DIM, STATE_DIM))
    p[:, 0, 0] = p[:, 1, 1] = position_std_m**2
    p[:, 2, 2] = p[:, 3, 3] = velocity_std_mps**2
    return x, p


def predict(x: np.ndarray, p: np.ndarray, dt: float, acceleration_psd: float) -> tuple[np.ndarray, np.ndarray]:
    """States and covariances moved ``dt`` seconds ahead (new arrays; the inputs are not changed)."""
    f = transition(dt)
    return x @ f.T, f @ p @ f.T + process_noise(dt, acceleration_psd)


def cap_uncertainty(p: np.ndarray, max_position_var: float, max_velocity_var: float) -> np.ndarray:
    """Covariances whose position and velocity variances are scaled down to at most the caps.

    A track that coasts for many seconds (out of view) would otherwise grow a covariance so wide
    that its gate takes anyone nearby and the ``ln det S`` term, not the distance, decides between
    two such tracks. Each covariance is congruence-scaled, ``D P D`` with ``D`` diagonal (one factor
    for the position block, one for the velocity block), so it stays symmetric positive definite and
    keeps its correlations. ``p`` is (n, 4, 4); returns a new array.
    """
    pos = np.maximum(p[:, 0, 0], p[:, 1, 1])
    vel = np.maximum(p[:, 2, 2], p[:, 3, 3])
    sp = np.sqrt(np.minimum(1.0, max_position_var / np.maximum(pos, 1e-300)))
    sv = np.sqrt(np.minimum(1.0, max_velocity_var / np.maximum(vel, 1e-300)))
    d = np.stack([sp, sp, sv, sv], axis=1)  # (n, 4)
    out: np.ndarray = p * d[:, :, None] * d[:, None, :]
    return out


def _per_track(measurement_var: float | np.ndarray) -> float | np.ndarray:
    """A scalar variance, or one per track (n,) shaped to broadcast over (n, k, k) matrices."""
    return measurement_var if np.ndim(measurement_var) == 0 else np.asarray(measurement_var)[:, None, None]


def innovation_covariance(p: np.ndarray, measurement_var: float | np.ndarray) -> np.ndarray:
    """(n, 2, 2) covariance of each track's predicted measurement: H P H^T + R (R = variance * I,
    one variance for all or one per track)."""
    out: np.ndarray = p[:, POSITION, POSITION] + _per_track(measurement_var) * np.eye(2)
    return out


def update(x: np.ndarray, p: np.ndarray, z: np.ndarray, measurement_var: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """States and covariances corrected by position measurements ``z`` (n, 2), one per track
    (``measurement_var``: one variance per axis for all, or one per track).

    The covariance uses the Joseph form, which stays symmetric and positive definite under
    rounding (the short form ``(I - K H) P`` drifts over thousands of frames of a standing person).
    """
    s = innovation_covariance(p, measurement_var)
    k = p[:, :, POSITION] @ np.linalg.inv(s)  # (n, 4, 2)
    residual = z - x[:, POSITION]
    x_new = x + np.einsum("nij,nj->ni", k, residual)
    i_kh = np.broadcast_to(np.eye(STATE_DIM), p.shape).copy()
    i_kh[:, :, POSITION] -= k
    p_new = i_kh @ p @ np.swapaxes(i_kh, 1, 2) + _per_track(measurement_var) * (k @ np.swapaxes(k, 1, 2))
    return x_new, p_new
