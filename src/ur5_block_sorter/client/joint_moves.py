"""Joint-space moves the client makes itself (to the pose that clears the camera's view), the
arrival test, where a path's finger moves start, and whether the fingers hold a block.
Positions: 6 arm joints (rad) then the 2 finger joints (m)."""
from __future__ import annotations

import numpy as np

from ur5_block_sorter.gripper import FINGER_SPEED_M_S, SQUEEZE_M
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


def arrived(measured: np.ndarray, target: np.ndarray, arm_tol_rad: float = 0.01,
            finger_tol_m: float = 0.004, velocity: np.ndarray | None = None,
            arm_speed_tol_rad_s: float = 0.05, finger_speed_tol_m_s: float = 0.02) -> bool:
    """True when the 6 arm joints are within `arm_tol_rad` and the fingers within `finger_tol_m`
    of `target` and, when `velocity` (8,) is given, every arm joint is slower than
    `arm_speed_tol_rad_s` and every finger slower than `finger_speed_tol_m_s` (the arm has
    stopped there, not just passing by). Fingers that close on a block stop at its faces,
    gripper.SQUEEZE_M short of their target on average, one more and the other less when the
    block sits off the tool axis: the fingers' mean is compared, and `finger_tol_m` is larger
    than the squeeze so that a grasp counts as arrived."""
    measured = np.asarray(measured, dtype=float)
    target = np.asarray(target, dtype=float)
    arm_ok = bool(np.all(np.abs(measured[:6] - target[:6]) <= arm_tol_rad))
    fingers_ok = bool(abs(np.mean(measured[6:8]) - np.mean(target[6:8])) <= finger_tol_m)
    if velocity is not None:
        v = np.abs(np.asarray(velocity, dtype=float))
        arm_ok = arm_ok and bool(np.all(v[:6] <= arm_speed_tol_rad_s))
        fingers_ok = fingers_ok and bool(np.all(v[6:8] <= finger_speed_tol_m_s))
    return arm_ok and fingers_ok



def starts_finger_move(positions: np.ndarray, i: int, tol_m: float = 1e-4) -> bool:
    """True when row i (>= 1) of a path (N x 8) is the first of a finger move: its fingers
    differ from row i-1's, whose fingers equal row i-2's (or i-1 is the first row)."""
    changes = bool(np.any(np.abs(positions[i, 6:] - positions[i - 1, 6:]) > tol_m))
    was_still = i < 2 or not np.any(np.abs(positions[i - 1, 6:] - positions[i - 2, 6:]) > tol_m)
    return changes and was_still


def _first_arm_move_after_fingers(positions: np.ndarray, i: int, opening: bool, tol_m: float = 1e-4,
                                  tol_rad: float = 1e-6) -> bool:
    """True when row i of a path (N x 8) is the first whose arm moves after a finger move that
    opened (opening) or closed the fingers: the fingers still from row i-1 to i, the arm still
    from the finger move to row i-1."""
    if i < 2:
        return False
    moves = lambda a, b, tol: bool(np.any(np.abs(a - b) > tol))  # noqa: E731
    if not moves(positions[i, :6], positions[i - 1, :6], tol_rad) or moves(positions[i, 6:], positions[i - 1, 6:], tol_m):
        return False
    j = i - 1
    while j >= 1 and not moves(positions[j, 6:], positions[j - 1, 6:], tol_m):
        if moves(positions[j, :6], positions[j - 1, :6], tol_rad):
            return False          # the arm moved after the last finger move: not the first move after it
        j -= 1
    change = float(np.mean(positions[j, 6:] - positions[j - 1, 6:])) if j >= 1 else 0.0
    return j >= 1 and (change > tol_m if opening else change < -tol_m)


def lifts_after_close(positions: np.ndarray, i: int) -> bool:
    """True when row i of a path (N x 8) is the first whose arm moves after a close of the
    fingers (the lift from a grasp, once the path's settle time after the close is over).
    Before row i goes out, the fingers must have closed on the block as its class says."""
    return _first_arm_move_after_fingers(positions, i, opening=False)


def lifts_after_open(positions: np.ndarray, i: int) -> bool:
    """True when row i of a path (N x 8) is the first whose arm moves after an opening of the
    fingers (the rise from a release). Before row i goes out the fingers must stand open:
    rising while a pad still touches the block drags it off its slot."""
    return _first_arm_move_after_fingers(positions, i, opening=True)


def segment_starts(positions: np.ndarray) -> list[int]:
    """Where a path (N x 8) is cut into segments sent whole, with N last: 0 and every row before
    which a check needs the measured state (the start of a finger move, the lift from a close,
    the rise from an opening)."""
    cuts = [i for i in range(1, len(positions))
            if starts_finger_move(positions, i) or lifts_after_close(positions, i) or lifts_after_open(positions, i)]
    return [0] + cuts + [len(positions)]


def grasp_lift_row(positions: np.ndarray) -> int | None:
    """The row of a path (N x 8) that lifts from its grasp: of the lifts after a close
    (lifts_after_close), the last one before the path's first release (an opening of the
    fingers). Earlier closes only narrow open fingers to the width they descend with; after
    the grasp's close the pads must stand on the block. None when the path releases nothing
    (then it carries nothing either)."""
    first_release = next((i for i in range(1, len(positions))
                          if starts_finger_move(positions, i) and opens_fingers(positions, i)), None)
    if first_release is None:
        return None
    lifts = [i for i in range(2, first_release) if lifts_after_close(positions, i)]
    return lifts[-1] if lifts else None


def opens_fingers(positions: np.ndarray, i: int, tol_m: float = 1e-3) -> bool:
    """True when row i (>= 1) of a path (N x 8) moves the fingers outwards from row i-1's (by
    more than tol_m on average): a release, when row i-1 holds them closed on a block."""
    return bool(np.mean(positions[i, 6:] - positions[i - 1, 6:]) > tol_m)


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
