"""sim.trajectory: the simulated arm follows a joint trajectory on its own clock; a planned path
sent whole stands its block in its slot, and bad trajectories are refused saying why."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes, frames
from ur5_block_sorter.evaluation import TruePose, judge_block
from ur5_block_sorter.motion import planning
from ur5_block_sorter.sim.trajectory import MAX_POINTS, TrajectoryError, make_trajectory


def _ok(row):
    return row


def test_points_are_interpolated_from_the_start_and_held_after_the_end():
    start = np.zeros(8)
    traj = make_trajectory(start, [np.full(8, 1.0), np.full(8, 3.0)], [1.0, 2.0], _ok)
    np.testing.assert_allclose(traj.at(0.0), start)
    np.testing.assert_allclose(traj.at(0.5), np.full(8, 0.5))
    np.testing.assert_allclose(traj.at(1.5), np.full(8, 2.0))
    np.testing.assert_allclose(traj.at(9.0), np.full(8, 3.0))
    assert traj.end_s == 2.0


@pytest.mark.parametrize("positions, times, words", [
    ([], [], "shape"),
    ([[0.0] * 7], [1.0], "shape"),
    ([[0.0] * 8] * 2, [1.0, 1.0], "increase strictly"),
    ([[0.0] * 8], [-1.0], "start at >= 0"),
    ([[0.0] * 8], [float("nan")], "finite"),
    ([[0.0] * 8], [1e6], "duration"),
    ([[0.0] * 8] * 2, [1.0], "2 points"),
])
def test_bad_trajectories_are_refused_saying_why(positions, times, words):
    with pytest.raises(TrajectoryError, match=words):
        make_trajectory(np.zeros(8), positions, times, _ok)


def test_too_many_points_and_a_row_beyond_the_limits_are_refused():
    with pytest.raises(TrajectoryError, match="out of range"):
        make_trajectory(np.zeros(8), np.zeros((MAX_POINTS + 1, 8)), np.arange(1, MAX_POINTS + 2) * 1e-3, _ok)

    def limits(row):
        if row[0] > 1.0:
            raise ValueError("shoulder_pan_joint=2 not in [-1, 1]")
        return row
    with pytest.raises(TrajectoryError, match="point 1: shoulder_pan_joint=2"):
        make_trajectory(np.zeros(8), [[0.0] * 8, [2.0] + [0.0] * 7], [1.0, 2.0], limits)


def test_a_planned_path_sent_whole_stands_its_block_in_its_slot():
    from ur5_block_sorter.sim.world import SimWorld

    sim = SimWorld()
    try:
        sim.reset(seed=3, n_blocks=2)
        for index in range(2):
            block = sim.ground_truth()[index]
            q, fingers = sim.arm_state()
            path = planning.plan_for_world_pose(q, fingers, block.position_m,
                                                frames.yaw_to_quaternion(block.yaw_rad), block.class_name)
            duration = sim.set_arm_trajectory(np.asarray(path.positions), np.asarray(path.times))
            assert duration == pytest.approx(path.times[-1])
            sim.step(int(math.ceil((duration + 0.5) / sim.dt)))
            after = sim.ground_truth()[index]
            verdict = judge_block(TruePose(after.class_name, tuple(after.position_m), after.yaw_rad))
            assert verdict.success, (block.class_name, verdict)
            assert not sim.arm.following and sim.grasped_block() is None
        with pytest.raises(ValueError, match="point 0"):
            sim.set_arm_trajectory([[9.0] * 8], [1.0])
    finally:
        sim.close()
