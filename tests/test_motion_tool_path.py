"""motion.tool_path without ROS: the TCP's world pose at each point of a joint path is the C++
core's TCP pose carried into the world frame; a planned path's way starts where the arm stands
and goes down to its block pointing down; malformed paths are refused."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter import block_classes, frames, ur5_motion, world
from ur5_block_sorter.motion import planning, tool_path


def test_each_point_is_the_cores_tcp_pose_in_the_world_frame():
    rng = np.random.default_rng(3)
    q = np.array(world.HOME_Q_RAD) + rng.uniform(-0.3, 0.3, (5, 6))
    way = tool_path.tool_path_world(np.c_[q, np.zeros((5, 2))], np.arange(5) * 0.5)
    assert way.times_s.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    for qi, p, quat in zip(q, way.positions_m, way.quaternions_xyzw):
        p_base, quat_base = ur5_motion.tool_pose(qi)
        assert np.allclose(p, frames.base_to_world(np.asarray(p_base)))
        r_world = frames.rotation_from_quaternion(*quat)
        assert np.allclose(r_world, frames.WORLD_T_BASE[:3, :3] @ frames.rotation_from_quaternion(*quat_base))


def test_a_planned_path_starts_at_the_arm_and_reaches_its_block_pointing_down():
    name = "X1-Y2-Z2"
    target = (0.3, 0.55, block_classes.block_class(name).rest_centre_z_m)
    path = planning.plan_for_world_pose(list(world.HOME_Q_RAD), [0.0, 0.0], target,
                                        frames.yaw_to_quaternion(0.3), name)
    way = tool_path.tool_path_world(np.asarray(path.positions), np.asarray(path.times))
    assert len(way.positions_m) == len(path.times)
    start, _ = ur5_motion.tool_pose(np.asarray(path.positions)[0, :6])
    assert np.allclose(way.positions_m[0], frames.base_to_world(np.asarray(start)))
    lowest = int(np.argmin(way.positions_m[:len(way.positions_m) // 2, 2]))   # the grasp, before the slot
    assert np.linalg.norm(way.positions_m[lowest, :2] - target[:2]) < 0.005
    tool_z = frames.rotation_from_quaternion(*way.quaternions_xyzw[lowest])[:, 2]
    assert tool_z[2] < -0.99                                    # the tool points down at the grasp


@pytest.mark.parametrize("positions, times", [(np.zeros((3, 5)), [0, 1, 2]), (np.zeros((3, 8)), [0, 1]),
                                              (np.zeros(8), [0])])
def test_a_malformed_path_is_refused_saying_what_it_got(positions, times):
    with pytest.raises(ValueError, match="N x >= 6 positions and N times"):
        tool_path.tool_path_world(positions, times)
