"""sim.trajectory: the simulated arm follows a joint trajectory on its own clock; a planned path
sent whole stands its block in its slot, and bad trajectories are refused saying why."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import frames
from ur5_block_sorter.evaluation import TruePose, judge_block
from ur5_block_sorter.motion import planning
from ur5_block_sorter.sim.trajectory import MAX_POINTS, Following, TrajectoryError, make_trajectory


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


def _close_then_lift():
    """Arm joint 0 goes to 0.2 rad (t = 1 s), the fingers close 30 -> 12.5 mm (t = 2 s), the arm
    lifts to 0.4 rad (t = 3 s): holds before the close (row 1) and before the lift (row 2)."""
    rows = np.zeros((3, 8))
    rows[:, 0] = [0.2, 0.2, 0.4]
    rows[:, 6:] = np.array([0.03, 0.0125, 0.0125])[:, None]
    start = rows[0].copy()
    start[0] = 0.0
    return make_trajectory(start, rows, [1.0, 2.0, 3.0], _ok)


def test_the_follower_waits_at_a_hold_until_the_arm_stands_there_then_goes_on_at_the_path_s_pace():
    traj = _close_then_lift()
    assert traj.holds == (1, 2)
    following = Following(traj, start_s=10.0)
    np.testing.assert_allclose(following.target(10.5, lambda row: True)[0], 0.1)
    # at t = 1 s the arm has not arrived: the clock stands at row 0 until it has
    arrived_from = 11.4
    stands = lambda row: now >= arrived_from   # noqa: E731
    for now in (11.0, 11.2, 11.39):
        np.testing.assert_allclose(following.target(now, stands), traj.positions[0])
    now = 11.4
    following.target(now, stands)
    now = 11.9     # half way through the close, 0.4 s later than the path's times
    np.testing.assert_allclose(following.target(now, stands)[6], (0.03 + 0.0125) / 2, atol=1e-3)
    following.target(13.0, stands)
    assert not following.done(13.0)
    np.testing.assert_allclose(following.target(13.41, stands), traj.positions[-1])
    assert following.done(13.41)


def test_the_follower_never_lifts_while_the_fingers_stand_short_of_the_close():
    traj = _close_then_lift()
    following = Following(traj, start_s=0.0)
    closed = lambda row: row[6] > 0.02        # noqa: E731  the pads stopped at 30 mm: never at 12.5
    for now in np.arange(0.0, 20.0, 0.25):
        assert following.target(now, closed)[0] <= 0.2 + 1e-12
    assert not following.done(20.0)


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


def test_sent_whole_a_grasp_whose_pads_stop_on_a_wider_block_never_lifts_it():
    # an X2-Y2-Z2 planned as the X1-Y2-Z2 of its size along one side: the pads close on 63 mm
    # where the path says 31 - they stop there and the follower waits before the lift (the
    # client fails the path there: the block is wider than its class)
    from ur5_block_sorter.sim.world import SimWorld

    sim = SimWorld()
    try:
        block = sim.reset(seed=3, classes=["X2-Y2-Z2"])[0]
        q, fingers = sim.arm_state()
        path = planning.plan_for_world_pose(q, fingers, block.position_m, frames.yaw_to_quaternion(block.yaw_rad),
                                            "X1-Y2-Z2")
        sim.set_arm_trajectory(np.asarray(path.positions), np.asarray(path.times))
        sim.step(int(math.ceil((path.times[-1] + 2.0) / sim.dt)))
        after = sim.ground_truth()[0]
        assert sim.arm.following, "the follower went on past the close"
        assert np.linalg.norm(np.subtract(after.position_m, block.position_m)) < 0.01
    finally:
        sim.close()
