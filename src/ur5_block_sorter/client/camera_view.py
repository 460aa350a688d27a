"""Does the arm hide any part of the table from the camera? A geometric test, no rendering.

The client asks vision only when the arm leaves the camera's view of the table clear. Moving
to a park pose before every vision call costs seconds of simulated time, and most poses the
arm ends a path in (above the strip, at the travel height) are already clear, so the client
tests the pose it stands in and moves only when the test fails.

The arm is a chain of capsules along the DH frames (the robot model follows them), the
gripper and a held block a fatter capsule from the flange to the TCP. A point p hides part of
the table when the ray from the camera through p, continued beyond p, meets the slab of the
table top where blocks stand (z in [TABLE_TOP_Z_M, + SLAB_HEIGHT_M]) inside the part of the
table in front of the strip (the strip covers the rest), grown by a margin. Each capsule point
is tested with 14 points of a sphere of the capsule's radius around it; radii and margins are
larger than the robot's, so the test errs towards "hidden". World frame, metres. Checked against
renders of the simulated camera (tests/test_client_cascade.py).
"""
from __future__ import annotations

import numpy as np

from ur5_block_sorter import frames, gripper, ur5_motion, world

LINK_RADIUS_M = 0.065       # arm links: the simulated robot's are 0.035-0.06 m in radius
TOOL_RADIUS_M = 0.08        # gripper housing (0.07 m half-width), open fingers (0.06 m from the
                            # axis) and a held block (half of a Y4 block: 0.062 m)
SAMPLE_STEP_M = 0.02        # spacing of the test points along each capsule
SLAB_HEIGHT_M = 0.045       # blocks are at most 0.038 m tall (Z2), plus margin
TABLE_MARGIN_M = 0.03       # the table's rectangle grown by this on every side

# Directions (unit) that sample a sphere's surface: the 6 axes and the 8 diagonals.
_SPHERE = np.vstack([np.eye(3), -np.eye(3),
                     np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                              float) / np.sqrt(3.0)])
_WORLD_T_BASE = np.asarray(ur5_motion.world_T_base())
# The strip stands on the table along its back edge: no block can lie under it, and vision
# slices the cloud just above the table top, so hiding the strip hides nothing vision needs.
_STRIP_FRONT_Y_M = world.STRIP_CENTRE_M[1] + world.STRIP_SIZE_M[1] / 2


def _dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def chain_points_world(q_arm, model=None) -> tuple[np.ndarray, np.ndarray]:
    """The arm's kinematic chain in the world frame: (the corners of the L-shaped DH links,
    base first, flange last; (M x 3, m)), and the TCP (3,). Each standard-DH link goes d along
    the previous z axis, then a along the new x axis: the corner between is a point too."""
    model = model or ur5_motion.Ur5Model.course()
    q = np.asarray(q_arm, dtype=float).reshape(-1)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise ValueError(f"expected 6 finite arm joints (rad), got {q.tolist()}")
    t = _WORLD_T_BASE.copy()
    points = [t[:3, 3].copy()]
    for i in range(6):
        points.append(t[:3, 3] + t[:3, 2] * model.d[i])
        t = t @ _dh(q[i], model.d[i], model.a[i], model.alpha[i])
        points.append(t[:3, 3].copy())
    tcp = t[:3, 3] + t[:3, 2] * gripper.TOOL_LENGTH_M
    return np.array(points), tcp


def _segment_samples(a: np.ndarray, b: np.ndarray, step_m: float) -> np.ndarray:
    n = max(int(np.ceil(np.linalg.norm(b - a) / step_m)), 1)
    return a + np.outer(np.linspace(0.0, 1.0, n + 1), b - a)


def body_samples(q_arm, model=None) -> tuple[np.ndarray, np.ndarray]:
    """(K x 3 test points, K radii (m)): the arm's links and the tool, sampled."""
    chain, tcp = chain_points_world(q_arm, model)
    pts, radii = [], []
    for a, b in zip(chain[:-1], chain[1:]):
        s = _segment_samples(a, b, SAMPLE_STEP_M)
        pts.append(s)
        radii.append(np.full(len(s), LINK_RADIUS_M))
    s = _segment_samples(chain[-1], tcp, SAMPLE_STEP_M)
    pts.append(s)
    radii.append(np.full(len(s), TOOL_RADIUS_M))
    return np.vstack(pts), np.concatenate(radii)


def hides_slab(points_world: np.ndarray, x_range: tuple[float, float], y_range: tuple[float, float],
               z_range: tuple[float, float], floor_z: float | None = None) -> np.ndarray:
    """For each point (N x 3, world): True when it lies in, or hides from the camera, the slab
    x_range x y_range x z_range (world, m); a point under the slab down to floor_z (default:
    the slab's bottom) counts as in it."""
    p = np.asarray(points_world, dtype=float).reshape(-1, 3)
    cam = frames.WORLD_P_CAMERA
    (x0, x1), (y0, y1), (z_low, z_high) = x_range, y_range, z_range
    hidden = np.zeros(len(p), dtype=bool)
    # where the ray camera -> p (continued beyond p) crosses the slab's bottom and top planes,
    # and p itself when it is inside the slab
    for z_plane in (z_low, z_high):
        drop = cam[2] - p[:, 2]
        below = p[:, 2] > z_plane          # the ray must still go down to reach the plane
        going_down = drop > 1e-9           # p below the camera: the ray descends beyond it
        ok = below & going_down
        s = np.where(ok, (cam[2] - z_plane) / np.where(going_down, drop, 1.0), 0.0)
        hit = cam + (p - cam) * s[:, None]
        inside = (hit[:, 0] >= x0) & (hit[:, 0] <= x1) & (hit[:, 1] >= y0) & (hit[:, 1] <= y1)
        hidden |= ok & inside
    in_slab = (p[:, 2] <= z_high) & (p[:, 2] >= (z_low if floor_z is None else floor_z)) & (p[:, 0] >= x0) & (p[:, 0] <= x1) & \
        (p[:, 1] >= y0) & (p[:, 1] <= y1)
    return hidden | in_slab


def hides_table(points_world: np.ndarray) -> np.ndarray:
    """For each point (N x 3, world): True when it lies in, or hides from the camera, the
    slab above the table where blocks stand (the table in front of the strip, grown by
    TABLE_MARGIN_M)."""
    p = np.asarray(points_world, dtype=float).reshape(-1, 3)
    x = (world.TABLE_X_RANGE_M[0] - TABLE_MARGIN_M, world.TABLE_X_RANGE_M[1] + TABLE_MARGIN_M)
    y = (_STRIP_FRONT_Y_M - TABLE_MARGIN_M, world.TABLE_Y_RANGE_M[1] + TABLE_MARGIN_M)
    return hides_slab(p, x, y, (world.TABLE_TOP_Z_M, world.TABLE_TOP_Z_M + SLAB_HEIGHT_M), floor_z=-np.inf)


def hides_strip(points_world: np.ndarray) -> np.ndarray:
    """For each point (N x 3, world): True when it lies in, or hides from the camera, the slab
    above the strip's top where placed blocks stand (grown by TABLE_MARGIN_M)."""
    cx, cy, _ = world.STRIP_CENTRE_M
    hx, hy = world.STRIP_SIZE_M[0] / 2 + TABLE_MARGIN_M, world.STRIP_SIZE_M[1] / 2 + TABLE_MARGIN_M
    return hides_slab(points_world, (cx - hx, cx + hx), (cy - hy, cy + hy),
                      (world.STRIP_TOP_Z_M, world.STRIP_TOP_Z_M + SLAB_HEIGHT_M))


def arm_clear_of_view(q_arm, model=None) -> bool:
    """True when no part of the arm, gripper or a held block hides the table from the camera
    (conservative: a False may be a near miss, a True is clear by the margins above)."""
    return not bool(np.any(hides_table(_test_points(q_arm, model))))


def arm_clear_of_strip(q_arm, model=None) -> bool:
    """True when no part of the arm, gripper or a held block hides the strip's slots from the
    camera (as arm_clear_of_view for the table)."""
    return not bool(np.any(hides_strip(_test_points(q_arm, model))))


def _test_points(q_arm, model=None) -> np.ndarray:
    centres, radii = body_samples(q_arm, model)
    corners = (centres[:, None, :] + radii[:, None, None] * _SPHERE[None, :, :]).reshape(-1, 3)
    return np.vstack([centres, corners])


#: A slot's region on the strip, for hidden_slots: its centre +- this along the strip (world x,
#: half the widest block and a margin) and the strip's depth (m).
SLOT_HALF_X_M: float = 0.04


def hidden_slots(q_arm, model=None) -> set[int]:
    """The strip's slots (class indices) that the arm, gripper or a held block hides from the
    camera in this pose: a strip read then says nothing of them."""
    from ur5_block_sorter import block_classes

    pts = _test_points(q_arm, model)
    cy, hy = world.STRIP_CENTRE_M[1], world.STRIP_SIZE_M[1] / 2
    z = (world.STRIP_TOP_Z_M, world.STRIP_TOP_Z_M + SLAB_HEIGHT_M)
    out = set()
    for k in range(len(block_classes.CLASS_NAMES)):
        x = (k + 0.5) / len(block_classes.CLASS_NAMES)
        if np.any(hides_slab(pts, (x - SLOT_HALF_X_M, x + SLOT_HALF_X_M), (cy - hy, cy + hy), z)):
            out.add(k)
    return out


#: Path time between the poses slots_clear_from tests (s): a path is some 4 s, a test ~2 ms.
SLOTS_CLEAR_STEP_S: float = 0.05


def slots_clear_from(arm_q_rows: np.ndarray, times_s: np.ndarray, slots: set[int], hold_s: float,
                     model=None) -> tuple[int, set[int]] | None:
    """The first row of a path (arm joints, N x 6, at times_s) from which the arm hides none of
    `slots` (class indices) for hold_s of the path's time, and every slot it hides meanwhile:
    a strip read asked there sees those slots. None when the path never leaves them so long."""
    times_s = np.asarray(times_s, float)
    rows = [0]
    for i in range(1, len(times_s)):
        if times_s[i] - times_s[rows[-1]] >= SLOTS_CLEAR_STEP_S - 1e-9 or i == len(times_s) - 1:
            rows.append(i)
    start, hidden = None, set()
    for i in rows:
        h = hidden_slots(arm_q_rows[i], model)
        if h & set(slots):
            start, hidden = None, set()
            continue
        if start is None:
            start = i
        hidden |= h
        if times_s[i] - times_s[start] >= hold_s:
            return start, hidden
    return None
