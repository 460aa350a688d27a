#!/usr/bin/env python3
"""Simulation benchmark: physics step, camera frame, real-time factor of sim_node.

  python bench/sim_bench.py --seed S [--duration 20] [--frames 10]

1. step_us: one physics step (240 Hz) of SimWorld with 8 blocks while the arm follows a joint
   path (servo, grasp check), no camera.
2. camera_ms_median: one camera frame at 1280x720 as sim_node makes it, with the arm moving:
   render (the renderer SimWorld picks), depth -> organised cloud, noise, and serialising the
   Image and PointCloud2 messages. camera_static_scene_ms_median: the same for a still scene,
   where SimWorld reuses the last render.
3. real_time_factor: sim_node over a private roscore at its defaults (camera 1 Hz of sim time,
   1280x720), with this process subscribed to the image and the cloud (so every frame is
   rendered, converted, published and received) while it streams a joint path (every joint
   swinging, commands at 50 Hz of sim time): simulated / wall seconds.
Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import io
import json
import statistics
import sys
import threading
import time
from pathlib import Path

import numpy as np

import record

ROOT = Path(__file__).resolve().parents[1]

PATH_A = [0.3, -1.2, -2.0, -1.5, -1.57, 2.9]
PATH_B = [-0.9, -0.8, -2.5, -1.4, -1.57, 3.9]


def bench_step(seed: int, meshes: str | None, n_steps: int = 2400) -> float:
    from ur5_block_sorter.sim import SimConfig, SimWorld
    with SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36, block_meshes=meshes)) as world:
        world.reset(seed=seed, n_blocks=8)
        targets = [PATH_A, PATH_B]
        k = 0
        t0 = time.perf_counter()
        for _ in range(n_steps):
            if not world.arm_moving():
                world.set_arm_command(targets[k % 2], [0.03, 0.03])
                k += 1
            world.step(1)
        return (time.perf_counter() - t0) / n_steps * 1e6


def bench_camera(seed: int, frames: int, meshes: str | None) -> tuple[float, float, str]:
    from sensor_msgs.msg import Image, PointCloud2, PointField
    from ur5_block_sorter.sim import SimConfig, SimWorld
    from ur5_block_sorter.ros.cloud_layout import CLOUD_FIELDS
    times, static = [], []
    with SimWorld(SimConfig(block_meshes=meshes)) as world:
        world.reset(seed=seed, n_blocks=8)
        world.capture()             # warm-up (EGL context, shaders)
        for k in range(2 * frames):
            moving = k < frames     # first with the arm moving (a fresh render every frame),
            if moving:              # then with a still scene (render reused, fresh noise)
                world.set_arm_command(PATH_A if k % 2 else PATH_B, [0.03, 0.03])
            t0 = time.perf_counter()
            f = world.capture(segmentation=False)
            h, w, _ = f.rgb.shape
            img = Image(height=h, width=w, encoding="rgb8", step=3 * w, data=f.rgb.tobytes())
            cloud = PointCloud2(height=h, width=w, point_step=16, row_step=16 * w, is_dense=False,
                                fields=[PointField(name=n, offset=o, datatype=PointField.FLOAT32, count=1)
                                        for n, o in CLOUD_FIELDS],
                                data=f.cloud_xyzrgb.tobytes())
            for msg in (img, cloud):
                msg.serialize(io.BytesIO())
            (times if moving else static).append((time.perf_counter() - t0) * 1e3)
            world.step(24)
            if k == frames - 1:
                world.set_arm_command(world.arm_state()[0], [0.03, 0.03])
                world.step(240)
        return statistics.median(times), statistics.median(static), world.renderer_name


def bench_node(seed: int, duration_s: float, meshes: str | None) -> dict:
    from ur5_block_sorter.testing.ros_harness import NodeProcess, RosMaster, python_node, script
    import os
    import tempfile
    master = RosMaster(ros_home=Path(tempfile.mkdtemp(prefix="sim_bench_"))).start()
    os.environ.update(ROS_MASTER_URI=master.uri, ROS_HOME=str(master.ros_home), ROS_HOSTNAME="localhost")
    node = None
    try:
        import rospy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Image, JointState, PointCloud2
        from std_msgs.msg import Float64MultiArray
        node = NodeProcess(python_node(script("sim_node"), f"_seed:={seed}",
                                       *([f"_block_meshes:={meshes}"] if meshes else [])), master.env,
                           master.ros_home / "sim_node.log").start()
        node.wait_for_service("/sim/reset", timeout_s=60)
        rospy.init_node("sim_bench", disable_signals=True)
        state = {"clock": 0.0, "q": None, "frames": 0, "clouds": 0}
        lock = threading.Lock()

        def on_clock(m):
            state["clock"] = m.clock.to_sec()

        def on_js(m):
            state["q"] = np.array(m.position[:6])

        def on_img(_m):
            state["frames"] += 1

        cloud_stamps: list[float] = []

        def on_cloud(m):
            state["clouds"] += 1
            cloud_stamps.append(m.header.stamp.to_sec())
        rospy.Subscriber("/clock", Clock, on_clock, queue_size=1)
        rospy.Subscriber("/ur5/joint_states", JointState, on_js, queue_size=1)
        rospy.Subscriber("/ur5/zed_node/left/image_rect_color", Image, on_img, queue_size=1)
        rospy.Subscriber("/ur5/zed_node/point_cloud/cloud_registered", PointCloud2, on_cloud, queue_size=1)
        pub = rospy.Publisher("/ur5/joint_group_pos_controller/command", Float64MultiArray, queue_size=1)
        deadline = time.monotonic() + 30
        while (pub.get_num_connections() == 0 or state["q"] is None or state["clouds"] == 0) \
                and time.monotonic() < deadline:
            time.sleep(0.05)
        # The joint path: every joint swings sinusoidally (period 4 s of sim time, within the
        # speed limit), streamed as position commands 50 times a second of sim time.
        mid, amp = (np.array(PATH_A) + np.array(PATH_B)) / 2, (np.array(PATH_A) - np.array(PATH_B)) / 2
        period = 4.0

        def q_at(t: float) -> list[float]:
            return (mid + amp * np.sin(2 * np.pi * t / period)).tolist() + [0.03, 0.03]
        with lock:
            sim0, wall0, frames0 = state["clock"], time.monotonic(), state["clouds"]
        moves = 0
        last_sent = -1.0
        while time.monotonic() - wall0 < duration_s:
            t = state["clock"] - sim0
            if t - last_sent >= 0.02:
                pub.publish(Float64MultiArray(data=q_at(t + 0.02)))
                last_sent = t
                moves += 1
            time.sleep(0.002)
        sim1, wall1, frames1 = state["clock"], time.monotonic(), state["clouds"]
        costs = [line for line in node.log().splitlines() if "per simulated second" in line]
        rospy.signal_shutdown("bench done")
        return {"real_time_factor": (sim1 - sim0) / (wall1 - wall0), "node_sim_s": sim1 - sim0,
                "node_wall_s": wall1 - wall0, "node_clouds_received": frames1 - frames0,
                "node_commands_sent": moves,
                "node_camera_hz_sim": len(cloud_stamps) / max(sim1 - sim0, 1e-9),
                "node_cost_report": costs[-1].split("sim_node: ")[-1] if costs else ""}
    finally:
        if node is not None:
            node.stop()
        master.stop()


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=20.0, help="wall seconds of the node run")
    p.add_argument("--frames", type=int, default=10)
    p.add_argument("--block-meshes", default=None, metavar="DIR",
                   help="the simulation's blocks from these STL files (locosim's layout or flat)")
    record.add_option(p)
    args = p.parse_args(argv)
    recording = record.begin(__file__, args.record, argv)
    meshes = None
    if args.block_meshes:
        from ur5_block_sorter.sim.block_meshes import MeshError, prepare_model_set
        try:
            prepare_model_set(args.block_meshes)       # checked and cached before the runs
        except MeshError as exc:
            p.error(f"--block-meshes: {exc}")
        meshes = str(Path(args.block_meshes).resolve())
    step_us = bench_step(args.seed, meshes)
    camera_ms, static_ms, renderer = bench_camera(args.seed, args.frames, meshes)
    node = bench_node(args.seed, args.duration, meshes)
    result = {"real_time_factor": round(node.pop("real_time_factor"), 3),
              "camera_ms_median": round(camera_ms, 1),
              "camera_static_scene_ms_median": round(static_ms, 1), "step_us": round(step_us, 1),
              "renderer": renderer, "seed": args.seed, "block_meshes": meshes, **{k: (round(v, 3) if isinstance(v, float) else v)
                                                          for k, v in node.items()}}
    print(json.dumps(result))
    if recording:
        recording.write(result)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
