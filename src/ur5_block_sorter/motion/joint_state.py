"""The arm and finger joints out of a JointState (names, positions), matched by name."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ur5_block_sorter import gripper, ur5_motion

#: The 8 joints of a configuration, in order: the 6 arm joints (rad), then the 2 fingers (m).
JOINT_NAMES: tuple[str, ...] = (*ur5_motion.ARM_JOINT_NAMES, *gripper.FINGER_JOINT_NAMES)


def arm_and_fingers(names: Sequence[str], positions: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """(6 arm joints in rad, 2 finger joints in m) in ARM_JOINT_NAMES / FINGER_JOINT_NAMES order.

    Raises ValueError naming the missing joints, or if the numbers are not finite."""
    if len(names) != len(positions):
        raise ValueError(f"joint state has {len(names)} names but {len(positions)} positions")
    by_name = dict(zip(names, positions))
    missing = [n for n in JOINT_NAMES if n not in by_name]
    if missing:
        raise ValueError(f"joint state lacks joints {missing}")
    values = np.array([by_name[n] for n in JOINT_NAMES], dtype=float)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"joint state has non-finite positions {values.tolist()}")
    return values[:6], values[6:]
