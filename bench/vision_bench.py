#!/usr/bin/env python3
"""Vision benchmark: /vision against the simulation's ground truth, for both estimators.

Starts its own private roscore (use_sim_time), scripts/sim_node and, for each method
("fit" = the node's default, "report" = the report's vertex method), scripts/vision_node with
~method. For scene i it resets the simulation through /sim/reset (seed = --seed + i, --blocks
blocks), calls /vision once (the first round), reads /sim/ground_truth and matches every returned
block to the nearest true block (within 20 mm in world xy).

Figures per method: latency_ms_median (the /vision round trip from this process, which includes
waiting for a camera frame stamped after the request), pipeline_ms_median (the node's own
processing, from its log), cloud_cpu_ms_median (CPU time of the node's cloud thread alone: the
processing without the waits for the cores that other processes hold), center_err_mm_median / _p95 (world xy), yaw_err_deg_median / _p95
(modulo the class's symmetry), class_accuracy (returned blocks whose class is the true one),
first_round_recall (true blocks returned with the right class in the first call of a scene;
one unscored call warms the node up before the scenes),
false_positives (returned blocks with no true block within 20 mm; summed over the scenes),
unsure_share (returned blocks with more than one possible class: the client looks again at
them), possible_covers_true (matched blocks whose possible classes hold the true one) and
wrong_and_sure (matched blocks of a wrong class that vision was sure of: those would go to
another class's slot).

With --oracle (or when the node cannot serve because no detector weights are shipped) the same
figures are also measured in-process on SimWorld frames with a perfect detector made from the
segmentation image: the geometry alone, without the detector's errors.

Last line: one JSON object, the figures of the node's default method ("fit"), plus "methods"
with every method's figures (node and oracle runs), the noise, the scenes and the detector used.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

import record  # noqa: E402
from ur5_block_sorter import block_classes  # noqa: E402

MATCH_RADIUS_M = 0.02
METHODS = ("fit", "report")


def _quat_yaw(q) -> float:
    from ur5_block_sorter.frames import quaternion_to_yaw
    return quaternion_to_yaw(q.x, q.y, q.z, q.w)


class Scores:
    """Accumulates the matches of one method over the scenes."""

    def __init__(self) -> None:
        self.latency_ms: list[float] = []
        self.pipeline_ms: list[float] = []
        self.cloud_cpu_ms: list[float] = []
        self.centre_mm: list[float] = []
        self.yaw_deg: list[float] = []
        self.returned = 0
        self.right_class = 0
        self.recalled = 0
        self.truths = 0
        self.false_positives = 0
        self.errors: list[str] = []
        self.wrong_classes: list[tuple[str, str]] = []  # (true class, returned class)
        self.unsure = 0
        self.matched = 0
        self.covered = 0
        self.wrong_and_sure = 0

    def add(self, returned: list[tuple[str, float, float, float, tuple[str, ...]]],
            truth: list[tuple[str, float, float, float]]) -> None:
        """returned: (class, x, y, yaw, possible classes); truth: (class, x, y, yaw); world
        frame, metres / radians."""
        self.truths += len(truth)
        taken: set[int] = set()
        for name, x, y, yaw, possible in returned:
            self.returned += 1
            possible = tuple(possible) or (name,)
            self.unsure += len(set(possible)) > 1
            d = [math.hypot(x - t[1], y - t[2]) for t in truth]
            if not d or min(d) > MATCH_RADIUS_M:
                self.false_positives += 1
                continue
            k = int(np.argmin(d))
            t = truth[k]
            self.matched += 1
            self.covered += t[0] in possible
            self.wrong_and_sure += name != t[0] and len(set(possible)) == 1
            self.centre_mm.append(1e3 * d[k])
            sym = block_classes.block_class(t[0]).yaw_symmetry_rad
            self.yaw_deg.append(math.degrees(block_classes.yaw_error_rad(yaw, t[3], sym)))
            if name == t[0]:
                self.right_class += 1
                if k not in taken:
                    self.recalled += 1
                    taken.add(k)
            else:
                self.wrong_classes.append((t[0], name))

    def figures(self) -> dict:
        def q(values, p):
            return round(float(np.percentile(values, p)), 3) if values else None
        return {
            "latency_ms_median": q(self.latency_ms, 50),
            "pipeline_ms_median": q(self.pipeline_ms, 50),
            "cloud_cpu_ms_median": q(self.cloud_cpu_ms, 50),
            "center_err_mm_median": q(self.centre_mm, 50),
            "center_err_mm_p95": q(self.centre_mm, 95),
            "yaw_err_deg_median": q(self.yaw_deg, 50),
            "yaw_err_deg_p95": q(self.yaw_deg, 95),
            "class_accuracy": round(self.right_class / self.returned, 4) if self.returned else None,
            "first_round_recall": round(self.recalled / self.truths, 4) if self.truths else None,
            "false_positives": self.false_positives,
            "unsure_share": round(self.unsure / self.returned, 4) if self.returned else None,
            "possible_covers_true": round(self.covered / self.matched, 4) if self.matched else None,
            "wrong_and_sure": self.wrong_and_sure,
            "blocks_returned": self.returned,
            "blocks_true": self.truths,
            "wrong_classes": [f"{t} returned as {r}" for t, r in self.wrong_classes],
            **({"errors": self.errors[:5]} if self.errors else {}),
        }


def run_node_method(method: str, args, master, sim_env) -> Scores:
    """One vision_node with ~method against the running sim_node, over the scenes."""
    import rospy
    from ur5_block_sorter.testing.ros_harness import NodeProcess, python_node, script
    from ur5_block_sorter.srv import GetBlocks, SimGroundTruth, SimReset

    scores = Scores()
    log_path = args.out / f"vision_node_{method}.log"
    params = [f"_method:={method}", "_publish_debug:=false"]
    if args.weights:
        params.append(f"_weights:={args.weights}")
    node = NodeProcess(python_node(script("vision_node"), *params),
                       sim_env, log_path, name=f"vision_node_{method}").start()
    try:
        node.wait_for_service("/vision", 180)
        reset = rospy.ServiceProxy("/sim/reset", SimReset)
        truth_srv = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)
        vision = rospy.ServiceProxy("/vision", GetBlocks, persistent=True)
        try:  # one call before the scenes, not scored: the first call warms caches up
            reset(seed=args.seed, n_blocks=args.blocks, classes=[])
            vision()
        except rospy.ServiceException:
            pass
        for i in range(args.scenes):
            res = reset(seed=args.seed + i, n_blocks=args.blocks, classes=[])
            if not res.ok:
                raise RuntimeError(f"/sim/reset failed: {res.message}")
            gt = truth_srv()
            truth = [(n, p.position.x, p.position.y, _quat_yaw(p.orientation))
                     for n, p in zip(gt.class_names, gt.poses)]
            t0 = time.perf_counter()
            try:
                answer = vision()
            except rospy.ServiceException as exc:
                scores.errors.append(str(exc))
                scores.truths += len(truth)
                continue
            scores.latency_ms.append(1e3 * (time.perf_counter() - t0))
            possible = [tuple(c.names) for c in answer.possible_classes]
            returned = [(n, p.position.x, p.position.y, _quat_yaw(p.orientation),
                         possible[k] if k < len(possible) else ())
                        for k, (n, p) in enumerate(zip(answer.blocks_id, answer.poses))]
            scores.add(returned, truth)
        vision.close()
    finally:
        node.stop()
    log = log_path.read_text(errors="replace")
    scores.pipeline_ms = [float(m) for m in re.findall(r"total_ms (\d+(?:\.\d+)?)", log)]
    scores.cloud_cpu_ms = [float(m) for m in re.findall(r"cloud_cpu_ms (\d+(?:\.\d+)?)", log)]
    return scores


def run_oracle_method(method: str, args) -> Scores:
    """The pipeline in-process on SimWorld frames with the segmentation oracle as detector."""
    from ur5_block_sorter.sim import SimConfig, SimWorld
    from ur5_block_sorter.vision.pipeline import PipelineConfig, VisionPipeline
    from ur5_block_sorter.testing.synthetic import SegmentationOracle

    scores = Scores()
    world = SimWorld(SimConfig(depth_noise_sigma_m=args.noise, with_arm=False,
                               block_meshes=str(args.block_meshes) if args.block_meshes else None))
    try:
        for i in range(args.scenes):
            world.reset(seed=args.seed + i, n_blocks=args.blocks)
            frame = world.capture()
            gt = world.ground_truth()
            truth = [(g.class_name, float(g.position_m[0]), float(g.position_m[1]), float(g.yaw_rad)) for g in gt]
            pipe = VisionPipeline(SegmentationOracle(frame.segmentation, [g.class_name for g in gt]),
                                  PipelineConfig(method=method))
            t0 = time.perf_counter()
            result = pipe.process(frame.rgb, frame.points_cam, frame.intrinsics)
            scores.pipeline_ms.append(1e3 * (time.perf_counter() - t0))
            scores.cloud_cpu_ms.append(result.timings_ms["cloud_cpu_ms"])
            pipe.close()
            scores.add([(b.class_name, b.position_m[0], b.position_m[1], b.yaw_rad, b.possible_classes)
                        for b in result.blocks], truth)
    finally:
        world.close()
    return scores


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", type=int, default=10)
    p.add_argument("--blocks", type=int, default=8)
    p.add_argument("--noise", type=float, default=0.002, help="depth noise sigma (m)")
    p.add_argument("--camera-rate", type=float, default=1.0, help="sim camera rate (Hz, sim time; 1.0 as the system runs it)")
    p.add_argument("--oracle", action="store_true", help="also measure with a perfect detector, in-process")
    p.add_argument("--no-node", action="store_true", help="skip the ROS run (oracle figures only)")
    p.add_argument("--weights", type=Path, default=None, help="detector weights (default: the shipped ones)")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "vision")
    p.add_argument("--block-meshes", type=Path, default=None, metavar="DIR",
                   help="the simulation's blocks from these STL files (locosim's layout or flat)")
    record.add_option(p)
    args = p.parse_args()
    recording = record.begin(__file__, args.record, sys.argv[1:])
    args.out.mkdir(parents=True, exist_ok=True)
    if args.block_meshes:       # checked (and its convex parts made) before any node starts
        from ur5_block_sorter.sim.block_meshes import MeshError, prepare_model_set
        try:
            prepare_model_set(args.block_meshes)
        except MeshError as exc:
            sys.exit(f"vision_bench: --block-meshes: {exc}")

    from ur5_block_sorter.detector import DEFAULT_WEIGHTS
    weights = (args.weights or DEFAULT_WEIGHTS).exists()
    methods: dict[str, dict] = {}
    if not args.no_node:
        import rosgraph
        from ur5_block_sorter.testing.ros_harness import NodeProcess, RosMaster, python_node, script
        master = RosMaster(ros_home=args.out / "ros_home").start()
        import os
        os.environ.update(ROS_MASTER_URI=master.uri, ROS_HOME=str(master.ros_home), ROS_HOSTNAME="localhost")
        rosgraph.Master("/vision_bench", master_uri=master.uri).setParam("/use_sim_time", True)
        sim = None
        try:
            sim = NodeProcess(python_node(script("sim_node"), f"_blocks:={args.blocks}", f"_seed:={args.seed}",
                                          f"_noise:={args.noise}", f"_camera_rate:={args.camera_rate}",
                                          *([f"_block_meshes:={args.block_meshes.resolve()}"] if args.block_meshes else [])),
                              master.env, args.out / "sim_node.log", name="sim_node").start()
            sim.wait_for_service("/sim/reset", 120)
            import rospy
            rospy.init_node("vision_bench", anonymous=True, disable_signals=True)
            for method in METHODS:
                scores = run_node_method(method, args, master, master.env)
                methods[method] = scores.figures()
                print(f"node {method}: {json.dumps(methods[method])}", flush=True)
        finally:
            if sim is not None:
                sim.stop()
            master.stop()
    if args.oracle or args.no_node or not weights:
        for method in METHODS:
            scores = run_oracle_method(method, args)
            methods[f"oracle_{method}"] = scores.figures()
            print(f"oracle {method}: {json.dumps(methods[f'oracle_{method}'])}", flush=True)

    default = methods.get("fit") if weights and "fit" in methods else methods.get("oracle_fit", methods.get("fit"))
    summary = {k: default.get(k) for k in ("latency_ms_median", "center_err_mm_median", "center_err_mm_p95",
                                           "yaw_err_deg_median", "yaw_err_deg_p95", "class_accuracy",
                                           "first_round_recall", "false_positives", "unsure_share",
                                           "possible_covers_true", "wrong_and_sure")}
    summary.update(method="fit", source="node" if default is methods.get("fit") else "oracle",
                   detector=(str(args.weights or "shipped weights") if weights
                             else "no weights shipped: oracle figures"),
                   noise_m=args.noise, block_meshes=str(args.block_meshes) if args.block_meshes else None,
                   scenes=args.scenes, blocks=args.blocks, seed=args.seed, methods=methods)
    print(json.dumps(summary))
    if recording:
        recording.write(summary)


if __name__ == "__main__":
    main()
