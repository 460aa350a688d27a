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

TOOL_LENGTH_M: float = 0.13          # flange origin -> TCP, along flange z
FINGER_JOINT_NAMES: tuple[str, str] = ("finger_left_joint", "finger_right_joint")
FINGER_MAX_M: float = 0.06           # each finger: pad face to tool axis when fully open
FINGER_SPEED_M_S: float = 0.2        # finger travel speed limit
PAD_HEIGHT_M: float = 0.02           # pad extent along tool z, centred on the TCP
PAD_WIDTH_M: float = 0.02            # pad extent along flange x
PAD_THICKNESS_M: float = 0.008       # pad extent along flange y
OPEN_MARGIN_M: float = 0.015         # each side: how far a pad stands off the block before closing
SQUEEZE_M: float = 0.003             # each side: commanded closure past the block face when closed


def finger_position_open(block_width_m: float) -> float:
    """Finger joint position (m) wide enough to pass around a block `block_width_m` wide."""
    return min(FINGER_MAX_M, block_width_m / 2 + OPEN_MARGIN_M)


def finger_position_closed(block_width_m: float) -> float:
    """Finger joint position (m) that presses the pads on a block `block_width_m` wide."""
    return max(0.0, block_width_m / 2 - SQUEEZE_M)
