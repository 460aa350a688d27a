"""sim.world: a block that leaves the table is a fact of the episode, never a broken world. It stays
in ground truth with its state (off the table; lost and frozen past the floor), the change is
told once, and the world is neither reset nor rebuilt: every other block stays where it was."""
from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from ur5_block_sorter import block_classes, world
from ur5_block_sorter.sim import SimConfig, SimWorld
from ur5_block_sorter.sim.config import IN_PLAY, LOST, OFF_TABLE
from ur5_block_sorter.sim.world import LOST_BELOW_Z_M

#: The strip's end slot (class 10) and its neighbour (class 9), and a block on the table.
END, NEIGHBOUR, ON_TABLE = "X2-Y2-Z2-FILLET", "X2-Y2-Z2", "X1-Y2-Z2"


@pytest.fixture(scope="module")
def sim():
    w = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    yield w
    w.close()


def _slot_x_m(name: str) -> float:
    return (block_classes.CLASS_NAMES.index(name) + 0.5) / 11


def _scene_with_two_blocks_on_the_strip(sim: SimWorld) -> list:
    """END in its slot at the strip's end, NEIGHBOUR in the next slot, ON_TABLE where the scene
    put it; the ground truth once they rest."""
    sim.reset(seed=0, n_blocks=0, classes=[ON_TABLE, END, NEIGHBOUR])
    for index, name in ((1, END), (2, NEIGHBOUR)):
        cls = block_classes.block_class(name)
        sim.place_block(index, _slot_x_m(name), 0.075, math.pi / 2,
                        z_m=world.STRIP_TOP_Z_M + cls.height_m / 2 + 1e-3)
    sim.step(240)
    sim.take_block_news()
    return sim.ground_truth()


def test_a_block_pushed_off_the_strips_end_falls_to_the_floor_and_nothing_else_moves(sim):
    before = _scene_with_two_blocks_on_the_strip(sim)
    assert [s.state for s in before] == [IN_PLAY] * 3
    assert before[1].position_m[2] > world.STRIP_TOP_Z_M      # on the strip, at its end
    t0 = sim.time_s
    sim.push_block(1, [1.0, 0.0, 0.0])                         # along the strip, off its end
    sim.step(480)
    after = sim.ground_truth()
    fallen = after[1]
    assert fallen.class_name == END and fallen.state == OFF_TABLE
    assert fallen.position_m[0] > world.TABLE_X_RANGE_M[1] and fallen.position_m[2] < 0.1   # on the floor
    assert sim.broken_reason() is None                          # not a broken world
    # Not reset nor rebuilt: the same bodies, the clock on, every other block where it was.
    assert [s.body_id for s in after] == [s.body_id for s in before] and sim.time_s > t0
    for b, a in zip(before[::2], after[::2]):
        assert a.state == IN_PLAY
        np.testing.assert_allclose(a.position_m, b.position_m, atol=1e-3)
    news = sim.take_block_news()
    assert [(n.index, n.class_name, n.state) for n in news] == [(1, END, OFF_TABLE)]
    assert news[0].describe().startswith(f"block 1 ({END}) left the table: at (")
    assert sim.take_block_news() == []                          # told once


def test_a_block_past_the_floor_is_lost_and_frozen_and_place_brings_it_back(sim):
    before = _scene_with_two_blocks_on_the_strip(sim)
    body = before[0].body_id
    # Beyond the floor's edge (it spans x in [-1.5, 2.5]): nothing stops its fall.
    pb.resetBasePositionAndOrientation(body, [3.0, 0.4, 0.5], [0, 0, 0, 1], physicsClientId=sim.client)
    pb.changeDynamics(body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP, physicsClientId=sim.client)
    sim.step(240)
    lost = sim.ground_truth()[0]
    assert lost.state == LOST and LOST_BELOW_Z_M - 0.1 < lost.position_m[2] < LOST_BELOW_Z_M
    assert [n.state for n in sim.take_block_news()] == [OFF_TABLE, LOST]
    sim.step(2400)                                              # frozen: it falls no further
    np.testing.assert_allclose(sim.ground_truth()[0].position_m, lost.position_m, atol=1e-6)
    assert sim.broken_reason() is None
    for b, a in zip(before[1:], sim.ground_truth()[1:]):
        np.testing.assert_allclose(a.position_m, b.position_m, atol=1e-3)
    with pytest.raises(ValueError, match=r"block 0 \(X1-Y2-Z2\) is lost past the floor"):
        sim.push_block(0, [0.0, 0.0, 1.0])
    sim.place_block(0, 0.3, 0.5, 0.0)                           # in play again, and it collides
    sim.step(240)
    back = sim.ground_truth()[0]
    assert back.state == IN_PLAY
    assert back.position_m[2] == pytest.approx(block_classes.block_class(ON_TABLE).rest_centre_z_m, abs=2e-3)


def test_a_reset_starts_a_scene_with_every_block_in_play_and_no_news(sim):
    _scene_with_two_blocks_on_the_strip(sim)
    sim.push_block(1, [1.0, 0.0, 0.0])
    sim.step(480)
    assert sim.ground_truth()[1].state == OFF_TABLE
    states = sim.reset(seed=3, n_blocks=4)
    assert [s.state for s in states] == [IN_PLAY] * 4 and sim.take_block_news() == []


def test_an_absurd_position_is_a_broken_world():
    w = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    try:
        w.reset(seed=1, n_blocks=2)
        pb.resetBasePositionAndOrientation(w.ground_truth()[1].body_id, [500.0, 0.0, 1.0], [0, 0, 0, 1],
                                           physicsClientId=w.client)
        reason = w.broken_reason()
        assert reason is not None and reason.startswith("block 1 (")
        assert "beyond 100 m of the origin" in reason
    finally:
        w.close()


def test_a_block_pushed_off_its_slot_is_a_knock_saying_what_touched_it(sim):
    """Ground truth of the episode's knocks: a block that rested in its slot and left it unheld."""
    _scene_with_two_blocks_on_the_strip(sim)
    assert sim.knocks == []                                    # both rest in their slots: no knock
    sim.push_block(2, [-0.5, 0.0, 0.0])                        # NEIGHBOUR towards END
    sim.step(240)
    knocks = sim.knocks
    assert [k.class_name for k in knocks][:1] == [NEIGHBOUR]
    assert knocks[0].moved_m > 0.0099 and knocks[0].time_s > 0
    assert "left its slot at t = " in knocks[0].describe()
    sim.reset(seed=0, n_blocks=2)
    assert sim.knocks == []                                    # a reset starts afresh
