"""A joint trajectory the simulated arm follows on its own clock (as a ros_control joint
trajectory controller does): positions at times from its start, interpolated linearly each
physics step. A client that sends a path this way cannot bend its motion by sending late: the
arm moves as the path's times say, in simulated time, however busy the machine is.

The follower waits where the physics must be done before the path goes on, as a robot program
waits for its gripper: before each finger move, the lift from a close and the rise from an
opening (path_events.hold_rows), the clock stops at the row before until the measured arm
stands there, stopped (path_events.arrived). A close whose fingers stop wider than their
target keeps it waiting; a later command or trajectory replaces it.

Positions: 6 arm joints (rad) then 2 fingers (m), the order of motion.joint_state.JOINT_NAMES;
times in seconds from the trajectory's start. No ROS here (ros.sim_server converts the message).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np

from ur5_block_sorter.path_events import hold_rows

#: At most this many points in one trajectory (a planned path has a few hundred) ...
MAX_POINTS: int = 20000
#: ... and at most this long (s).
MAX_DURATION_S: float = 600.0


class TrajectoryError(ValueError):
    """A trajectory the arm cannot follow (bad shape, times or values), saying why."""


@dataclass(frozen=True)
class JointTrajectory:
    """positions (N, 8) at times (N,) s from the start, strictly increasing, the first > 0 or
    == 0; the arm starts from where it is commanded to be (start_positions) at time 0."""

    start_positions: np.ndarray
    positions: np.ndarray
    times: np.ndarray

    @cached_property
    def holds(self) -> tuple[int, ...]:
        """The rows i before which the follower waits for the arm to stand at row i-1
        (hold_rows), found when a follower first asks (not for a trajectory only checked)."""
        return tuple(hold_rows(self.positions))

    @property
    def end_s(self) -> float:
        return float(self.times[-1])

    def at(self, t_s: float) -> np.ndarray:
        """Positions (8,) at t_s seconds from the start (the last point after the end)."""
        if t_s >= self.times[-1]:
            return self.positions[-1].copy()
        times = np.concatenate([[0.0], self.times]) if self.times[0] > 0 else self.times
        rows = np.vstack([self.start_positions, self.positions]) if self.times[0] > 0 else self.positions
        k = int(np.searchsorted(times, t_s, side="right")) - 1
        k = min(max(k, 0), len(times) - 2)
        s = (t_s - times[k]) / (times[k + 1] - times[k])
        return rows[k] + min(max(s, 0.0), 1.0) * (rows[k + 1] - rows[k])


def make_trajectory(start_positions: np.ndarray, positions, times,
                    validate: Callable[[np.ndarray], np.ndarray]) -> JointTrajectory:
    """A checked JointTrajectory; TrajectoryError (naming the point) for: no points, more than
    MAX_POINTS, a row that is not 8 values, times not finite, negative, not increasing or past
    MAX_DURATION_S, a row `validate` refuses (its ValueError's words)."""
    p = np.asarray(positions, dtype=float)
    t = np.asarray(times, dtype=float).reshape(-1)
    if p.ndim != 2 or p.shape[0] == 0 or p.shape[1] != 8:
        raise TrajectoryError(f"expected points of 8 positions (6 arm joints, 2 fingers), got shape {p.shape}")
    if p.shape[0] > MAX_POINTS:
        raise TrajectoryError(f"{p.shape[0]} points is out of range: allowed 1 .. {MAX_POINTS}")
    if t.shape[0] != p.shape[0]:
        raise TrajectoryError(f"{t.shape[0]} times for {p.shape[0]} points")
    if not np.all(np.isfinite(t)) or t[0] < 0 or np.any(np.diff(t) <= 0):
        raise TrajectoryError("time_from_start must be finite, start at >= 0 and increase strictly")
    if t[-1] > MAX_DURATION_S:
        raise TrajectoryError(f"duration {t[-1]:.4g} s is out of range: allowed 0 .. {MAX_DURATION_S:g} s")
    for k, row in enumerate(p):
        try:
            validate(row)
        except ValueError as err:
            raise TrajectoryError(f"point {k}: {err}") from None
    return JointTrajectory(np.asarray(start_positions, dtype=float).copy(), p, t)


class Following:
    """A trajectory followed from start_s (simulated s): its clock runs with the simulation's
    but stops at each hold's row until `stands_at(row)` says the measured arm is there."""

    def __init__(self, trajectory: JointTrajectory, start_s: float) -> None:
        self.trajectory = trajectory
        self.start_s = float(start_s)
        self.waited_s = 0.0       # s the clock has stood at holds
        self._next_hold = 0       # index in trajectory.holds of the next hold to pass

    def target(self, now_s: float, stands_at: Callable[[np.ndarray], bool]) -> np.ndarray:
        """The set-point (8,) for now_s; stands_at(row (8,)) -> whether the measured arm stands
        there (asked only at a hold)."""
        traj = self.trajectory
        t = now_s - self.start_s - self.waited_s
        while self._next_hold < len(traj.holds):
            row = traj.holds[self._next_hold] - 1
            t_row = float(traj.times[row])
            if t < t_row:
                break
            if not stands_at(traj.positions[row]):
                self.waited_s += t - t_row
                t = t_row
                break
            self._next_hold += 1
        return traj.at(t)

    def done(self, now_s: float) -> bool:
        """Every hold passed and the clock past the last point."""
        return (self._next_hold >= len(self.trajectory.holds)
                and now_s - self.start_s - self.waited_s >= self.trajectory.end_s)
