#!/usr/bin/env python3
"""The course's KPIs, as its students deliver them, over seeded scenes of the whole system
(scripts/start_system, as e2e_bench runs it):

- 1-1, time to detect one block: on scenes of one block, the client's first /vision call, from
  its request to the answer;
- 1-2, time to move it from the moment it is identified: on the same scenes, from that answer to
  the end of the block's path in its slot (the plan, the pick, the carry, the release, the rise);
- 2-1, time to move one block of each class: on scenes of the 11 classes, one block each, the
  client's episode from its first move to its end (every block in its slot, the strip checked).

Each KPI is given in simulated seconds and in wall seconds apart (the simulation runs faster than
real time while something moves, at real time while the robot waits for its software), median
and worst over the scenes, with the share of those scenes' blocks in their slots. The 1-block
scenes are seeds --seed .. --seed + --scenes - 1, the 11-block scenes the next --class-scenes
seeds. Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import record  # noqa: E402
from e2e_bench import ROOT, run_scene  # noqa: E402

#: Blocks of a KPI 2-1 scene: one of each of the course's 11 classes.
EACH_CLASS_BLOCKS = 11
#: "[INFO] [wall, sim]: ..." lines of the client's log.
_STAMPED = re.compile(r"^\[INFO\] \[(?P<wall>[\d.]+), (?P<sim>[\d.]+)\]: (?P<text>.*)$")
_VISION = re.compile(r"client: /vision answered in (?P<sim>[\d.]+) s \((?P<wall_ms>[\d.]+) ms wall\)")
_PLACED = re.compile(r"\[round \d+\] \S+ +\(.*\) yaw .* -> slot ")


def one_block_times(client_log: str) -> dict | None:
    """KPI 1-1 and 1-2 of one scene from the client's log: the first /vision call's simulated and
    wall seconds, and from its answer to the first placement's end; None when either is missing."""
    lines = [m for m in (_STAMPED.match(line) for line in client_log.splitlines()) if m]
    answer = next(((m, v) for m in lines for v in [_VISION.search(m["text"])] if v), None)
    if answer is None:
        return None
    m, v = answer
    placed = next((p for p in lines if float(p["wall"]) >= float(m["wall"]) and _PLACED.search(p["text"])), None)
    if placed is None:
        return None
    return {"detect_sim_s": float(v["sim"]), "detect_wall_s": float(v["wall_ms"]) / 1e3,
            "move_sim_s": float(placed["sim"]) - float(m["sim"]),
            "move_wall_s": float(placed["wall"]) - float(m["wall"])}


def summary(values: list[float]) -> dict:
    return {"median": round(statistics.median(values), 3), "worst": round(max(values), 3)} if values else {}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", type=int, default=10, help="scenes of one block (KPI 1-1, 1-2)")
    p.add_argument("--class-scenes", type=int, default=3, help="scenes of one block of each class (KPI 2-1)")
    p.add_argument("--timeout", type=float, default=900.0, help="wall seconds per episode")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "kpi")
    record.add_option(p)
    args = p.parse_args()
    recording = record.begin(__file__, args.record, sys.argv[1:])
    for sub in ("one_block", "each_class"):
        (args.out / sub).mkdir(parents=True, exist_ok=True)

    singles, single_ok, single_n = [], 0, 0
    for i in range(args.scenes):
        seed = args.seed + i
        report = run_scene(seed, 1, args.out / "one_block", 0.002, args.timeout)
        single_ok += sum(b["success"] for b in report.get("blocks", []))
        single_n += len(report.get("blocks", []))
        log = args.out / "one_block" / f"seed_{seed}" / "client_node.log"
        times = one_block_times(log.read_text()) if log.exists() else None
        print(f"seed {seed} (1 block): {times}", flush=True)
        if times:
            singles.append(times)
    classes, class_ok, class_n = [], 0, 0
    for i in range(args.class_scenes):
        seed = args.seed + args.scenes + i
        report = run_scene(seed, EACH_CLASS_BLOCKS, args.out / "each_class", 0.002, args.timeout)
        ok = sum(b["success"] for b in report.get("blocks", []))
        class_ok, class_n = class_ok + ok, class_n + len(report.get("blocks", []))
        print(f"seed {seed} (11 classes): {ok}/{len(report.get('blocks', []))} in their slots, "
              f"{report.get('episode_sim_s', 0):.1f} s simulated, {report.get('episode_wall_s', 0):.1f} s wall", flush=True)
        if "episode_sim_s" in report:
            classes.append((report["episode_sim_s"], report["episode_wall_s"]))
    figures = {
        "kpi_1_1_detect_one_block": {"sim_s": summary([t["detect_sim_s"] for t in singles]),
                                     "wall_s": summary([t["detect_wall_s"] for t in singles])},
        "kpi_1_2_move_one_block": {"sim_s": summary([t["move_sim_s"] for t in singles]),
                                   "wall_s": summary([t["move_wall_s"] for t in singles]),
                                   "success": single_ok / single_n if single_n else None},
        "kpi_2_1_move_one_of_each_class": {"sim_s": summary([c[0] for c in classes]),
                                           "wall_s": summary([c[1] for c in classes]),
                                           "success": class_ok / class_n if class_n else None},
        "scenes_one_block": args.scenes, "scenes_each_class": args.class_scenes, "seed": args.seed,
    }
    print(json.dumps(figures))
    if recording:
        recording.write(figures)


if __name__ == "__main__":
    main()
