"""The numbers of the world (SPEC.md), world frame = table frame, z up, metres."""
from __future__ import annotations

TABLE_TOP_Z_M: float = 0.87
TABLE_X_RANGE_M: tuple[float, float] = (0.0, 1.0)
TABLE_Y_RANGE_M: tuple[float, float] = (0.0, 0.8)

# The elevated strip along the back edge: 1 x 0.15 x 0.15 box centred at (0.5, 0.08, 0.95).
STRIP_CENTRE_M: tuple[float, float, float] = (0.5, 0.08, 0.95)
STRIP_SIZE_M: tuple[float, float, float] = (1.0, 0.15, 0.15)
STRIP_TOP_Z_M: float = 1.025

# The reject tray (the project's own, not the course's): a slab beside the table's front edge,
# its top at the table's height, outside the area vision looks at (y <= 0.82), where the client
# sets down a block whose class vision still cannot tell after looking again. Four spots.
REJECT_TRAY_CENTRE_M: tuple[float, float] = (0.5, 0.9)
REJECT_TRAY_SIZE_M: tuple[float, float] = (0.4, 0.16)
REJECT_SPOTS_XY_M: tuple[tuple[float, float], ...] = ((0.35, 0.9), (0.45, 0.9), (0.55, 0.9), (0.65, 0.9))


def over_reject_tray(x_m: float, y_m: float) -> bool:
    """True when the world point (x, y) lies over the reject tray."""
    return (abs(x_m - REJECT_TRAY_CENTRE_M[0]) <= REJECT_TRAY_SIZE_M[0] / 2
            and abs(y_m - REJECT_TRAY_CENTRE_M[1]) <= REJECT_TRAY_SIZE_M[1] / 2)

# The back wall: the plane y = -0.02.
BACK_WALL_Y_M: float = -0.02

# Home configuration of the arm (radians) and the joint speed limit (rad/s).
HOME_Q_RAD: tuple[float, ...] = (-0.32, -0.78, -2.56, -1.63, -1.57, 3.49)
MAX_JOINT_SPEED_RAD_S: float = 3.14

# Where the arm reaches with the tool pointing down: the whole table except a disc of about
# 0.1 m under the base axis (SPEC.md).
BASE_AXIS_XY_M: tuple[float, float] = (0.5, 0.35)
UNREACHABLE_RADIUS_M: float = 0.1
