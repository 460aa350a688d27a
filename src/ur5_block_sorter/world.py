"""The numbers of the world (SPEC.md), world frame = table frame, z up, metres.

Those the C++ motion core also needs (table and strip heights, the strip's footprint, the back
wall, the home configuration, the joint speed limit) are defined there once and read here
through its bindings; the rest are Python's alone."""
from __future__ import annotations

from ur5_block_sorter import ur5_motion

TABLE_TOP_Z_M: float = float(ur5_motion.TABLE_TOP_Z_M)
TABLE_X_RANGE_M: tuple[float, float] = (0.0, 1.0)
TABLE_Y_RANGE_M: tuple[float, float] = (0.0, 0.8)

# The elevated strip along the back edge: 1 x 0.15 x 0.15 box centred at (0.5, 0.08, 0.95).
STRIP_TOP_Z_M: float = float(ur5_motion.STRIP_TOP_Z_M)
_STRIP_X_M, _STRIP_Y_M = ur5_motion.STRIP_X_RANGE_M, ur5_motion.STRIP_Y_RANGE_M
_STRIP_HEIGHT_M = 0.15
STRIP_CENTRE_M: tuple[float, float, float] = ((_STRIP_X_M[0] + _STRIP_X_M[1]) / 2, (_STRIP_Y_M[0] + _STRIP_Y_M[1]) / 2,
                                              STRIP_TOP_Z_M - _STRIP_HEIGHT_M / 2)
STRIP_SIZE_M: tuple[float, float, float] = (_STRIP_X_M[1] - _STRIP_X_M[0], _STRIP_Y_M[1] - _STRIP_Y_M[0],
                                            _STRIP_HEIGHT_M)



def over_strip(x_m: float, y_m: float) -> bool:
    """True when the world point (x, y) lies over the strip's top."""
    return _STRIP_X_M[0] <= x_m <= _STRIP_X_M[1] and _STRIP_Y_M[0] <= y_m <= _STRIP_Y_M[1]

# The work area vision looks at for blocks on the table (world x, y ranges, m): the table with a
# margin, from the strip's front edge to short of the reject tray. One place for it:
# vision.cloud slices the cloud there; the tray below lies outside it.
WORK_AREA_X_RANGE_M: tuple[float, float] = (-0.02, 1.02)
WORK_AREA_Y_RANGE_M: tuple[float, float] = (0.165, 0.82)

# The reject tray (the project's own, not the course's): a slab beside the table's front edge,
# its top at the table's height, outside the work area (WORK_AREA_Y_RANGE_M), where the client
# sets down a block whose class vision still cannot tell after looking again. Four spots.
REJECT_TRAY_CENTRE_M: tuple[float, float] = (0.5, 0.9)
REJECT_TRAY_SIZE_M: tuple[float, float] = (0.4, 0.16)
REJECT_SPOTS_XY_M: tuple[tuple[float, float], ...] = ((0.35, 0.9), (0.45, 0.9), (0.55, 0.9), (0.65, 0.9))


def over_reject_tray(x_m: float, y_m: float) -> bool:
    """True when the world point (x, y) lies over the reject tray."""
    return (abs(x_m - REJECT_TRAY_CENTRE_M[0]) <= REJECT_TRAY_SIZE_M[0] / 2
            and abs(y_m - REJECT_TRAY_CENTRE_M[1]) <= REJECT_TRAY_SIZE_M[1] / 2)

# The back wall: the plane y = -0.02.
BACK_WALL_Y_M: float = float(ur5_motion.BACK_WALL_Y_M)

# Home configuration of the arm (radians) and the joint speed limit (rad/s).
HOME_Q_RAD: tuple[float, ...] = tuple(float(v) for v in ur5_motion.PlannerParams().home_q)
MAX_JOINT_SPEED_RAD_S: float = float(ur5_motion.Ur5Model.course().max_joint_speed)

# Where the arm reaches with the tool pointing down: the whole table except a disc of about
# 0.1 m under the base axis (SPEC.md).
BASE_AXIS_XY_M: tuple[float, float] = (0.5, 0.35)
UNREACHABLE_RADIUS_M: float = 0.1
