"""The simulation node's decisions about time (sim.pacing), on fake clocks."""
from __future__ import annotations

import math

import pytest

from ur5_block_sorter.sim.pacing import SETTLE_AFTER_STOP_S, CameraSchedule, Pacer, RestTracker

STEP = 1 / 240


def test_the_world_rests_once_the_arm_has_stood_still_and_no_command_came_for_the_settle_time():
    rest = RestTracker()
    t = 0.0
    rest.update(False, t)
    assert not rest.at_rest(t)
    for _ in range(int(SETTLE_AFTER_STOP_S / STEP) - 1):
        t += STEP
        rest.update(True, t)
    assert not rest.at_rest(t)                       # still for a step less than the settle time
    t += 2 * STEP
    rest.update(True, t)
    assert rest.at_rest(t)
    rest.command(t)                                  # a command: not at rest until it settles again
    assert not rest.at_rest(t + SETTLE_AFTER_STOP_S / 2)
    assert rest.at_rest(t + SETTLE_AFTER_STOP_S)
    rest.update(False, t + 1.0)                      # moving
    assert not rest.at_rest(t + 1.0)


def test_frames_come_at_the_rate_but_not_faster_than_the_wall_allows():
    cam = CameraSchedule(period_s=1.0, min_wall_s=0.5)
    assert cam.due((0, 0), False, sim_s=0.0, wall_s=10.0)
    cam.sent(stamp_s=0.0, wall_s=10.0)
    assert not cam.due((0, 0), False, sim_s=0.5, wall_s=10.6)        # the rate's next tick is at 1.0
    assert not cam.due((0, 0), False, sim_s=1.0, wall_s=10.2)        # due, but 0.2 s of wall after the last
    assert cam.due((0, 0), False, sim_s=1.0, wall_s=10.6)
    cam.skipped(sim_s=1.0)                                            # nobody listened: a period later
    assert not cam.due((0, 0), False, sim_s=1.5, wall_s=20.0)
    assert cam.due((0, 0), False, sim_s=2.0, wall_s=20.0)


def test_one_frame_per_rest_and_one_for_each_new_listener_of_both_topics():
    cam = CameraSchedule(period_s=100.0, min_wall_s=0.0)
    cam.sent(0.0, 0.0)
    assert not cam.due((0, 0), True, 1.0, 1.0)       # at rest, but no move since the last rest
    cam.moved()
    assert cam.due((0, 0), True, 1.0, 1.0)           # the rest after a move: one frame
    assert not cam.due((0, 0), True, 1.1, 1.1)
    assert not cam.due((1, 0), False, 1.2, 1.2)      # a listener of the image alone
    assert cam.due((1, 1), False, 1.3, 1.3)          # of both: at once
    assert not cam.due((1, 1), False, 1.4, 1.4)
    cam.reset(2.0)                                   # a new scene: a frame at once
    assert cam.due((1, 1), False, 2.0, 2.0)


def test_the_pacer_sleeps_to_real_time_only_when_asked():
    free = Pacer(realtime=False, rest_realtime=False, sim0_s=0.0, wall0_s=0.0)
    assert free.sleep_s(at_rest=True, sim_s=5.0, wall_s=1.0) == 0.0
    real = Pacer(realtime=True, rest_realtime=False, sim0_s=0.0, wall0_s=100.0)
    assert real.sleep_s(at_rest=False, sim_s=1.0, wall_s=100.4) == pytest.approx(0.6)
    assert real.sleep_s(at_rest=False, sim_s=1.0, wall_s=101.5) == 0.0   # behind: no sleep, no catch-up


def test_at_rest_time_runs_at_real_time_from_the_start_of_the_rest():
    pacer = Pacer(realtime=False, rest_realtime=True, sim0_s=0.0, wall0_s=0.0)
    assert pacer.sleep_s(at_rest=False, sim_s=10.0, wall_s=1.0) == 0.0  # moving: as fast as possible
    assert pacer.sleep_s(at_rest=True, sim_s=10.0, wall_s=1.0) == 0.0   # the rest begins here
    assert pacer.sleep_s(at_rest=True, sim_s=10.5, wall_s=1.1) == pytest.approx(0.4)
    assert pacer.sleep_s(at_rest=False, sim_s=11.0, wall_s=1.6) == 0.0  # moving again
    assert pacer.sleep_s(at_rest=True, sim_s=20.0, wall_s=2.0) == 0.0   # a new rest, a new anchor
    assert math.isclose(pacer.sleep_s(at_rest=True, sim_s=20.1, wall_s=2.0), 0.1)
