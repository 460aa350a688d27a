"""Calling the C++ planner with a world-frame block (and optionally a world-frame place to set it
down instead of its slot), and measuring a planned path.

A path is the C++ `ur5_motion.JointPath`: joint_names (6 arm + 2 fingers), positions (N x 8:
rad x 6, m x 2), times (N, s) and, for evaluation, desired_tcp (N x 7, base frame: position m,
quaternion x y z w) and segment (N indices into ur5_motion.SEGMENT_NAMES).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ur5_block_sorter import frames, ur5_motion
from ur5_block_sorter.motion.request import BlockTarget, block_target_from_world


@dataclass(frozen=True)
class PlaceTarget:
    """Where to set a block down instead of its slot, in the base frame: the block centre
    resting there (m) and its yaw about base z (rad; the planner takes it modulo the class's
    footprint symmetry); tool_yaw_base: None, or the TCP's yaw at the release (flange x about
    base z, rad, modulo pi; the fingers close across it), one yaw_base allows."""

    position_base: np.ndarray
    yaw_base: float
    tool_yaw_base: float | None = None


def place_target_from_world(place_world) -> PlaceTarget:
    """(x, y, z, yaw) in the world frame (block centre resting at the place, m; yaw of its local
    x, the long side, about world z, rad) -> a PlaceTarget. Base z points down, so a world yaw w
    is the base yaw -w (as block_target_from_world converts the block's). Raises ValueError
    naming `place_world` for a wrong shape or a NaN / infinite number."""
    p = np.asarray(place_world, dtype=float).reshape(-1)
    if p.shape != (4,):
        raise ValueError(f"place_world must be (x, y, z, yaw) in the world frame (m, rad), got "
                         f"{p.size} numbers")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"place_world must be finite, got {p.tolist()}")
    return PlaceTarget(frames.world_to_base(p[:3]), -float(p[3]))


def plan_for_world_pose(q_arm, fingers, position_world, quaternion_xyzw, class_name: str,
                        model=None, params=None, place_world=None, place_tool_yaw_world=None,
                        release_above_m=None, max_pad_tilt_rad=None):
    """Validate the world pose, convert it to the base frame and plan.

    place_world: None to release the block in its class's slot, or (x, y, z, yaw) in the world
    frame: the block centre resting at the place (m) and its yaw about world z (rad), e.g. a
    free spot on the table or a reject tray. Only finiteness is checked here; the planner
    refuses a place it cannot reach.

    place_tool_yaw_world: None (the planner chooses), or with place_world the yaw about world z
    (rad, modulo pi) of the tool's flange x at the release, the fingers closing across it: of a
    square's quarter turns, the one whose opened fingers come down clear of the blocks standing
    beside the place (a design's PlacedBlock.grasp_yaw_rad).

    release_above_m: None (params.release_above_slot_m, 5 mm), or how far above where it will
    rest the block's centre is let go (m, 0 .. ur5_motion.MAX_RELEASE_ABOVE_M): a block set on
    hollow blocks is let go just above them (design.RELEASE_ABOVE_BLOCKS_M), since one dropped
    5 mm sinks into the lower top plate and is pushed sideways.

    max_pad_tilt_rad: None (params.max_pad_tilt_rad, and leaning pads where no grasp keeps to
    it), or the most the pads may lean off upright at the grasp (rad, 0 ..
    ur5_motion.MAX_PAD_TILT_LIMIT_RAD), a grasp that needs more refused: a block squeezed between
    leaning pads turns to them and is carried tilted, and one set on studs then lands on their
    tops (design.MAX_PAD_TILT_ON_BLOCKS_RAD).

    Raises ValueError for a bad request, ur5_motion.PlanningError for an unreachable one."""
    target: BlockTarget = block_target_from_world(position_world, quaternion_xyzw, class_name)
    place = None if place_world is None else place_target_from_world(place_world)
    if place_tool_yaw_world is not None:
        if place is None:
            raise ValueError("place_tool_yaw_world goes with place_world: the slot's release yaw is the planner's")
        if not np.isfinite(place_tool_yaw_world):
            raise ValueError(f"place_tool_yaw_world must be finite, got {place_tool_yaw_world!r}")
        place = replace(place, tool_yaw_base=-float(place_tool_yaw_world))
    return plan_for_target(q_arm, fingers, target, model, params, place, release_above_m, max_pad_tilt_rad)


def plan_for_target(q_arm, fingers, target: BlockTarget, model=None, params=None,
                    place: PlaceTarget | None = None, release_above_m: float | None = None,
                    max_pad_tilt_rad: float | None = None):
    """Plan for an already converted BlockTarget (base frame), released in its slot or, with
    `place`, there (base frame); release_above_m and max_pad_tilt_rad as plan_for_world_pose's."""
    model = model or ur5_motion.Ur5Model.course()
    params = params or ur5_motion.PlannerParams()
    place_position = None if place is None else np.asarray(place.position_base, dtype=float)
    place_yaw = None if place is None else float(place.yaw_base)
    tool_yaw = None if place is None else place.tool_yaw_base
    return ur5_motion.plan_pick_and_place(
        np.asarray(q_arm, dtype=float), np.asarray(fingers, dtype=float), target.position_base,
        target.yaw_base, target.class_name, model, params, place_position, place_yaw, tool_yaw,
        None if release_above_m is None else float(release_above_m),
        None if max_pad_tilt_rad is None else float(max_pad_tilt_rad))


@dataclass(frozen=True)
class PathMetrics:
    """Figures of one path. Errors: desired TCP vs direct kinematics of the output joints."""

    max_pos_err_m: float
    max_rot_err_rad: float
    max_joint_speed: float      # rad/s between consecutive points, any arm joint
    max_joint_accel: float      # rad/s^2 at a point: the change of speed from the interval
                                # before to the one after over their mean length, any arm joint
    max_joint_accel_by_joint: np.ndarray  # (6,) the same, each arm joint
    max_finger_speed: float     # m/s between consecutive points
    duration_s: float
    tcp_world_z: np.ndarray  # (N,) world z of the TCP at every point


def tcp_poses(q_arm_rows: np.ndarray, model=None) -> tuple[np.ndarray, np.ndarray]:
    """TCP positions (N x 3, m) and quaternions (N x 4, x y z w), base frame."""
    model = model or ur5_motion.Ur5Model.course()
    pos = np.empty((len(q_arm_rows), 3))
    quat = np.empty((len(q_arm_rows), 4))
    for i, q in enumerate(q_arm_rows):
        pos[i], quat[i] = ur5_motion.tool_pose(q, model)
    return pos, quat


def measure(path, model=None) -> PathMetrics:
    """Tracking errors, speeds and duration of a planned path."""
    q = np.asarray(path.positions)
    t = np.asarray(path.times)
    pos, quat = tcp_poses(q[:, :6], model)
    desired = np.asarray(path.desired_tcp)
    pos_err = np.linalg.norm(pos - desired[:, :3], axis=1)
    dots = np.clip(np.abs(np.sum(quat * desired[:, 3:], axis=1)), 0.0, 1.0)
    rot_err = 2.0 * np.arccos(dots)
    dt = np.diff(t)
    velocity = np.diff(q[:, :6], axis=0) / dt[:, None]
    joint_speed = np.abs(velocity).max(axis=1)
    accel = np.abs(np.diff(velocity, axis=0)) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
    finger_speed = np.abs(np.diff(q[:, 6:], axis=0)).max(axis=1) / dt
    accel_by_joint = accel.max(axis=0) if len(accel) else np.zeros(6)
    return PathMetrics(float(pos_err.max()), float(rot_err.max()), float(joint_speed.max()),
                       float(accel_by_joint.max()), accel_by_joint, float(finger_speed.max()),
                       float(t[-1]), frames.base_to_world(pos)[:, 2])
