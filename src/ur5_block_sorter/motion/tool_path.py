"""The TCP's way through a planned path, in the world frame: what a viewer draws of a plan
(the movement node's movement/tool_path). Pure: no ROS here.

The TCP is the tool's centre point between the pads (the flange plus the tool's length along
its z), as the planner tracks it; the world frame is the table's (z up, metres)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import frames
from ur5_block_sorter.motion import planning

#: Arm joints at the start of each row of a path's positions (the fingers follow).
ARM_JOINTS = 6


@dataclass(frozen=True)
class ToolPath:
    """times_s (N,): from the path's start; positions_m (N, 3) and quaternions_xyzw (N, 4): the
    TCP's pose in the world frame at each point of the path."""

    times_s: np.ndarray
    positions_m: np.ndarray
    quaternions_xyzw: np.ndarray


def tool_path_world(positions: np.ndarray, times_s: np.ndarray, model=None) -> ToolPath:
    """The TCP's world poses along a joint path (positions: N rows of at least the 6 arm joints
    in radians; times_s: N times from the start). ValueError for rows of fewer joints or
    lengths that differ."""
    q = np.asarray(positions, dtype=float)
    t = np.asarray(times_s, dtype=float)
    if q.ndim != 2 or q.shape[1] < ARM_JOINTS or len(q) != len(t):
        raise ValueError(f"a joint path of N x >= {ARM_JOINTS} positions and N times is needed; "
                         f"got positions {q.shape}, times {t.shape}")
    pos_base, quat_base = planning.tcp_poses(q[:, :ARM_JOINTS], model)
    pos_world = frames.base_to_world(pos_base)
    world_r_base = frames.WORLD_T_BASE[:3, :3]
    quat_world = np.array([frames.quaternion_from_rotation(world_r_base @ frames.rotation_from_quaternion(*qb))
                           for qb in quat_base]).reshape(len(q), 4)
    return ToolPath(t.copy(), pos_world.reshape(len(q), 3), quat_world)
