"""The fixed frames of the world, in one place that every node uses.

World frame = table frame, z up, metres (SPEC.md). The UR5 base hangs above the table
with z pointing down; `world_T_base` comes from the C++ core (`ur5_motion.world_T_base`)
so that Python and C++ can never disagree. The ZED left camera's optical frame is
x right, y down, z forward: p_world = R p_cam + t.
"""
from __future__ import annotations

import math

import numpy as np

from ur5_block_sorter import ur5_motion

#: 4x4 world <- base (metres); p_world = WORLD_T_BASE @ [p_base, 1].
WORLD_T_BASE: np.ndarray = np.array(ur5_motion.world_T_base())
#: 4x4 base <- world, the exact inverse of WORLD_T_BASE.
BASE_T_WORLD: np.ndarray = np.array(ur5_motion.base_T_world())

#: Rotation camera optical frame -> world (SPEC.md).
WORLD_R_CAMERA: np.ndarray = np.array(
    [[0.0, -0.49948, 0.86632], [-1.0, 0.0, 0.0], [0.0, -0.86632, -0.49948]]
)
# The rounded R of the course is orthonormal only to 1e-5; invert it exactly.
_CAMERA_R_WORLD: np.ndarray = np.linalg.inv(WORLD_R_CAMERA)

#: Position of the camera's optical centre in the world frame (metres).
WORLD_P_CAMERA: np.ndarray = np.array([-0.4, 0.59, 1.4])
#: Horizontal field of view of the ZED 2 left camera (radians) at 1920 x 1080.
CAMERA_HFOV_RAD: float = 1.7633


def _as_points(p: np.ndarray) -> np.ndarray:
    arr = np.asarray(p, dtype=float)
    if arr.shape[-1] != 3:
        raise ValueError(f"points must have 3 coordinates in the last axis, got shape {arr.shape}")
    return arr


def world_to_base(p_world: np.ndarray) -> np.ndarray:
    """Point(s) (..., 3) in metres from the world frame to the UR5 base frame."""
    p = _as_points(p_world)
    return p @ BASE_T_WORLD[:3, :3].T + BASE_T_WORLD[:3, 3]


def base_to_world(p_base: np.ndarray) -> np.ndarray:
    """Point(s) (..., 3) in metres from the UR5 base frame to the world frame."""
    p = _as_points(p_base)
    return p @ WORLD_T_BASE[:3, :3].T + WORLD_T_BASE[:3, 3]


def rotation_world_to_base(world_R: np.ndarray) -> np.ndarray:
    """A 3x3 orientation expressed in the world frame, re-expressed in the base frame."""
    return BASE_T_WORLD[:3, :3] @ np.asarray(world_R, dtype=float)


def camera_to_world(p_cam: np.ndarray) -> np.ndarray:
    """Point(s) (..., 3) in metres from the camera optical frame to the world frame."""
    p = _as_points(p_cam)
    return p @ WORLD_R_CAMERA.T + WORLD_P_CAMERA


def world_to_camera(p_world: np.ndarray) -> np.ndarray:
    """Point(s) (..., 3) in metres from the world frame to the camera optical frame."""
    p = _as_points(p_world)
    return (p - WORLD_P_CAMERA) @ _CAMERA_R_WORLD.T


def camera_focal_px(width_px: int) -> float:
    """Focal length in pixels of the camera rendered `width_px` wide (square pixels)."""
    return (width_px / 2.0) / math.tan(CAMERA_HFOV_RAD / 2.0)


def yaw_to_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by `yaw_rad` about world z."""
    return (0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0))


def rotation_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    """3 x 3 rotation matrix of a unit quaternion (x, y, z, w)."""
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def quaternion_from_rotation(r: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a 3 x 3 rotation matrix (Shepperd's method: the largest
    of w, x, y, z is found first, so that no division is by a small number)."""
    r = np.asarray(r, dtype=float)
    tr = float(np.trace(r))
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        v = np.zeros(3)
        v[i] = 0.25 * s
        v[j] = (r[j, i] + r[i, j]) / s
        v[k] = (r[k, i] + r[i, k]) / s
        w = (r[k, j] - r[j, k]) / s
        x, y, z = v
    return float(x), float(y), float(z), float(w)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (radians, about z) of a quaternion (x, y, z, w); exact for rotations about z."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
