"""Rigid transforms.

Conventions (one for the whole package): world frame z up with the table top at z = 0;
camera frame OpenCV (x right, y down, z forward). A pose ``T_a_b`` is a (4, 4) float
matrix with ``p_a = T_a_b @ p_b``.
"""

from __future__ import annotations

import numpy as np

from fusebot.validation import InputError


def check_pose(T: np.ndarray, name: str = "pose") -> np.ndarray:
    """Return ``T`` as a (4, 4) float array; raise ``ValueError`` naming ``name`` if it is not
    a finite rigid transform."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise InputError(f"{name}: expected shape (4, 4), got {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InputError(f"{name}: contains NaN or inf")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise InputError(f"{name}: not a rigid transform (rotation not orthonormal)")
    return T


def pose_look_down(position_m: np.ndarray, yaw_rad: float = 0.0) -> np.ndarray:
    """Camera pose ``T_world_cam`` at ``position_m`` (3,) looking straight down (-z world).

    With ``yaw_rad = 0`` the image x axis points along world +x and image y along world -y.
    """
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    x_cam = np.array([c, s, 0.0])
    z_cam = np.array([0.0, 0.0, -1.0])
    y_cam = np.cross(z_cam, x_cam)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x_cam, y_cam, z_cam])
    T[:3, 3] = np.asarray(position_m, dtype=float)
    return T
