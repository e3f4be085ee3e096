"""Batched constant-velocity Kalman filter and the PDA (probabilistic data association) update.

State (T, 9) float64 ``[x, y, z, l, w, h, yaw, vx, vy]`` in the z-up ground frame (metres,
radians, m/s); covariance (T, 9, 9). The paper's (x, y, z, l, h, w, theta, vx, vz) in its y-down
camera frame is the same state. The 3D measurement is the box ``[x, y, z, l, w, h, yaw]``.
"""

from __future__ import annotations

import numpy as np

from tracking.config import KalmanConfig
from tracking.geometry.transforms import FloatArray, wrap_angle

STATE_DIM = 9
MEAS3D_DIM = 7
YAW = 6
H3D = np.eye(MEAS3D_DIM, STATE_DIM)


def transition(dt: float) -> FloatArray:
    """(9, 9) constant-velocity transition over ``dt`` seconds (x += vx dt, y += vy dt)."""
    F = np.eye(STATE_DIM)
    F[0, 7] = dt
    F[1, 8] = dt
    return F


def process_noise(cfg: KalmanConfig, steps: float) -> FloatArray:
    """(9, 9) diagonal process noise for ``steps`` frame periods."""
    return np.diag(np.square(cfg.process_std)) * steps


def initial_state(boxes: FloatArray, cfg: KalmanConfig) -> tuple[FloatArray, FloatArray]:
    """New tracks from (N, 7) boxes: zero velocity, diagonal covariance from ``init_std``."""
    n = len(boxes)
    x = np.zeros((n, STATE_DIM))
    x[:, :MEAS3D_DIM] = boxes
    P = np.broadcast_to(np.diag(np.square(cfg.init_std)), (n, STATE_DIM, STATE_DIM)).copy()
    return x, P


def predict(
    x: FloatArray, P: FloatArray, F: FloatArray, Q: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """x' = F x, P' = F P F^T + Q for all T tracks."""
    return x @ F.T, F @ P @ F.T + Q


def innovation_3d(z: FloatArray, x: FloatArray, heading_flip: bool) -> FloatArray:
    """(E, 7) residuals z - H x of paired boxes (E, 7) and states (E, 9); yaw wrapped.

    With ``heading_flip`` a yaw residual beyond +-pi/2 is read as the detector reporting the
    opposite heading, so the residual is taken to the flipped box (within +-pi/2).
    """
    nu = z - x[:, :MEAS3D_DIM]
    d = wrap_angle(nu[:, YAW])
    if heading_flip:
        d = np.where(d > np.pi / 2, d - np.pi, np.where(d < -np.pi / 2, d + np.pi, d))
    nu[:, YAW] = d
    return nu


def pda_update(
    x: FloatArray,
    P: FloatArray,
    H: FloatArray | None,
    R: FloatArray,
    innov: FloatArray,
    pair_track: np.ndarray,
    beta: FloatArray,
    beta0: FloatArray,
    s_inv: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """PDA update of T tracks with E weighted measurements.

    x (T, 9), P (T, 9, 9); H (T, Dz, 9) measurement Jacobian at x, or None for the 3D box
    measurement ``H3D`` (then ``s_inv`` (T, 7, 7), the inverse innovation covariance, may be
    passed to skip its inversion); R (Dz, Dz) noise; innov (E, Dz) residuals z_e - h(x_t) with
    t = pair_track[e]; beta (E,) association probabilities; beta0 (T,) probability that none of
    the track's measurements is its own. Returns the updated (x, P). With one measurement and
    beta = 1 this is the Kalman update.
    """
    T = len(x)
    E = len(innov)
    S_inv: FloatArray
    if H is None:
        PHt = P[:, :, :MEAS3D_DIM]
        if s_inv is None:
            S_inv = np.asarray(np.linalg.inv(P[:, :MEAS3D_DIM, :MEAS3D_DIM] + R), np.float64)
        else:
            S_inv = s_inv
    else:
        PHt = P @ H.transpose(0, 2, 1)
        S_inv = np.asarray(np.linalg.inv(H @ PHt + R), np.float64)
    K = PHt @ S_inv
    W = np.zeros((T, E))
    W[pair_track, np.arange(E)] = beta
    nu_bar = W @ innov
    dz = innov.shape[1]
    outer = (innov[:, :, None] * innov[:, None, :]).reshape(E, dz * dz)
    spread = (W @ outer).reshape(T, dz, dz) - nu_bar[:, :, None] * nu_bar[:, None, :]
    x_new = x + (K @ nu_bar[:, :, None])[:, :, 0]
    Kt = K.transpose(0, 2, 1)
    # K S K^T = K (P H^T)^T
    KSK = K @ PHt.transpose(0, 2, 1)
    b0 = beta0[:, None, None]
    P_new = P - (1.0 - b0) * KSK + K @ spread @ Kt
    P_new = 0.5 * (P_new + P_new.transpose(0, 2, 1))
    if x_new.shape[1] == STATE_DIM:  # the 3D box state; the 2D pixel variant has no angle
        x_new[:, YAW] = wrap_angle(x_new[:, YAW])
    return x_new, P_new


def motion_yaw(yaw: FloatArray, velocity: FloatArray, min_speed: float) -> FloatArray:
    """(k,) yaw where each of k tracks moves at ``min_speed`` m/s or more: the direction
    atan2(vy, vx) of its ground velocity (k, 2) [vx, vy]; elsewhere its ``yaw`` (k,) as given.
    Radians in the tracker's z-up ground frame, wrapped to [-pi, pi)."""
    vx, vy = velocity[:, 0], velocity[:, 1]
    moving = np.hypot(vx, vy) >= min_speed
    return np.where(moving, wrap_angle(np.arctan2(vy, vx)), yaw)
