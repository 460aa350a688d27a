"""The demo's report: report.json from the client's episode and the ground truth before and after,
and the top view of the table and strip (matplotlib, headless)."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

from ur5_block_sorter import world
from ur5_block_sorter.block_classes import BLOCK_CLASSES, block_class
from ur5_block_sorter.client.places import in_reject_tray
from ur5_block_sorter.evaluation import TruePose, in_wrong_slot, judge_block


def _nearest_detection(records: Sequence[dict], truth: TruePose) -> dict | None:
    """The client's placed record of this block: same class, detected start nearest the truth."""
    best, best_d = None, math.inf
    for rec in records:
        block = rec["block"]
        if block["class_name"] != truth.class_name or not rec["placed"]:
            continue
        d = math.dist(block["position_m"][:2], truth.position_m[:2])
        if d < best_d:
            best, best_d = rec, d
    return best if best_d < 0.05 else None


def build_report(episode: dict[str, Any], start: Sequence[TruePose], final: Sequence[TruePose],
                 meta: dict[str, Any]) -> dict[str, Any]:
    """report.json content. `start` and `final` list the same bodies in the same order."""
    blocks = []
    checked = bool(episode.get("strip_looks"))
    confirmed = set(episode.get("confirmed", []))
    set_again: dict[str, int] = {}
    for r in episode.get("records", []):
        if r.get("set_again") and r.get("placed"):
            set_again[r["block"]["class_name"]] = set_again.get(r["block"]["class_name"], 0) + 1
    for before, after in zip(start, final):
        verdict = judge_block(after)
        rec = _nearest_detection(episode.get("records", []), before)
        blocks.append({
            "class": before.class_name,
            "true_start": {"position_m": list(before.position_m), "yaw_rad": before.yaw_rad,
                           "face": before.face},
            "detected_start": None if rec is None else {
                "position_m": rec["block"]["position_m"], "yaw_rad": rec["block"]["yaw_rad"],
                "error_mm": 1000 * math.dist(rec["block"]["position_m"][:2], before.position_m[:2])},
            "final": {"position_m": list(after.position_m), "yaw_rad": after.yaw_rad, "face": after.face},
            "slot_position_m": list(verdict.slot_position_m),
            "slot_error_mm": 1000 * verdict.slot_error_m,
            "yaw_error_deg": math.degrees(verdict.yaw_error_rad),
            "on_strip": verdict.on_strip,
            "success": verdict.success,
            "wrong_slot": in_wrong_slot(after),
            "rejected": in_reject_tray(after.position_m[:2]),
            "vision_round": None if rec is None else rec["round_index"],
            "motion_s": None if rec is None else rec["motion_s"],
            "plan_wall_s": None if rec is None else rec["plan_wall_s"],
            # the client's own check: the camera saw it right in its slot at the end (None: no
            # strip check), and how often it was picked off the strip and set again
            "camera_confirmed": (before.class_name in confirmed) if checked else None,
            "set_again": set_again.get(before.class_name, 0),
        })
    n_ok = sum(b["success"] for b in blocks)
    return {
        **meta,
        "finished": episode.get("finished", False),
        "reason": episode.get("reason", ""),
        "vision_rounds": episode.get("rounds", 0),
        "attempts": len(episode.get("records", [])),
        "blocks": blocks,
        "success_rate": n_ok / len(blocks) if blocks else 1.0,
        "skipped": [{"class": r["block"]["class_name"], "round": r["round_index"],
                     "message": r["message"]} for r in episode.get("records", []) if not r["placed"]],
        # the client's moves that were not to a slot: looked at again near the camera, rejected
        "looks_again": _moves(episode, "look_again"),
        "rejected": _moves(episode, "reject"),
        "strip_looks": episode.get("strip_looks", 0),
        "unconfirmed": episode.get("unconfirmed", {}),
        "lost": episode.get("lost", []),
    }


def episode_span(times: dict[str, float], episode: dict[str, Any]) -> dict[str, float]:
    """The episode's times (s): the client's cascade, from its first move to its end (the client
    result's cascade_sim_s / cascade_wall_s), in place of the whole client run measured by the
    launcher (times' episode_sim_s / episode_wall_s), whose difference, the client process's own
    start (imports: 2-3 s of wall time, 10-20 s of simulated time at the simulation's free-running
    pace), is reported apart as client_startup_sim_s / _wall_s. Without a client result (the
    client died, or an older one) the whole client run counts."""
    if "cascade_sim_s" not in episode or "cascade_wall_s" not in episode:
        return dict(times)
    return {**times, "episode_sim_s": episode["cascade_sim_s"], "episode_wall_s": episode["cascade_wall_s"],
            "client_startup_sim_s": times["episode_sim_s"] - episode["cascade_sim_s"],
            "client_startup_wall_s": times["episode_wall_s"] - episode["cascade_wall_s"]}


def client_report(episode: dict[str, Any], times: dict[str, float]) -> tuple[dict[str, Any], int, int]:
    """The report of an episode on an external robot, from the client's own account alone (no
    ground truth): (report, blocks placed in their slots, blocks the client left)."""
    times = episode_span(times, episode)
    placed = [b for b in episode.get("records", [])
              if b.get("placed") and b.get("destination", "slot") == "slot"]
    return {"robot": "external", **times, "client": episode}, len(placed), len(episode.get("blocks_left", []))


#: The client's log lines that start_system echoes as the episode's progress.
PROGRESS_PREFIXES: tuple[str, ...] = ("[round", "episode", "  ")


def progress_lines(text: str) -> list[str]:
    """The lines of the client's log text that tell the episode's progress."""
    return [line for line in text.splitlines() if line.startswith(PROGRESS_PREFIXES)]


def _moves(episode: dict[str, Any], destination: str) -> list[dict[str, Any]]:
    return [{"class": r["block"]["class_name"], "possible_classes": list(r["block"].get("possible_classes", [])),
             "round": r["round_index"], "place_m": list(r["slot_position_m"]), "message": r["message"]}
            for r in episode.get("records", []) if r["placed"] and r.get("destination") == destination]


def write_report(report: dict[str, Any], path: Path) -> None:
    Path(path).write_text(json.dumps(report, indent=2))


def draw_top_view(report: dict[str, Any], path: Path) -> None:
    """Top view (world x right, y up): the table, the strip, each class's slot, the reject tray,
    the look-again spots used, and where each block ended (green: success, orange: rejected,
    red: elsewhere)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    fig, ax = plt.subplots(figsize=(9, 7.5))
    x0, x1 = world.TABLE_X_RANGE_M
    y0, y1 = world.TABLE_Y_RANGE_M
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="#d9c7a7", zorder=0))
    cx, cy, _ = world.STRIP_CENTRE_M
    sx, sy, _ = world.STRIP_SIZE_M
    ax.add_patch(Rectangle((cx - sx / 2, cy - sy / 2), sx, sy, color="#a58e6a", zorder=1))
    tx, ty = world.REJECT_TRAY_CENTRE_M
    tw, th = world.REJECT_TRAY_SIZE_M
    ax.add_patch(Rectangle((tx - tw / 2, ty - th / 2), tw, th, color="#c98f8f", zorder=1))
    ax.text(tx, ty + th / 2 + 0.005, "reject tray", ha="center", va="bottom", fontsize=7)
    for look in report.get("looks_again", []):
        ax.plot(look["place_m"][0], look["place_m"][1], marker="x", color="#1f5fbf", ms=8, zorder=4)
    for cls in BLOCK_CLASSES:
        x, y, _ = cls.slot_position_m()
        ax.add_patch(_footprint(x, y, math.pi / 2, cls.length_m, cls.width_m, Polygon,
                                fill=False, ls="--", ec="k", lw=0.8, zorder=2))
        ax.text(x, y - 0.085, cls.name, rotation=90, ha="center", va="top", fontsize=6)
    for b in report["blocks"]:
        cls = block_class(b["class"])
        colour = "#2a9d3a" if b["success"] else ("#e08a1e" if b.get("rejected") else "#d0342c")
        sx0, sy0, _ = b["true_start"]["position_m"]
        fx, fy, _ = b["final"]["position_m"]
        ax.add_patch(_footprint(sx0, sy0, b["true_start"]["yaw_rad"], cls.length_m, cls.width_m,
                                Polygon, fill=False, ec="#555", lw=0.8, zorder=2))
        ax.add_patch(_footprint(fx, fy, b["final"]["yaw_rad"], cls.length_m, cls.width_m, Polygon,
                                color=colour, alpha=0.8, zorder=3))
        ax.annotate("", (fx, fy), (sx0, sy0), arrowprops=dict(arrowstyle="->", color="#555",
                                                              lw=0.6), zorder=2)
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.05, 1.0)
    ax.set_aspect("equal")
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ok = sum(b["success"] for b in report["blocks"])
    looks, rejected = len(report.get("looks_again", [])), sum(b.get("rejected", False) for b in report["blocks"])
    ax.set_title(f"top view: {ok}/{len(report['blocks'])} blocks in their slots, {looks} looked at again "
                 f"(blue x), {rejected} rejected\n(grey outline: start, filled: end)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _footprint(x, y, yaw, length, width, polygon_cls, **kwargs):
    c, s = math.cos(yaw), math.sin(yaw)
    corners = [(x + c * dx - s * dy, y + s * dx + c * dy)
               for dx, dy in ((length / 2, width / 2), (-length / 2, width / 2),
                              (-length / 2, -width / 2), (length / 2, -width / 2))]
    return polygon_cls(corners, closed=True, **kwargs)


def sim_verdict(answer) -> dict:
    """What the simulation itself says of the episode's end (report fields), from a
    sim/ground_truth answer: the blocks not in play any more (index, class, state: off_table or
    lost), the placed blocks that left their slot unheld (knocks), and, when its physics broke,
    the error that failed the episode."""
    pairs = enumerate(zip(answer.class_names, answer.states))
    verdict = {"blocks_off_table": [{"index": i, "class": name, "state": state}
                                    for i, (name, state) in pairs if state != "in_play"]}
    verdict["knocks"] = list(getattr(answer, "knocks", []))
    if answer.broken_reason:
        verdict["error"] = f"the simulation broke: {answer.broken_reason}"
    return verdict


def write_client_episode(run_dir: Path, times: dict, pictures: list[str], say) -> int:
    """report.json of an episode on an external robot: the client's own account (no ground
    truth). The exit status: 0 when the client finished, 2 when not."""
    result_path = run_dir / "client_result.json"
    episode = json.loads(result_path.read_text()) if result_path.exists() else {}
    report, placed, left = client_report(episode, times)
    (run_dir / "report.json").write_text(json.dumps(report, indent=1))
    say(f"the client placed {placed} block(s) in their slots, {left} left; episode "
        f"{report['episode_sim_s']:.0f} s robot time (no ground truth with an external robot)")
    say(f"report: {run_dir / 'report.json'}")
    return 0 if episode.get("finished") else 2


def write_sim_episode(run_dir: Path, meta: dict, start_truth, final, times: dict, pictures: list[str], say) -> int:
    """report.json and the top view of a simulated episode; `final` is the last sim/ground_truth
    answer, `meta` the run's settings, `pictures` the camera pictures already saved. The exit
    status: 0 when every block is in its slot, 2 when some are not, 1 when the simulation broke."""
    from ur5_block_sorter.evaluation import true_poses
    result_path = run_dir / "client_result.json"
    episode = json.loads(result_path.read_text()) if result_path.exists() else {}
    times = episode_span(times, episode)
    verdict = sim_verdict(final)
    report = build_report(episode, start_truth, true_poses(final.class_names, final.poses), {**meta, **times, **verdict})
    write_report(report, run_dir / "report.json")
    draw_top_view(report, run_dir / "top_view.png")
    pictures = list(pictures) + ["top_view.png"]
    ok = sum(b["success"] for b in report["blocks"])
    rejected = [b["class"] for b in report["blocks"] if b["rejected"]]
    say(f"{ok}/{len(report['blocks'])} blocks in their slots; {len(report['looks_again'])} looked at again; "
        f"{len(rejected)} rejected{' (' + ', '.join(rejected) + ')' if rejected else ''}; "
        f"{report['vision_rounds']} vision rounds; episode {times['episode_sim_s']:.0f} s sim, "
        f"{times['episode_wall_s']:.0f} s wall (client start-up "
        f"{times.get('client_startup_sim_s', 0.0):.0f} s sim apart)")
    for block in verdict["blocks_off_table"]:
        say(f"block {block['index']} ({block['class']}) ended {block['state'].replace('_', ' ')}")
    if episode.get("strip_looks"):
        agree = sum(b["camera_confirmed"] == b["success"] for b in report["blocks"])
        say(f"the camera confirmed {len(episode.get('confirmed', []))} of them in their slots "
            f"({agree}/{len(report['blocks'])} blocks as the ground truth says)")
    for knock in verdict["knocks"]:
        say(f"knock: {knock}")
    say(f"report: {run_dir / 'report.json'}; pictures: {', '.join(pictures)}")
    if "error" in verdict:
        say(f"error: {verdict['error']}; the episode failed")
        return 1
    return 0 if report["finished"] and ok == len(report["blocks"]) else 2


def design_verdicts(design, final) -> list:
    """design.evaluate's verdict for each block of `design` (in build order) against a
    sim/ground_truth answer."""
    from ur5_block_sorter.design import build_order
    from ur5_block_sorter.design.evaluate import BlockPose, compare
    from ur5_block_sorter.evaluation import true_poses
    truths = true_poses(final.class_names, final.poses)
    standing = [BlockPose(t.class_name, tuple(t.position_m), t.yaw_rad, float(tilt))
                for t, tilt in zip(truths, final.tilt_rad)]
    return compare(build_order(design), standing)


def write_design_episode(run_dir: Path, meta: dict, design, final, times: dict, pictures: list[str], say) -> int:
    """report.json of a build (client ~design): per design block its design pose, where the block
    of its class nearest it stands (`final`: the sim/ground_truth answer taken meta's settle_s
    after the client ended), how far off, and whether the whole structure stands as designed.
    Exit status: 0 built as designed, 2 not, 1 the simulation broke."""
    result_path = run_dir / "client_result.json"
    episode = json.loads(result_path.read_text()) if result_path.exists() else {}
    times = episode_span(times, episode)
    verdict = sim_verdict(final)
    verdicts = design_verdicts(design, final)
    blocks = [{"id": v.block_id, "class": v.class_name, "design_m": list(v.design_m),
               "final_m": None if v.final_m is None else list(v.final_m),
               "off_mm": None if v.final_m is None else round(v.off_m * 1e3, 2),
               "yaw_off_deg": None if v.final_m is None else round(math.degrees(v.yaw_off_rad), 2),
               "tilt_deg": None if v.final_m is None else round(math.degrees(v.tilt_rad), 2),
               "as_designed": v.as_designed} for v in verdicts]
    steps = episode.get("steps", [])
    built = bool(blocks) and all(b["as_designed"] for b in blocks)
    report = {**meta, **times, **verdict, "design": design.name, "finished": bool(episode.get("finished")),
              "reason": episode.get("reason", "no client result"), "built": built, "blocks": blocks,
              "steps": steps, "vision_rounds": episode.get("vision_rounds", 0),
              "sim_s_per_block": times["episode_sim_s"] / max(1, len(blocks))}
    write_report(report, run_dir / "report.json")
    good = sum(b["as_designed"] for b in blocks)
    say(f"design {design.name}: {good}/{len(blocks)} blocks as designed (3 mm, 3 deg) {meta.get('settle_s', 0):.0f} s "
        f"after the end; {'BUILT' if built else 'not built'}; client: {report['reason']}; episode "
        f"{times['episode_sim_s']:.0f} s sim ({report['sim_s_per_block']:.1f} s a block), "
        f"{times['episode_wall_s']:.0f} s wall")
    for b in blocks:
        if not b["as_designed"]:
            say(f"  {b['id']} ({b['class']}): " + ("no block of its class left" if b["final_m"] is None else
                f"{b['off_mm']} mm, {b['yaw_off_deg']} deg off, tilted {b['tilt_deg']} deg"))
    say(f"report: {run_dir / 'report.json'}; pictures: {', '.join(pictures) or 'none'}")
    if "error" in verdict:
        say(f"error: {verdict['error']}; the episode failed")
        return 1
    return 0 if built else 2
