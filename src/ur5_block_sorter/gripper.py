"""The two-finger parallel gripper and the tool: the numbers shared by simulation and motion.

Tool frame = flange frame translated by TOOL_LENGTH_M along flange z. The tool centre point
(TCP) lies between the two finger pads at the height of the pads' centre. The fingers slide
along flange y: finger_left on +y, finger_right on -y. Each finger joint's position is the
distance (metres) of its pad's inner face from the tool axis: 0 = touching in the middle,
FINGER_MAX_M = fully open. To grasp, the flange x axis is laid along the block's long side so
that the fingers close across its short side.

Commands and paths carry both finger joints after the 6 arm joints (8 values).
"""
from __future__ import annotations

from ur5_block_sorter import ur5_motion

# Defined once in the C++ core (tool.hpp), read through its bindings.
TOOL_LENGTH_M: float = float(ur5_motion.TOOL_LENGTH_M)          # flange origin -> TCP, along flange z
FINGER_JOINT_NAMES: tuple[str, str] = tuple(ur5_motion.FINGER_JOINT_NAMES)
FINGER_MAX_M: float = float(ur5_motion.FINGER_MAX_M)            # each finger: pad face to tool axis, fully open
FINGER_SPEED_M_S: float = float(ur5_motion.FINGER_SPEED_M_S)    # finger travel speed limit
PAD_HEIGHT_M: float = float(ur5_motion.PAD_HEIGHT_M)            # pad extent along tool z, centred on the TCP
PAD_WIDTH_M: float = float(ur5_motion.PAD_WIDTH_M)              # pad extent along flange x
PAD_THICKNESS_M: float = float(ur5_motion.PAD_THICKNESS_M)      # pad extent along flange y
OPEN_MARGIN_M: float = float(ur5_motion.OPEN_MARGIN_M)          # each side: pad stand-off before closing
SQUEEZE_M: float = float(ur5_motion.SQUEEZE_M)                  # each side: closure past the block face
# The housing on the flange: a box centred on the tool axis, (flange x, flange y) sizes, from the
# flange face HOUSING_HEIGHT_M along flange z (towards the fingers).
HOUSING_SIZE_XY_M: tuple[float, float] = tuple(float(v) for v in ur5_motion.HOUSING_SIZE_XY_M)
HOUSING_HEIGHT_M: float = float(ur5_motion.HOUSING_HEIGHT_M)


def finger_position_open(block_width_m: float) -> float:
    """Finger joint position (m) wide enough to pass around a block `block_width_m` wide."""
    return float(ur5_motion.finger_position_open(block_width_m))


def finger_position_closed(block_width_m: float) -> float:
    """Finger joint position (m) that presses the pads on a block `block_width_m` wide."""
    return float(ur5_motion.finger_position_closed(block_width_m))
