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


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (radians, about z) of a quaternion (x, y, z, w); exact for rotations about z."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
