"""Joint-space moves the client makes itself (to the pose that clears the camera's view), where
the client checks a path (its grasp, its release) and whether the fingers hold a block; the
arrival test and where a path's finger moves start are ur5_block_sorter.path_events (the
robot's follower waits at those points too). Positions: 6 arm joints (rad) then the 2 finger
joints (m)."""
from __future__ import annotations

import numpy as np

from ur5_block_sorter.gripper import FINGER_SPEED_M_S, SQUEEZE_M
from ur5_block_sorter.path_events import lifts_after_close, opens_fingers, starts_finger_move
from ur5_block_sorter.world import MAX_JOINT_SPEED_RAD_S


def joint_move(start: np.ndarray, goal: np.ndarray, speed_fraction: float = 0.5,
               dt_s: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """A straight joint-space move from `start` to `goal` (both (8,)), with a smooth
    (cubic) time law whose peak speed is `speed_fraction` of the joint and finger limits.
    Returns (N x 8 positions, N times in seconds from the start, strictly increasing, > 0)."""
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    if start.shape != (8,) or goal.shape != (8,):
        raise ValueError(f"joint_move needs two 8-vectors, got {start.shape} and {goal.shape}")
    if not (np.isfinite(start).all() and np.isfinite(goal).all()):
        raise ValueError("joint_move needs finite positions")
    if not 0.0 < speed_fraction <= 1.0:
        raise ValueError(f"speed_fraction must be in (0, 1], got {speed_fraction}")
    limits = np.r_[np.full(6, MAX_JOINT_SPEED_RAD_S), np.full(2, FINGER_SPEED_M_S)] * speed_fraction
    # A cubic s(t) = 3 tau^2 - 2 tau^3 peaks at 1.5 x the mean speed.
    duration = max(1.5 * float(np.max(np.abs(goal - start) / limits)), dt_s)
    n = max(int(np.ceil(duration / dt_s)), 1)
    times = np.linspace(duration / n, duration, n)
    tau = times / duration
    s = 3 * tau**2 - 2 * tau**3
    return start + np.outer(s, goal - start), times


def reached_row(positions: np.ndarray, measured: np.ndarray, first: int, stop: int,
                tol_rad: float = 1e-3) -> int:
    """The row of `positions` (N x 6 or more: the arm joints, rad) in [first, stop) that the
    measured arm joints (6,) stand at: the earliest within tol_rad of the nearest (largest joint
    difference). How far the arm itself has come along a path, which under a busy CPU lags the
    path's own times (a trajectory starts when the robot gets it, not when it was sent)."""
    rows = np.asarray(positions, dtype=float)[first:stop, :6]
    if rows.shape[0] == 0:
        raise ValueError(f"no rows in [{first}, {stop})")
    distance = np.max(np.abs(rows - np.asarray(measured, dtype=float)[:6]), axis=1)
    return first + int(np.argmax(distance <= distance.min() + tol_rad))


def release_rows(positions: np.ndarray) -> list[int]:
    """The rows of a path (N x 8) that start a release: an opening of the fingers after a close
    (an opening before any close only widens open fingers to the width they descend with)."""
    closed = False
    rows = []
    for i in range(1, len(positions)):
        if starts_finger_move(positions, i):
            if not opens_fingers(positions, i):
                closed = True
            elif closed:
                rows.append(i)
    return rows


def check_rows(positions: np.ndarray) -> list[int]:
    """The rows of a path (N x 8) before which the client itself looks at the measured state:
    the lift from the grasp (grasp_lift_row: fingers stopped wider than the class says, or
    closed on nothing, fail the path there, before the lift) and every release (release_rows:
    whether a block is held). The path goes to the robot in segments cut there; at the other
    path_events.hold_rows the robot's follower waits for the arm on its own clock, so that no
    wall-time latency of the client's lengthens the path there."""
    lift = grasp_lift_row(positions)
    return sorted(set(([] if lift is None else [lift]) + release_rows(positions)))


def segment_starts(positions: np.ndarray) -> list[int]:
    """Where a path (N x 8) is cut into the segments the client sends whole, with N last: 0 and
    every check row (check_rows)."""
    return [0] + check_rows(positions) + [len(positions)]


def grasp_lift_row(positions: np.ndarray) -> int | None:
    """The row of a path (N x 8) that lifts from its grasp: of the lifts after a close
    (lifts_after_close), the last one before the path's first release (release_rows: an
    opening of the fingers after a close). Earlier closes only narrow open fingers to the width
    they descend with; after the grasp's close the pads must stand on the block. None when the
    path releases nothing (then it carries nothing either)."""
    releases = release_rows(positions)
    if not releases:
        return None
    first_release = releases[0]
    lifts = [i for i in range(2, first_release) if lifts_after_close(positions, i)]
    return lifts[-1] if lifts else None


#: Fingers closed on a block stop at its faces, SQUEEZE_M (3 mm) short of their target; closed
#: on nothing they reach it (within a fraction of a millimetre).
HELD_MARGIN_M: float = SQUEEZE_M / 2


def holds_block(measured_fingers: np.ndarray, closed_target: np.ndarray) -> bool:
    """True when the fingers (2,) stand, on average, more than HELD_MARGIN_M short of (wider
    than) the closed position they were sent to: something between the pads stops them."""
    measured = np.asarray(measured_fingers, dtype=float)
    target = np.asarray(closed_target, dtype=float)
    return bool(np.mean(measured - target) > HELD_MARGIN_M)


def view_clear_from(positions: np.ndarray, clear_of_view) -> int | None:
    """The first row of a path (N x 8) after its last release (fingers opening) from which the
    arm stays clear of the camera's view of the table to the end (`clear_of_view(q_arm)` tells
    for one pose): from there a camera frame shows the table as the path leaves it. None when
    the path releases nothing or ends in the view."""
    releases = [i for i in range(1, len(positions))
                if starts_finger_move(positions, i) and opens_fingers(positions, i)]
    if not releases:
        return None
    first = None
    for i in range(len(positions) - 1, releases[-1] - 1, -1):
        if not clear_of_view(positions[i, :6]):
            break
        first = i
    return first
