#!/usr/bin/env python3
"""What a viewer costs: vision's markers and the movement node's tool path, against the answers
they go with, and vision's latency with its markers on and off.

Starts its own private roscore (use_sim_time), scripts/sim_node, scripts/movement_node and two
scripts/vision_node: one as the system runs it (/vision, publishing vision/markers), one with
~publish_markers false (its services remapped to /vision_quiet). For scene i it resets the
simulation (seed = --seed + i, --blocks blocks) and calls, in an order that alternates from
scene to scene, both vision nodes; then /movement_handler for the first block returned.

Figures: markers_after_answer_ms_median / _max (when vision/markers arrived here, less when the
/vision answer did: negative when the markers came first; target: within 50 ms), markers_per_answer
(median), tool_path_after_answer_ms_median / _max (the tool path of the served plan, after its
answer), vision_latency_ms_median_markers / _quiet (the /vision round trip of the two nodes on
the same scenes) and their difference, latency_change_ms (median of the per-scene differences;
"no measurable change" when it is within the scatter of the differences, latency_change_iqr_ms).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

import record  # noqa: E402


class Arrivals:
    """Messages of one topic with the wall time (time.monotonic) each arrived."""

    def __init__(self, rospy, topic: str, msg_type) -> None:
        self.got: list = []
        self.sub = rospy.Subscriber(topic, msg_type, lambda m: self.got.append((time.monotonic(), m)))

    def first_after(self, t0: float, fits=lambda m: True, timeout_s: float = 10.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for t, m in self.got:
                if t > t0 and fits(m):
                    return t, m
            time.sleep(0.002)
        return None


def _timed_call(proxy, **kwargs):
    t0 = time.monotonic()
    answer = proxy(**kwargs)
    return t0, time.monotonic(), answer


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", type=int, default=20)
    p.add_argument("--blocks", type=int, default=8)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "viz")
    record.add_option(p)
    args = p.parse_args()
    recording = record.begin(__file__, args.record, sys.argv[1:])
    args.out.mkdir(parents=True, exist_ok=True)

    import rosgraph
    from ur5_block_sorter.testing.ros_harness import NodeProcess, RosMaster, python_node, script
    master = RosMaster(ros_home=args.out / "ros_home").start()
    os.environ.update(ROS_MASTER_URI=master.uri, ROS_HOME=str(master.ros_home), ROS_HOSTNAME="localhost")
    rosgraph.Master("/viz_bench", master_uri=master.uri).setParam("/use_sim_time", True)
    nodes = []
    try:
        def start(script_name: str, label: str, *params: str) -> NodeProcess:
            node = NodeProcess(python_node(script(script_name), f"__name:={label}", *params), master.env,
                               args.out / f"{label}.log", name=label).start()
            nodes.append(node)
            return node
        start("sim_node", "sim_node", f"_blocks:={args.blocks}", f"_seed:={args.seed}").wait_for_service("/sim/reset", 120)
        start("movement_node", "movement_node").wait_for_service("/movement_handler", 60)
        start("vision_node", "vision_markers").wait_for_service("/vision", 180)
        start("vision_node", "vision_quiet", "_publish_markers:=false", "vision:=/vision_quiet",
              "vision/strip:=/vision_quiet/strip", "vision/debug_image:=/vision_quiet/debug_image"
              ).wait_for_service("/vision_quiet", 180)
        figures = measure(args)
    finally:
        for node in reversed(nodes):
            node.stop()
        master.stop()
    print(json.dumps(figures))
    if recording:
        recording.write(figures)


def measure(args) -> dict:
    import rospy
    from nav_msgs.msg import Path as NavPath
    from visualization_msgs.msg import MarkerArray
    from ur5_block_sorter.srv import GetBlocks, MovementHandler, SimReset
    rospy.init_node("viz_bench", anonymous=True, disable_signals=True)
    reset = rospy.ServiceProxy("/sim/reset", SimReset)
    loud = rospy.ServiceProxy("/vision", GetBlocks, persistent=True)
    quiet = rospy.ServiceProxy("/vision_quiet", GetBlocks, persistent=True)
    movement = rospy.ServiceProxy("/movement_handler", MovementHandler, persistent=True)
    markers = Arrivals(rospy, "/vision/markers", MarkerArray)
    paths = Arrivals(rospy, "/movement/tool_path", NavPath)
    reset(seed=args.seed, n_blocks=args.blocks, classes=[])
    loud(), quiet()                                # warm-up calls, not scored
    time.sleep(1.0)
    marker_ms, marker_counts, path_ms, lat_loud, lat_quiet, missing = [], [], [], [], [], 0
    for i in range(args.scenes):
        res = reset(seed=args.seed + i, n_blocks=args.blocks, classes=[])
        if not res.ok:
            raise RuntimeError(f"/sim/reset failed: {res.message}")
        order = (loud, quiet) if i % 2 == 0 else (quiet, loud)
        for proxy in order:
            t0, t1, answer = _timed_call(proxy)
            if proxy is quiet:
                lat_quiet.append(1e3 * (t1 - t0))
                continue
            lat_loud.append(1e3 * (t1 - t0))
            got = markers.first_after(t0, fits=lambda m: sum(x.ns == "blocks" for x in m.markers) == answer.n_blocks)
            if got is None:
                missing += 1
                continue
            marker_ms.append(1e3 * (got[0] - t1))
            marker_counts.append(len(got[1].markers))
            loud_answer = answer
        if not loud_answer.n_blocks:
            continue
        t0, t1, served = _timed_call(movement, pose=loud_answer.poses[0], block_id=loud_answer.blocks_id[0])
        got = paths.first_after(t0, fits=lambda m: len(m.poses) == len(served.path.points))
        if got is None:
            missing += 1
        else:
            path_ms.append(1e3 * (got[0] - t1))
        print(f"scene {args.seed + i}: markers {marker_ms[-1] if marker_ms else float('nan'):+.1f} ms, "
              f"tool path {path_ms[-1] if path_ms else float('nan'):+.1f} ms, latency {lat_loud[-1]:.0f} / "
              f"{lat_quiet[-1]:.0f} ms", flush=True)
    diff = np.array(lat_loud) - np.array(lat_quiet)
    q1, q3 = np.percentile(diff, [25, 75])
    return {"markers_after_answer_ms_median": round(float(np.median(marker_ms)), 1),
            "markers_after_answer_ms_max": round(float(np.max(marker_ms)), 1),
            "markers_per_answer": int(np.median(marker_counts)),
            "tool_path_after_answer_ms_median": round(float(np.median(path_ms)), 1),
            "tool_path_after_answer_ms_max": round(float(np.max(path_ms)), 1),
            "vision_latency_ms_median_markers": round(float(np.median(lat_loud)), 1),
            "vision_latency_ms_median_quiet": round(float(np.median(lat_quiet)), 1),
            "latency_change_ms": round(float(np.median(diff)), 1),
            "latency_change_iqr_ms": round(float(q3 - q1), 1),
            "missing": missing, "scenes": args.scenes, "blocks": args.blocks, "seed": args.seed}


if __name__ == "__main__":
    main()
