"""Camera frame C -> inertial frame I (Eq.PointCloud.3-4) and camera orientation helpers.

The camera frame C is the RealSense optical frame: z_C along the optical axis (forward), x_C to
the right of the image, y_C down. ``R_IC`` is the paper's R_C^I, ``p_IC`` its p_c^I.
Imports numpy only.
"""

from __future__ import annotations

import numpy as np


def points_to_inertial(points_C: np.ndarray, p_IC: np.ndarray, R_IC: np.ndarray) -> np.ndarray:
    """Eq.PointCloud.3: p^I = p_c^I + R_C^I p^C. points_C (N, 3) or (3,) in C -> same shape in I."""
    P = np.asarray(points_C, dtype=float)
    return np.asarray(p_IC, dtype=float) + P @ np.asarray(R_IC, dtype=float).T


def vectors_to_inertial(vectors_C: np.ndarray, R_IC: np.ndarray) -> np.ndarray:
    """Eq.PointCloud.4: n^I = R_C^I n^C (normals, directions). (N, 3) or (3,) in C -> in I."""
    return np.asarray(vectors_C, dtype=float) @ np.asarray(R_IC, dtype=float).T


def points_to_camera(points_I: np.ndarray, p_IC: np.ndarray, R_IC: np.ndarray) -> np.ndarray:
    """Inverse of Eq.PointCloud.3: p^C = R_C^I^T (p^I - p_c^I)."""
    return (np.asarray(points_I, dtype=float) - np.asarray(p_IC, dtype=float)) @ np.asarray(R_IC, dtype=float)


def look_at(p_IC: np.ndarray, target_I: np.ndarray, up_I: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """R_IC of a camera at p_IC (3,) whose optical axis z_C points at target_I (3,), with the
    image's up direction (-y_C) as close to ``up_I`` as possible. Returns (3, 3)."""
    z = np.asarray(target_I, dtype=float) - np.asarray(p_IC, dtype=float)
    n = np.linalg.norm(z)
    if n < 1e-12:
        raise ValueError("camera position and target coincide")
    z /= n
    up = np.asarray(up_I, dtype=float)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:  # looking along up: any right vector
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)
