#!/usr/bin/env python3
"""Simulation benchmark: physics step, camera frame, real-time factor of sim_node.

  python bench/sim_bench.py --seed S [--duration 20] [--frames 10]

1. step_us: one physics step (240 Hz) of SimWorld with 8 blocks while the arm follows a joint
   path (servo, grasp check), no camera.
2. camera_ms_median: one camera frame at 1280x720 as sim_node makes it: render (the renderer
   SimWorld picks), depth -> organised cloud, noise, and serialising the Image and PointCloud2
   messages.
3. real_time_factor: sim_node over a private roscore at its defaults (camera 1 Hz of sim time,
   1280x720), with this process subscribed to the image and the cloud and commanding a joint
   path back and forth (each arrival also triggers a frame): simulated / wall seconds.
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

PATH_A = [0.3, -1.2, -2.0, -1.5, -1.57, 2.9]
PATH_B = [-0.9, -0.8, -2.5, -1.4, -1.57, 3.9]


def bench_step(seed: int, n_steps: int = 2400) -> float:
    from ur5_block_sorter.sim import SimConfig, SimWorld
    with SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36)) as world:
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


def bench_camera(seed: int, frames: int) -> tuple[float, str]:
    from sensor_msgs.msg import Image, PointCloud2, PointField
    from ur5_block_sorter.sim import SimConfig, SimWorld
    from ur5_block_sorter.sim.ros_convert import CLOUD_FIELDS, cloud_bytes
    times = []
    with SimWorld(SimConfig()) as world:
        world.reset(seed=seed, n_blocks=8)
        world.capture()             # warm-up (EGL context, shaders)
        for _ in range(frames):
            t0 = time.perf_counter()
            f = world.capture()
            h, w, _ = f.rgb.shape
            img = Image(height=h, width=w, encoding="rgb8", step=3 * w, data=f.rgb.tobytes())
            cloud = PointCloud2(height=h, width=w, point_step=16, row_step=16 * w, is_dense=False,
                                fields=[PointField(name=n, offset=o, datatype=7, count=1) for n, o in CLOUD_FIELDS],
                                data=cloud_bytes(f.points_cam, f.rgb))
            for msg in (img, cloud):
                msg.serialize(io.BytesIO())
            times.append((time.perf_counter() - t0) * 1e3)
            world.step(24)
        return statistics.median(times), world.renderer_name


def bench_node(seed: int, duration_s: float) -> dict:
    from ros_harness import NodeProcess, RosMaster, python_node, script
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
        node = NodeProcess(python_node(script("sim_node"), f"_seed:={seed}"), master.env,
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

        def on_cloud(_m):
            state["clouds"] += 1
        rospy.Subscriber("/clock", Clock, on_clock, queue_size=1)
        rospy.Subscriber("/ur5/joint_states", JointState, on_js, queue_size=1)
        rospy.Subscriber("/ur5/zed_node/left/image_rect_color", Image, on_img, queue_size=1)
        rospy.Subscriber("/ur5/zed_node/point_cloud/cloud_registered", PointCloud2, on_cloud, queue_size=1)
        pub = rospy.Publisher("/ur5/joint_group_pos_controller/command", Float64MultiArray, queue_size=1)
        deadline = time.monotonic() + 30
        while (pub.get_num_connections() == 0 or state["q"] is None or state["clouds"] == 0) \
                and time.monotonic() < deadline:
            time.sleep(0.05)
        targets = [PATH_A, PATH_B]
        k = 0
        pub.publish(Float64MultiArray(data=targets[0] + [0.03, 0.03]))
        with lock:
            sim0, wall0, frames0 = state["clock"], time.monotonic(), state["clouds"]
        moves = 0
        while time.monotonic() - wall0 < duration_s:
            q = state["q"]
            if q is not None and np.abs(q - targets[k % 2]).max() < 2e-3:
                k += 1
                moves += 1
                pub.publish(Float64MultiArray(data=targets[k % 2] + [0.03, 0.03]))
            time.sleep(0.01)
        sim1, wall1, frames1 = state["clock"], time.monotonic(), state["clouds"]
        rospy.signal_shutdown("bench done")
        return {"real_time_factor": (sim1 - sim0) / (wall1 - wall0), "node_sim_s": sim1 - sim0,
                "node_wall_s": wall1 - wall0, "node_clouds_received": frames1 - frames0,
                "node_path_moves": moves}
    finally:
        if node is not None:
            node.stop()
        master.stop()


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=20.0, help="wall seconds of the node run")
    p.add_argument("--frames", type=int, default=10)
    args = p.parse_args(argv)
    step_us = bench_step(args.seed)
    camera_ms, renderer = bench_camera(args.seed, args.frames)
    node = bench_node(args.seed, args.duration)
    result = {"real_time_factor": round(node.pop("real_time_factor"), 3),
              "camera_ms_median": round(camera_ms, 1), "step_us": round(step_us, 1),
              "renderer": renderer, "seed": args.seed, **{k: (round(v, 3) if isinstance(v, float) else v)
                                                          for k, v in node.items()}}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
