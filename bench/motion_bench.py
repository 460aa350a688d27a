#!/usr/bin/env python3
"""Benchmark of the motion planner (issue 3): over N random block poses on the reachable table
(x in [0.05, 0.95], y in [0.2, 0.75], outside 0.1 m of the base axis at (0.5, 0.35); random class
and yaw), starting from world.HOME_Q_RAD and chaining each plan from the last one's end.

Measures the C++ planner called from Python (plan_ms_median), the
cost of one differential-kinematics step (step_us), the worst tracking errors (desired Cartesian
path vs direct kinematics of the output joints), the highest joint speed between consecutive
points and the highest joint acceleration at a point (the change of speed over the mean of the
two intervals), per joint, beside the planner's limits, the plan duration (median, p95, max),
the smallest distance of the wrist centre from the base axis while travelling at STD_HEIGHT
(travel_wrist_radius_min_m), and the same figures on the report's circle route alone
(circle_route: polar_route off), which shows what the polar route gains and that it keeps the
wrist at least as far from the shoulder singularity and the failures (failure_reasons counts them by cause;
failures_without_collision_checks repeats the C++ run with the back-wall and gripper-vs-strip
checks switched off, i.e. what reach, joint limits and grasp geometry alone refuse). Last line:
one JSON object.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

import record
from ur5_block_sorter import block_classes, frames, ur5_motion, world
from ur5_block_sorter.motion import planning
from ur5_block_sorter.motion.request import block_target_from_world


def random_poses(n: int, rng: np.random.Generator):
    out = []
    while len(out) < n:
        x, y = rng.uniform(0.05, 0.95), rng.uniform(0.2, 0.75)
        if math.hypot(x - 0.5, y - 0.35) <= 0.1:
            continue
        cls = block_classes.BLOCK_CLASSES[int(rng.integers(len(block_classes.BLOCK_CLASSES)))]
        out.append(((x, y, cls.rest_centre_z_m), float(rng.uniform(-math.pi, math.pi)), cls.name))
    return out


def step_cost_us(n: int = 20000) -> float:
    """One CLIK step (kinematics, Jacobian, damped solve, integration) along a 0.2 m line."""
    q0 = np.array(world.HOME_Q_RAD)
    p0, quat = ur5_motion.tool_pose(q0)
    s = np.linspace(0, 1, n)[:, None]
    pos = p0 + s * np.array([0.2, -0.1, 0.0])
    quats = np.tile(quat, (n, 1))
    best = math.inf
    for _ in range(3):
        t = time.perf_counter()
        ur5_motion.track_path(q0, pos, quats)
        best = min(best, time.perf_counter() - t)
    return best / (n - 1) * 1e6


TRAVEL = {i for i, n in enumerate(ur5_motion.SEGMENT_NAMES)
          if n in ("to_circle", "circle", "to_block", "to_circle_2", "circle_2", "to_slot")}


def travel_wrist_radius_m(path, model) -> float:
    """Smallest distance (m) of the wrist centre (flange - d6 z_flange) from the base axis over
    the path's travel segments at STD_HEIGHT: how near the shoulder singularity the route goes."""
    d6 = float(model.d[5])
    radii = [np.linalg.norm((t[:3, 3] - d6 * t[:3, 2])[:2])
             for i, seg in enumerate(path.segment) if seg in TRAVEL
             for t in [ur5_motion.direct_kinematics(path.positions[i, :6], model)]]
    return float(min(radii)) if radii else math.inf


def chained_run(poses, params):
    """(plan durations, smallest travel wrist radius, failures) of the chained run with params."""
    model = ur5_motion.Ur5Model.course()
    q, fingers, durations, radius, failures = np.array(world.HOME_Q_RAD), np.zeros(2), [], math.inf, 0
    for position, yaw, name in poses:
        target = block_target_from_world(position, frames.yaw_to_quaternion(yaw), name)
        try:
            path = planning.plan_for_target(q, fingers, target, params=params)
        except (ValueError, ur5_motion.PlanningError):
            failures += 1
            continue
        durations.append(float(path.times[-1]))
        radius = min(radius, travel_wrist_radius_m(path, model))
        q, fingers = path.positions[-1, :6], path.positions[-1, 6:]
    return durations, radius, failures


def kinematic_only_failures(poses) -> int:
    """Failures of the same chained run with the wall and gripper collision checks switched off
    (what reach, joint limits and tracking alone refuse)."""
    params = ur5_motion.PlannerParams()
    params.wall_clearance_m = -1.0
    params.gripper_clearance_m = -1.0
    return chained_run(poses, params)[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n", type=int, default=100, help="number of block poses (>= 100 for the figures)")
    record.add_option(ap)
    args = ap.parse_args()
    recording = record.begin(__file__, args.record, sys.argv[1:])

    rng = np.random.default_rng(args.seed)
    poses = random_poses(args.n, rng)
    q, fingers = np.array(world.HOME_Q_RAD), np.zeros(2)
    plan_ms, durations = [], []
    max_pos = max_rot = max_speed = 0.0
    max_accel = np.zeros(6)
    failures = []
    for i, (position, yaw, name) in enumerate(poses):
        target = block_target_from_world(position, frames.yaw_to_quaternion(yaw), name)
        t0 = time.perf_counter()
        try:
            path = planning.plan_for_target(q, fingers, target)
        except (ValueError, ur5_motion.PlanningError) as exc:
            failures.append(f"{i}: {name} at {position}: {exc}")
            continue
        ms = (time.perf_counter() - t0) * 1e3
        plan_ms.append(ms)
        metrics = planning.measure(path)
        max_pos = max(max_pos, metrics.max_pos_err_m)
        max_rot = max(max_rot, metrics.max_rot_err_rad)
        max_speed = max(max_speed, metrics.max_joint_speed)
        max_accel = np.maximum(max_accel, metrics.max_joint_accel_by_joint)
        durations.append(metrics.duration_s)
        q, fingers = path.positions[-1, :6], path.positions[-1, 6:]

    for line in failures:
        print("failure:", line, file=sys.stderr)
    reasons: dict[str, int] = {}
    for line in failures:
        text = line.split(": ", 2)[-1]
        key = ("gripper vs strip/wall" if "gripper would hit" in text else
               "forearm vs back wall" if "forearm" in text else
               "pads above a thin block" if "pads would pass" in text else
               "lean limit" if "lean more" in text else
               "joint limits" if "joint limits" in text else
               "tracking" if "cannot follow" in text else "other")
        reasons[key] = reasons.get(key, 0) + 1
    kinematic_failures = kinematic_only_failures(poses)
    default_params = ur5_motion.PlannerParams()
    _, wrist_radius, _ = chained_run(poses, default_params)
    circle_params = ur5_motion.PlannerParams()
    circle_params.polar_route = False
    circle_durations, circle_wrist_radius, circle_failures = chained_run(poses, circle_params)
    result = {
        "seed": args.seed,
        "n_poses": len(poses),
        "plan_ms_median": round(float(np.median(plan_ms)), 3),
        "step_us": round(step_cost_us(), 3),
        "max_pos_err_mm": round(max_pos * 1e3, 4),
        "max_rot_err_deg": round(math.degrees(max_rot), 4),
        "max_joint_speed": round(max_speed, 4),
        "max_joint_accel": [round(v, 4) for v in max_accel],
        "joint_speed_limit": default_params.max_joint_speed,
        "joint_accel_limit": [default_params.max_joint_accel] * 3 + [default_params.max_wrist_accel] * 3,
        "travel_wrist_radius_min_m": round(wrist_radius, 4),
        "circle_route": {"plan_duration_s_median": round(float(np.median(circle_durations)), 3),
                         "travel_wrist_radius_min_m": round(circle_wrist_radius, 4),
                         "failures": circle_failures},
        "plan_duration_s_median": round(float(np.median(durations)), 3),
        "plan_duration_s_p95": round(float(np.percentile(durations, 95)), 3),
        "plan_duration_s_max": round(float(np.max(durations)), 3),
        "failures": len(failures),
        "failure_reasons": reasons,
        "failures_without_collision_checks": kinematic_failures,
    }
    print(json.dumps(result))
    if recording:
        recording.write(result)


if __name__ == "__main__":
    main()
