"""system.report: report.json of an episode with a block looked at again and one rejected, and
the top view."""
from __future__ import annotations

import math

from ur5_block_sorter import world
from ur5_block_sorter.block_classes import SLOT_YAW_RAD, block_class
from ur5_block_sorter.evaluation import TruePose
from ur5_block_sorter.system.report import build_report, draw_top_view


def record(name, xy, destination, place, possible=()):
    return {"round_index": 1, "placed": True, "destination": destination, "message": destination,
            "block": {"class_name": name, "position_m": [xy[0], xy[1], 0.889], "yaw_rad": 0.0,
                      "possible_classes": list(possible)},
            "slot_position_m": list(place), "motion_s": 4.0, "plan_wall_s": 0.01}


def test_the_report_names_looks_again_rejects_and_wrong_slots(tmp_path):
    fillet, chamfer, cube = block_class("X1-Y3-Z2-FILLET"), block_class("X1-Y2-Z2-CHAMFER"), block_class("X1-Y1-Z2")
    start = [TruePose(fillet.name, (0.9, 0.7, 0.889), 0.0), TruePose(chamfer.name, (0.8, 0.4, 0.889), 0.0),
             TruePose(cube.name, (0.5, 0.6, 0.889), 0.0)]
    tray = world.REJECT_SPOTS_XY_M[0]
    final = [TruePose(fillet.name, fillet.slot_position_m(), SLOT_YAW_RAD),
             TruePose(chamfer.name, (tray[0], tray[1], 0.889), math.pi / 2),
             TruePose(cube.name, fillet.slot_position_m(), SLOT_YAW_RAD)]   # on another class's slot
    episode = {"finished": True, "rounds": 3, "records": [
        record("X1-Y1-Z2", (0.88, 0.7), "look_again", (0.13, 0.59, 0.889), ("X1-Y1-Z2", fillet.name)),
        record(fillet.name, (0.13, 0.59), "slot", fillet.slot_position_m()),
        record("X1-Y1-Z2", (0.8, 0.4), "reject", (tray[0], tray[1], 0.889), ("X1-Y1-Z2", chamfer.name))]}
    report = build_report(episode, start, final, {"seed": 0})
    by_class = {b["class"]: b for b in report["blocks"]}
    assert by_class[fillet.name]["success"] and not by_class[fillet.name]["rejected"]
    assert by_class[chamfer.name]["rejected"] and not by_class[chamfer.name]["success"]
    assert by_class[cube.name]["wrong_slot"] and not by_class[cube.name]["rejected"]
    assert [m["possible_classes"] for m in report["looks_again"]] == [["X1-Y1-Z2", fillet.name]]
    assert len(report["rejected"]) == 1 and report["rejected"][0]["place_m"][:2] == list(tray)
    draw_top_view(report, tmp_path / "top.png")
    assert (tmp_path / "top.png").stat().st_size > 10_000
