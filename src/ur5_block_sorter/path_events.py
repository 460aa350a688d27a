"""Where a path of the arm and fingers changes what it does, and when the arm stands at a
point: pure functions of the path's rows (N x 8: 6 arm joints in rad, then the 2 finger joints
in m) shared by the robot's side (sim.trajectory: the follower waits at these points for the
measured arm) and the client's (client.joint_moves, ros.robot: the checks made there)."""
from __future__ import annotations

import numpy as np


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


def hold_rows(positions: np.ndarray) -> list[int]:
    """The rows i (1 <= i < N) of a path (N x 8) before which the arm must stand at row i-1,
    measured and stopped (`arrived`): the start of every finger move (a release while the arm
    is still coming down drops the block off its slot), the lift from a close (the pads must
    stand on the block) and the rise from an opening (a pad still pressed on the block drags
    it up)."""
    return [i for i in range(1, len(positions))
            if starts_finger_move(positions, i) or lifts_after_close(positions, i) or lifts_after_open(positions, i)]


def opens_fingers(positions: np.ndarray, i: int, tol_m: float = 1e-3) -> bool:
    """True when row i (>= 1) of a path (N x 8) moves the fingers outwards from row i-1's (by
    more than tol_m on average): a release, when row i-1 holds them closed on a block."""
    return bool(np.mean(positions[i, 6:] - positions[i - 1, 6:]) > tol_m)
