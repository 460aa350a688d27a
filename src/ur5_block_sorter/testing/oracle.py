"""A scripted pick-and-place that reads the ground truth: for the simulation's own tests and
benchmarks only (the real system plans with the motion library from what vision sees).

`tool_down_ik` is a plain damped-least-squares IK on `ur5_motion` (flange pose, tool pointing
down); `pick_and_place` drives a SimWorld through open -> up -> over -> down -> close -> up ->
over -> down -> open -> up, stepping the physics until each set-point is reached.

Not a planner: the moves between heights are straight lines in joint space and nothing checks
collisions, so a long carry can swing the arm into the back wall or over the strip (the
simulation then stops the arm there, as it should). Tests use it for one block at a time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import block_classes, frames, gripper, ur5_motion, world


def tool_down_flange_target(x: float, y: float, z_tcp: float, yaw: float) -> np.ndarray:
    """4x4 base-frame flange pose putting the TCP at world (x, y, z_tcp), tool z = world -z,
    flange x along world yaw (so the fingers close across a block of that yaw)."""
    x_axis_w = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    z_axis_w = np.array([0.0, 0.0, -1.0])
    y_axis_w = np.cross(z_axis_w, x_axis_w)
    world_T_flange = np.eye(4)
    world_T_flange[:3, :3] = np.column_stack([x_axis_w, y_axis_w, z_axis_w])
    world_T_flange[:3, 3] = np.array([x, y, z_tcp]) - gripper.TOOL_LENGTH_M * z_axis_w
    return frames.BASE_T_WORLD @ world_T_flange


def tool_down_ik(x: float, y: float, z_tcp: float, yaw: float, q_seed: np.ndarray,
                 model=None, iterations: int = 200, tol: float = 1e-6) -> np.ndarray:
    """Joint angles (6,) reaching the tool-down TCP pose; ValueError if it does not converge
    within the joint limits. Yaw is taken modulo pi (the gripper is symmetric)."""
    model = model or ur5_motion.Ur5Model.course()
    q_min, q_max = np.asarray(model.q_min), np.asarray(model.q_max)
    q_seed = np.asarray(q_seed, float)
    seeds = [q_seed, np.asarray(world.HOME_Q_RAD)]
    rng = np.random.default_rng(0)
    seeds += [np.asarray(world.HOME_Q_RAD) + rng.normal(0, 0.6, 6) for _ in range(6)]
    best = None
    for seed in seeds:
        for yaw_try in (yaw, yaw + math.pi):
            target = tool_down_flange_target(x, y, z_tcp, yaw_try)
            q = _dls(target, seed, model, iterations, tol)
            if q is None:
                continue
            # Bring each angle into its limits, closest to the seed, by whole turns.
            for i in range(6):
                cands = [q[i] + k * 2 * math.pi for k in (-2, -1, 0, 1, 2)]
                cands = [c for c in cands if q_min[i] <= c <= q_max[i]]
                if not cands:
                    q = None
                    break
                q[i] = min(cands, key=lambda c: abs(c - q_seed[i]))
            if q is None:
                continue
            cost = float(np.abs(q - q_seed).max())
            if best is None or cost < best[0]:
                best = (cost, q)
        if best is not None and best[0] < 1.5:
            break
    if best is None:
        raise ValueError(f"no tool-down IK solution for TCP ({x:.3f}, {y:.3f}, {z_tcp:.3f}) yaw {yaw:.3f}")
    return best[1]


def _dls(target: np.ndarray, seed: np.ndarray, model, iterations: int, tol: float):
    q = np.array(seed, float)
    for _ in range(iterations):
        t = np.asarray(ur5_motion.direct_kinematics(q, model))
        e_p = target[:3, 3] - t[:3, 3]
        r_err = target[:3, :3] @ t[:3, :3].T
        e_r = 0.5 * np.array([r_err[2, 1] - r_err[1, 2], r_err[0, 2] - r_err[2, 0],
                              r_err[1, 0] - r_err[0, 1]])
        err = np.concatenate([e_p, e_r])
        if np.linalg.norm(err) < tol:
            return q
        jac = np.asarray(ur5_motion.geometric_jacobian(q, model))
        dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), err)
        q = q + np.clip(dq, -0.3, 0.3)
    return None


@dataclass
class PickResult:
    grasped: bool          # the grasp constraint held the block while lifting
    lifted_m: float        # how high the block rose off the table while carried
    final_position_m: np.ndarray


def move_to(sim, q: np.ndarray, fingers: np.ndarray, settle_steps: int = 24,
            max_steps: int = 5000) -> None:
    """Command and step until the set-point arrives, then settle."""
    sim.set_arm_command(q, fingers)
    n = 0
    while sim.arm_moving() and n < max_steps:
        sim.step(1)
        n += 1
    sim.step(settle_steps)


def grasp_tcp_z(cls: block_classes.BlockClass, centre_z: float) -> float:
    """TCP height for a grasp: the pads' centre at the body centre, but the pad bottom kept
    2 mm above the table top."""
    return max(centre_z, world.TABLE_TOP_Z_M + gripper.PAD_HEIGHT_M / 2 + 0.002)


TRAVEL_TCP_Z_M = 1.2     # world z of the TCP while carrying (well above blocks and strip)


def travel(sim, q: np.ndarray, end_xy, z: float, yaw: float, fingers: np.ndarray) -> np.ndarray:
    """From a tool-down configuration at height z, a joint-space move to the tool-down
    configuration above end_xy at the same height (the TCP dips a little on the way, far
    above the table at TRAVEL_TCP_Z_M); returns the final joint angles."""
    q_end = tool_down_ik(end_xy[0], end_xy[1], z, yaw, q)
    move_to(sim, q_end, fingers)
    return q_end


def pick_and_place(sim, index: int, place_xy: tuple[float, float], place_yaw: float,
                   place_surface_z: float = world.TABLE_TOP_Z_M, approach_m: float = 0.1,
                   release_gap_m: float = 0.003) -> PickResult:
    """Pick block `index` by the ground truth and put it down at place_xy (world), yaw
    place_yaw, on a surface at place_surface_z, released release_gap_m above it. The TCP goes
    straight up to TRAVEL_TCP_Z_M and travels there, so the arm sweeps nothing off the table."""
    state = sim.ground_truth()[index]
    cls = block_classes.block_class(state.class_name)
    q, _ = sim.arm_state()
    open_f = np.full(2, gripper.finger_position_open(cls.width_m))
    closed_f = np.full(2, gripper.finger_position_closed(cls.width_m))
    x, y, zc = state.position_m
    z_grasp = grasp_tcp_z(cls, zc)
    tcp = sim.tcp_pose_world()
    start_xy = tcp[:2, 3]
    start_yaw = math.atan2(tcp[1, 0], tcp[0, 0])
    q = tool_down_ik(start_xy[0], start_xy[1], TRAVEL_TCP_Z_M, start_yaw, q)
    move_to(sim, q, open_f)
    q = travel(sim, q, (x, y), TRAVEL_TCP_Z_M, state.yaw_rad, open_f)
    # Down in two joint moves, the last one short: a long joint-space move swings the fingers
    # sideways on the way and would knock the block (its studs stand 57 mm high).
    above = tool_down_ik(x, y, z_grasp + approach_m, state.yaw_rad, q)
    move_to(sim, above, open_f)
    down = tool_down_ik(x, y, z_grasp, state.yaw_rad, above)
    move_to(sim, down, open_f)
    move_to(sim, down, closed_f, settle_steps=48)
    grasped = sim.grasped_block() == index
    lift = tool_down_ik(x, y, TRAVEL_TCP_Z_M, state.yaw_rad, down)
    move_to(sim, lift, closed_f)
    lifted = float(sim.ground_truth()[index].position_m[2] - zc)
    grasped = grasped and sim.grasped_block() == index
    # The block keeps its grasp offset: place its centre at the target.
    offset_z = z_grasp - zc
    px, py = place_xy
    z_place = place_surface_z + cls.height_m / 2 + offset_z + release_gap_m
    q = travel(sim, lift, (px, py), TRAVEL_TCP_Z_M, place_yaw, closed_f)
    above = tool_down_ik(px, py, z_place + approach_m, place_yaw, q)
    move_to(sim, above, closed_f)
    put = tool_down_ik(px, py, z_place, place_yaw, above)
    move_to(sim, put, closed_f)
    move_to(sim, put, open_f, settle_steps=48)
    up = tool_down_ik(px, py, z_place + approach_m, place_yaw, put)
    move_to(sim, up, open_f, settle_steps=120)
    return PickResult(grasped, lifted, sim.ground_truth()[index].position_m)
