"""The client's straight rise of the tool after a failed path.

A path that fails (the fingers did not close as the block's class says, the arm did not arrive)
leaves the arm wherever it stopped, often with the pads down among blocks: at a grasp on the
table or at a slot on the strip. The client's next move of its own is a joint-space move out of
the camera's view, which sweeps the pads sideways at that height and knocks whatever stands
beside them. So the fingers open first, then the tool rises straight up (orientation held, in
closed loop by the C++ core's CLIK), to the planner's travel height, and only then does the arm
turn.

Positions: 6 arm joints (rad) then the 2 finger joints (m). Base frame: z points down, so rising
is a smaller base z."""
from __future__ import annotations

import numpy as np

from ur5_block_sorter import ur5_motion

#: TCP speed of the rise at its peak (m/s): slow, as the pads may be touching blocks.
RISE_PEAK_SPEED_M_S: float = 0.15
#: A rise this short (m) is not worth a move.
MIN_RISE_M: float = 0.005
#: The tracking may be this far (m) off the straight line before the rise is given up.
MAX_TRACK_ERROR_M: float = 0.005


def travel_tcp_base_z_m(params=None) -> float:
    """Base z (m) of the TCP at the planner's travel height (std_height_m + tool length)."""
    params = params or ur5_motion.PlannerParams()
    return float(params.std_height_m + ur5_motion.TOOL_LENGTH_M)


def rise_path(q: np.ndarray, to_base_z_m: float | None = None, dt_s: float = 0.02,
              model=None, params=None) -> tuple[np.ndarray, np.ndarray] | None:
    """A straight vertical rise of the TCP from configuration `q` (8,: arm rad, fingers m) to
    base z `to_base_z_m` (default the travel height), orientation and fingers held, with a
    smooth (cubic) time law peaking at RISE_PEAK_SPEED_M_S.

    Returns (N x 8 positions, N times in s from the start, increasing, > 0), or None when the
    tool already stands at or above that height or the CLIK cannot follow the line within
    MAX_TRACK_ERROR_M (near a singularity or a joint limit: then no rise is safer than a
    distorted one). Raises ValueError for a q that is not 8 finite numbers."""
    q = np.asarray(q, dtype=float)
    if q.shape != (8,) or not np.isfinite(q).all():
        raise ValueError(f"rise_path needs 8 finite joint positions, got {q.tolist()}")
    model = model or ur5_motion.Ur5Model.course()
    params = params or ur5_motion.PlannerParams()
    target_z = travel_tcp_base_z_m(params) if to_base_z_m is None else float(to_base_z_m)
    position, quaternion = ur5_motion.tool_pose(q[:6], model)
    position = np.asarray(position, dtype=float)
    rise_m = float(position[2] - target_z)
    if rise_m < MIN_RISE_M:
        return None
    duration = 1.5 * rise_m / RISE_PEAK_SPEED_M_S          # a cubic peaks at 1.5 x its mean speed
    clik_dt = float(params.clik.dt)
    n = max(int(np.ceil(duration / clik_dt)), 2)            # one CLIK sample per clik.dt
    tau = np.linspace(1.0 / n, 1.0, n)
    s = 3 * tau**2 - 2 * tau**3
    line = np.repeat(position[None, :], n, axis=0)
    line[:, 2] -= s * rise_m
    quats = np.repeat(np.asarray(quaternion, dtype=float)[None, :], n, axis=0)
    track = ur5_motion.track_path(q[:6], line, quats, params.clik, model)
    if track["max_pos_error_m"] > MAX_TRACK_ERROR_M:
        return None
    every = max(int(round(dt_s / clik_dt)), 1)
    rows = np.unique(np.r_[np.arange(every - 1, n, every), n - 1])
    arm = np.asarray(track["q"])[rows]
    times = (rows + 1) * clik_dt                            # sample k is due at (k + 1) dt
    positions = np.hstack([arm, np.repeat(q[None, 6:], len(rows), axis=0)])
    return positions, times
