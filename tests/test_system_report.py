"""system.report: report.json of an episode with a block looked at again and one rejected, and
the top view, the episode's span and the external robot's report."""
from __future__ import annotations

import math

import pytest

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


def test_the_episode_is_the_clients_cascade_and_its_start_up_is_apart():
    from ur5_block_sorter.system.report import episode_span
    times = {"episode_sim_s": 50.0, "episode_wall_s": 8.0, "peak_rss_mb": 900.0}
    span = episode_span(times, {"cascade_sim_s": 38.0, "cascade_wall_s": 5.5})
    assert span["episode_sim_s"] == 38.0 and span["episode_wall_s"] == 5.5
    assert span["client_startup_sim_s"] == pytest.approx(12.0)
    assert span["client_startup_wall_s"] == pytest.approx(2.5)
    assert span["peak_rss_mb"] == 900.0
    # No client result (the client died): the whole client run counts, nothing invented.
    assert episode_span(times, {}) == times


def test_an_external_robots_report_counts_the_clients_own_slot_placements():
    from ur5_block_sorter.system.report import client_report
    episode = {"records": [{"placed": True, "destination": "slot"}, {"placed": True, "destination": "reject"},
                           {"placed": False}, {"placed": True}],
               "blocks_left": [{"class": "X1-Y1-Z2"}], "cascade_sim_s": 30.0, "cascade_wall_s": 4.0}
    report, placed, left = client_report(episode, {"episode_sim_s": 40.0, "episode_wall_s": 6.0})
    assert (placed, left) == (2, 1)
    assert report["robot"] == "external" and report["client"] is episode
    assert report["episode_sim_s"] == 30.0 and report["client_startup_sim_s"] == pytest.approx(10.0)


def test_the_progress_echoed_is_the_clients_round_and_episode_lines():
    from ur5_block_sorter.system.report import progress_lines
    text = "[round 1] vision: 3 blocks\n  X1-Y1-Z2 -> slot\nDEBUG something\nepisode done: 3/3\n[INFO] x"
    assert progress_lines(text) == ["[round 1] vision: 3 blocks", "  X1-Y1-Z2 -> slot", "episode done: 3/3"]
