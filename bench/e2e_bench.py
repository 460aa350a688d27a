#!/usr/bin/env python3
"""End-to-end benchmark: whole episodes, headless, judged by the simulation's ground truth.

For scene i (seed = --seed + i) it runs scripts/start_system with --blocks B on a private master
port and reads its report.json: a block succeeds when it rests on the strip within 1 cm of its
class slot's centre and 5 degrees of the slot's yaw (modulo symmetry).

Last line, JSON: success_rate, blocks, sim_s_per_block, wall_s_per_block, real_time_factor,
vision_rounds_per_block, wrong_slot (blocks resting in another class's slot), unreachable
(blocks left off their slot after the planner refused them as unreachable), rejected (blocks
resting in the reject tray: vision could not tell their class), looks_again_per_block (the
client's moves of a block to a look-again spot, per block), sim_s_per_block_no_look (the same
figure over the scenes that needed no look again), peak_rss_mb (all nodes together), plus
scenes and failures; knocks_per_block (ground truth: placed blocks that left their slot unheld,
set again or not) with the first knocks' descriptions (what touched the block then),
set_again_per_block (the client's own settings again after it looked at the strip) and
camera_agrees (the share of blocks whose camera confirmation, in the client's summary, says what
the ground truth says: in the slot or not). --poses any starts each scene with blocks lying on a
side or upside down (start_system --poses); start_faces counts the blocks by the face they rested
on at the start (ground truth: bottom, side, top), success_by_start_face the share of each
placed, and a block counts as placed only upright in its slot. --load N runs N busy processes (one core each)
beside the episodes, to see whether the outcome depends on the machine's load. Times are
those of the episodes: the client's cascade from its first move to its end; the client
process's own start-up (imports, before its first move) is given apart, per episode, as
client_startup_sim_s_mean.

--design FILE builds that structure in each scene instead (start_system --design: its materials
and --distractors more blocks, none over its site). The figures then: built_rate (scenes whose
every block stood within 3 mm and 3 deg of its design pose 10 s after the end),
blocks_as_designed, how far off the blocks stood, sim_s_per_block and sim_s_per_scene (the
course's KPI: the whole build), and the client's stops with their reasons.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import socket
import subprocess
import sys
from pathlib import Path

import record

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_scene(seed: int, blocks: int, out_dir: Path, noise: float, timeout_s: float,
              block_meshes: Path | None = None, bag: bool = False, poses: str = "upright",
              design: str | None = None, distractors: int = 2) -> dict:
    run_dir = out_dir / f"seed_{seed}"
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{_free_port()}")
    scene = (["--design", design, "--distractors", str(distractors)] if design
             else ["--blocks", str(blocks), "--poses", poses])
    argv = [sys.executable, str(ROOT / "scripts" / "start_system"), "--seed", str(seed), *scene,
            "--noise", str(noise), "--run-dir", str(run_dir),
            "--timeout", str(timeout_s)] + (["--block-meshes", str(block_meshes)] if block_meshes else []) \
        + (["--record", str(out_dir / f"seed_{seed}.bag")] if bag else [])
    with open(out_dir / f"seed_{seed}.out", "w") as log:
        subprocess.run(argv, env=env, stdout=log, stderr=subprocess.STDOUT, timeout=timeout_s + 120)
    report_path = run_dir / "report.json"
    if not report_path.exists():
        return {"seed": seed, "error": f"no report; see {out_dir / f'seed_{seed}.out'}"}
    return json.loads(report_path.read_text())


@contextlib.contextmanager
def busy_processes(n: int):
    """n processes that each keep one core busy, for the duration of the block."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield procs
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


def scene_outcomes(report: dict) -> dict:
    """Counts of one scene's report: wrong_slot (blocks resting in another class's slot, by the
    ground truth of their final poses) and unreachable (blocks left off their slot whose class
    the planner refused as unreachable in some round)."""
    from ur5_block_sorter.client.places import in_reject_tray
    from ur5_block_sorter.evaluation import TruePose, in_wrong_slot
    wrong = unreachable = rejected = 0
    refused = {s["class"] for s in report.get("skipped", []) if "unreachable" in s.get("message", "")}
    for b in report.get("blocks", []):
        final = b.get("final")
        if final is not None:
            wrong += in_wrong_slot(TruePose(b["class"], tuple(final["position_m"]), final["yaw_rad"]))
            rejected += in_reject_tray(final["position_m"][:2])
        unreachable += (not b["success"]) and b["class"] in refused
    checked = [b for b in report.get("blocks", []) if b.get("camera_confirmed") is not None]
    return {"wrong_slot": wrong, "unreachable": unreachable, "rejected": rejected,
            "looks_again": len(report.get("looks_again", [])),
            "knocks": list(report.get("knocks", [])),
            "set_again": sum(b.get("set_again", 0) for b in report.get("blocks", [])),
            "camera_checked": len(checked),
            "camera_agrees": sum(b["camera_confirmed"] == b["success"] for b in checked)}


def start_faces(reports: list[dict]) -> dict[str, int]:
    """How many blocks of the scenes rested on each face at the start (the reports' true_start)."""
    from ur5_block_sorter.block_pose import FACES
    counts = dict.fromkeys(FACES, 0)
    for r in reports:
        for b in r.get("blocks", []):
            face = b.get("true_start", {}).get("face", "")
            counts[face] = counts.get(face, 0) + 1
    return counts


def success_by_start_face(reports: list[dict]) -> dict[str, float | None]:
    """Per face a block rested on at the start (bottom, side, top): the share of those blocks
    placed (upright in their slot at the end); None for a face no block started on."""
    from ur5_block_sorter.block_pose import FACES
    started, placed = dict.fromkeys(FACES, 0), dict.fromkeys(FACES, 0)
    for r in reports:
        for b in r.get("blocks", []):
            face = b.get("true_start", {}).get("face", "")
            started[face] = started.get(face, 0) + 1
            placed[face] = placed.get(face, 0) + bool(b.get("success"))
    return {face: (placed[face] / n if n else None) for face, n in started.items()}


def design_figures(reports: list[dict], design: str, distractors: int) -> dict:
    """The figures of a build benchmark (--design): scenes whose structure stood as designed
    (every block within 3 mm and 3 deg, start_system --settle-s after the end), the share of
    design blocks so, how far off they stood, the time per block and per scene (the course's
    KPI: the whole build), and the client's refusals."""
    blocks = [b for r in reports for b in r.get("blocks", [])]
    matched = [b for b in blocks if b["final_m"] is not None]
    n = len(blocks)
    sim_s = sum(r.get("episode_sim_s", 0.0) for r in reports)
    wall_s = sum(r.get("episode_wall_s", 0.0) for r in reports)
    return {
        "built_rate": sum(bool(r.get("built")) for r in reports) / len(reports) if reports else 0.0,
        "built": sum(bool(r.get("built")) for r in reports),
        "blocks_as_designed": sum(b["as_designed"] for b in blocks) / n if n else 0.0,
        "blocks": n,
        "off_mm_median": statistics.median(b["off_mm"] for b in matched) if matched else None,
        "off_mm_max_built": max((b["off_mm"] for r in reports if r.get("built") for b in r["blocks"]), default=None),
        "yaw_off_deg_max_built": max((b["yaw_off_deg"] for r in reports if r.get("built") for b in r["blocks"]),
                                     default=None),
        "sim_s_per_block": sim_s / n if n else None,
        "sim_s_per_scene": sim_s / len(reports) if reports else None,
        "wall_s_per_scene": wall_s / len(reports) if reports else None,
        "vision_rounds_per_scene": sum(r.get("vision_rounds", 0) for r in reports) / len(reports) if reports else None,
        "client_finished": sum(bool(r.get("finished")) for r in reports),
        "client_stops": [f"seed {r.get('seed')}: {r.get('reason')}" for r in reports if not r.get("finished")][:10],
        "knocks": sum(len(r.get("knocks", [])) for r in reports),
        "design": design,
        "distractors": distractors,
        "scenes": len(reports),
        "failures": sum("error" in r for r in reports),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scenes", type=int, default=3)
    p.add_argument("--blocks", type=int, default=8)
    p.add_argument("--noise", type=float, default=0.002)
    p.add_argument("--poses", choices=("upright", "any"), default="upright",
                   help="upright (default): every block on its bottom; any: each on its bottom, a lateral side or "
                        "its top (start_system --poses)")
    p.add_argument("--timeout", type=float, default=900.0, help="wall seconds per episode")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "e2e")
    p.add_argument("--bag", action="store_true",
                   help="keep a rosbag of each episode (OUT/seed_<S>.bag: joint states, commands, paths, /rosout)")
    p.add_argument("--block-meshes", type=Path, default=None, metavar="DIR",
                   help="the simulation's blocks from these STL files (locosim's layout or flat)")
    p.add_argument("--load", type=int, default=0, metavar="N",
                   help="N busy processes (one core each) beside the episodes")
    p.add_argument("--design", default=None, metavar="FILE",
                   help="build this structure in each scene (a design file or a shipped design's name; "
                        "start_system --design) instead of sorting; --blocks and --poses are then unused")
    p.add_argument("--distractors", type=int, default=2, help="with --design: blocks beside the materials")
    record.add_option(p)
    args = p.parse_args()
    recording = record.begin(__file__, args.record, sys.argv[1:])
    if not 0 <= args.load <= 64:
        sys.exit(f"e2e_bench: --load {args.load} is out of range: allowed 0 .. 64")
    if not 0 <= args.distractors <= 10:
        sys.exit(f"e2e_bench: --distractors {args.distractors} is out of range: allowed 0 .. 10")
    args.out.mkdir(parents=True, exist_ok=True)
    if args.block_meshes:      # checked once, before any episode (each start_system checks again, cached)
        from ur5_block_sorter.sim.block_meshes import MeshError, prepare_model_set
        try:
            prepare_model_set(args.block_meshes)
        except MeshError as exc:
            sys.exit(f"e2e_bench: --block-meshes: {exc}")

    reports = []
    if args.design:
        with busy_processes(args.load):
            for i in range(args.scenes):
                report = run_scene(args.seed + i, args.blocks, args.out, args.noise, args.timeout, args.block_meshes,
                                   args.bag, design=args.design, distractors=args.distractors)
                reports.append(report)
                good = sum(b["as_designed"] for b in report.get("blocks", []))
                print(f"seed {args.seed + i}: {good}/{len(report.get('blocks', []))} blocks as designed; "
                      f"{'BUILT' if report.get('built') else 'not built'}; {report.get('reason', '')}"
                      f"{'  ERROR ' + report['error'] if 'error' in report else ''}", flush=True)
        figures = {**design_figures(reports, args.design, args.distractors), "load": args.load}
        print(json.dumps(figures))
        if recording:
            recording.write(figures)
        return
    with busy_processes(args.load):
        for i in range(args.scenes):
            report = run_scene(args.seed + i, args.blocks, args.out, args.noise, args.timeout, args.block_meshes,
                               args.bag, args.poses)
            reports.append(report)
            ok = sum(b["success"] for b in report.get("blocks", []))
            o = scene_outcomes(report)
            extra = "".join([f"; {len(o['knocks'])} knocked" if o["knocks"] else "",
                             f"; {o['set_again']} set again" if o["set_again"] else "",
                             f"; camera {o['camera_agrees']}/{o['camera_checked']} as the ground truth"
                             if o["camera_checked"] and o["camera_agrees"] < o["camera_checked"] else ""])
            print(f"seed {args.seed + i}: {ok}/{len(report.get('blocks', []))} blocks in their slots{extra}"
                  f"{'  ERROR ' + report['error'] if 'error' in report else ''}", flush=True)

    n_blocks = args.scenes * args.blocks
    n_ok = sum(b["success"] for r in reports for b in r.get("blocks", []))
    sim_s = sum(r.get("episode_sim_s", 0.0) for r in reports)
    wall_s = sum(r.get("episode_wall_s", 0.0) for r in reports)
    rounds = sum(r.get("vision_rounds", 0) for r in reports)
    outcomes = [scene_outcomes(r) for r in reports]
    plain = [r for r, o in zip(reports, outcomes) if o["looks_again"] == 0 and "error" not in r]
    plain_blocks = sum(len(r.get("blocks", [])) for r in plain)
    figures = {
        "success_rate": n_ok / n_blocks if n_blocks else 0.0,
        "blocks": n_blocks,
        "sim_s_per_block": sim_s / n_blocks if n_blocks else None,
        "wall_s_per_block": wall_s / n_blocks if n_blocks else None,
        "real_time_factor": sim_s / wall_s if wall_s else None,
        "vision_rounds_per_block": rounds / n_blocks if n_blocks else None,
        "wrong_slot": sum(o["wrong_slot"] for o in outcomes),
        "unreachable": sum(o["unreachable"] for o in outcomes),
        "rejected": sum(o["rejected"] for o in outcomes),
        "looks_again_per_block": sum(o["looks_again"] for o in outcomes) / n_blocks if n_blocks else None,
        "sim_s_per_block_no_look": (sum(r.get("episode_sim_s", 0.0) for r in plain) / plain_blocks
                                    if plain_blocks else None),
        "scenes_without_look": len(plain),
        "peak_rss_mb": max((r.get("peak_rss_mb", 0.0) for r in reports), default=0.0),
        "client_startup_sim_s_mean": (sum(r.get("client_startup_sim_s", 0.0) for r in reports) / len(reports)
                                      if reports else None),
        "knocks_per_block": sum(len(o["knocks"]) for o in outcomes) / n_blocks if n_blocks else None,
        "knocks_first": [f"seed {args.seed + i}: {k}" for i, o in enumerate(outcomes) for k in o["knocks"]][:10],
        "set_again_per_block": sum(o["set_again"] for o in outcomes) / n_blocks if n_blocks else None,
        "camera_agrees": (sum(o["camera_agrees"] for o in outcomes) / sum(o["camera_checked"] for o in outcomes)
                          if sum(o["camera_checked"] for o in outcomes) else None),
        "poses": args.poses,
        "start_faces": start_faces(reports),
        "success_by_start_face": success_by_start_face(reports),
        "load": args.load,
        "scenes": args.scenes,
        "block_meshes": str(args.block_meshes) if args.block_meshes else None,
        "failures": sum("error" in r for r in reports),
    }
    print(json.dumps(figures))
    if recording:
        recording.write(figures)


if __name__ == "__main__":
    main()
