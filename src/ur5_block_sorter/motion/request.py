"""A block pose in the world frame -> the planner's request in the UR5 base frame.

World frame = table frame, z up (metres). The pose's orientation is a yaw about world z: the
angle of the block's local x (its long side) from world x. In the base frame (z down) that
axis has the yaw -yaw_world about base z; the conversion uses frames.BASE_T_WORLD.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import block_classes, frames, world

#: |norm - 1| above this makes a quaternion "non-unit" (a bad request).
QUATERNION_NORM_TOLERANCE: float = 1e-3
#: The block's local z may lean this far (rad) from world z; beyond it is not upright.
MAX_TILT_RAD: float = math.radians(10.0)
#: A block's centre must lie over the table slab (world x, y, metres) ...
TABLE_X_RANGE_M: tuple[float, float] = world.TABLE_X_RANGE_M
TABLE_Y_RANGE_M: tuple[float, float] = world.TABLE_Y_RANGE_M
#: ... at the height of a block of its class resting on it, within this (metres): vision
#: returns that height exactly; a block 1.5 m up or under the table is not a block to grasp.
REST_Z_TOL_M: float = 0.005
#: A place on blocks (a structure's upper level) may stand this far (m) above the height of a
#: block of its class resting on the table: higher than any design the loader accepts reaches.
MAX_ON_BLOCKS_RISE_M: float = 0.25


@dataclass(frozen=True)
class BlockTarget:
    """What the planner needs of one block: base-frame centre (m), yaw about base z (rad),
    and its class."""

    position_base: np.ndarray
    yaw_base: float
    class_name: str


def _pose_arrays(position_world, quaternion_xyzw, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), quaternion (4,)) as floats; ValueError for other shapes or a position
    that is not finite. what: "block" or "place", for the messages."""
    p = np.asarray(position_world, dtype=float).reshape(-1)
    quat = np.asarray(quaternion_xyzw, dtype=float).reshape(-1)
    if p.shape != (3,) or quat.shape != (4,):
        article = "a place position" if what == "place" else "a position"
        raise ValueError(f"expected {article} (3) and a quaternion (4), got {p.shape} and {quat.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{what} position must be finite, got {p.tolist()}")
    return p, quat


def block_target_from_world(position_world, quaternion_xyzw, class_name: str) -> BlockTarget:
    """Validate a world pose and convert it to a BlockTarget.

    Raises ValueError, saying which, for: an unknown class, NaN or infinite numbers, a centre
    off the table or not at the height of a block of its class resting on the table (or, over
    the strip, on the strip) (the field, the value and the allowed range), a zero or non-unit quaternion, a block that is not upright. Every
    check comes before any planning, so no request can make the planner track a path to 1e6 m.
    """
    cls = block_classes.block_class(class_name)  # ValueError naming the known classes
    p, quat = _pose_arrays(position_world, quaternion_xyzw, "block")
    for field, value, (lo, hi) in (("x", p[0], TABLE_X_RANGE_M), ("y", p[1], TABLE_Y_RANGE_M)):
        if not lo <= value <= hi:
            raise ValueError(f"pose.position.{field} = {value:.6g} m is out of range: allowed "
                             f"{lo:.4f} .. {hi:.4f} m (over the table)")
    # Resting on the table, or on the strip (a client picks a block off its slot to set it again).
    z_table = cls.rest_centre_z_m
    z_strip = z_table + world.STRIP_TOP_Z_M - world.TABLE_TOP_Z_M
    on_strip = world.over_strip(p[0], p[1])
    if not (abs(p[2] - z_table) <= REST_Z_TOL_M or (on_strip and abs(p[2] - z_strip) <= REST_Z_TOL_M)):
        strip = (f" or {z_strip - REST_Z_TOL_M:.4f} .. {z_strip + REST_Z_TOL_M:.4f} m (on the strip)"
                 if on_strip else "")
        raise ValueError(f"pose.position.z = {p[2]:.6g} m is out of range: allowed {z_table - REST_Z_TOL_M:.4f} .. "
                         f"{z_table + REST_Z_TOL_M:.4f} m (the centre of a {cls.name} resting on the table){strip}")
    if not np.all(np.isfinite(quat)):
        raise ValueError(f"block orientation must be finite, got {quat.tolist()}")
    norm = float(np.linalg.norm(quat))
    if norm < 1e-9:
        raise ValueError("block orientation is a zero quaternion")
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise ValueError(f"block orientation is not a unit quaternion (norm {norm:.6g})")
    r_world = frames.rotation_from_quaternion(*(quat / norm))
    tilt = math.acos(max(-1.0, min(1.0, r_world[2, 2])))
    if tilt > MAX_TILT_RAD:
        raise ValueError(f"block is not upright: its z axis leans {math.degrees(tilt):.1f} deg "
                         f"from world z (at most {math.degrees(MAX_TILT_RAD):.0f})")
    x_base = frames.rotation_world_to_base(r_world)[:, 0]
    yaw_base = math.atan2(x_base[1], x_base[0])
    return BlockTarget(frames.world_to_base(p), yaw_base, cls.name)


def place_from_world(position_world, quaternion_xyzw, class_name: str,
                     on_blocks: bool = False) -> tuple[float, float, float, float]:
    """Validate where a block is to be set down instead of its slot and return it as
    (x, y, z, yaw) in the world frame (m, rad). The place must lie over the table or the reject
    tray (world.REJECT_TRAY_*), at the height of a block of its class resting there, upright;
    with on_blocks (a structure's upper level) at a height from one Z1 body above that up to
    MAX_ON_BLOCKS_RISE_M above it. ValueError saying which field is wrong, its value and what
    is allowed."""
    cls = block_classes.block_class(class_name)
    p, quat = _pose_arrays(position_world, quaternion_xyzw, "place")
    on_table = (TABLE_X_RANGE_M[0] <= p[0] <= TABLE_X_RANGE_M[1] and TABLE_Y_RANGE_M[0] <= p[1] <= TABLE_Y_RANGE_M[1])
    if not (on_table or world.over_reject_tray(p[0], p[1])):
        raise ValueError(f"place.position ({p[0]:.4g}, {p[1]:.4g}) m is neither over the table (x "
                         f"{TABLE_X_RANGE_M[0]:.2f} .. {TABLE_X_RANGE_M[1]:.2f}, y {TABLE_Y_RANGE_M[0]:.2f} .. "
                         f"{TABLE_Y_RANGE_M[1]:.2f}) nor over the reject tray (centre {world.REJECT_TRAY_CENTRE_M}, "
                         f"size {world.REJECT_TRAY_SIZE_M})")
    z_rest = cls.rest_centre_z_m
    if on_blocks:
        lo = z_rest + block_classes.UNIT_Z_M - block_classes.HEIGHT_GAP_M - REST_Z_TOL_M
        hi = z_rest + MAX_ON_BLOCKS_RISE_M
        if not lo <= p[2] <= hi:
            raise ValueError(f"place.position.z = {p[2]:.6g} m is out of range: allowed {lo:.4f} .. {hi:.4f} m "
                             f"(the centre of a {cls.name} resting on blocks, on_blocks true)")
    elif abs(p[2] - z_rest) > REST_Z_TOL_M:
        raise ValueError(f"place.position.z = {p[2]:.6g} m is out of range: allowed {z_rest - REST_Z_TOL_M:.4f} .. "
                         f"{z_rest + REST_Z_TOL_M:.4f} m (the centre of a {cls.name} resting there)")
    if not np.all(np.isfinite(quat)) or abs(float(np.linalg.norm(quat)) - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise ValueError(f"place.orientation must be a finite unit quaternion, got {quat.tolist()}")
    x, y, z, w = (quat / np.linalg.norm(quat)).tolist()
    if math.hypot(x, y) > math.sin(MAX_TILT_RAD / 2):
        raise ValueError(f"place.orientation {quat.tolist()} tilts the block; a block is set down upright "
                         "(a turn about world z only)")
    return float(p[0]), float(p[1]), float(p[2]), frames.quaternion_to_yaw(x, y, z, w)
