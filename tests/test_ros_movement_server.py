"""The movement node's decisions without a master: how fresh a joint state must be (a fake
clock), which listen backlog is allowed, and the path message."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter import ur5_motion, world
from ur5_block_sorter.motion import planning
from ur5_block_sorter.ros.messages import path_message
from ur5_block_sorter.params import read_all
from ur5_block_sorter.ros.movement_server import MAX_LISTEN_BACKLOG, JointStateCache
from ur5_block_sorter.ros.node_params import MOVEMENT_PARAMS


class FakeClock:
    """Seconds that advance by `step` at every reading."""

    def __init__(self, step: float = 0.01) -> None:
        self.now, self.step = 100.0, step

    def __call__(self) -> float:
        self.now += self.step
        return self.now


def test_a_joint_state_is_served_while_fresh_and_not_after():
    clock = FakeClock(step=0.0)
    cache = JointStateCache(clock)
    cache.callback("state 1")
    assert cache.fresh(max_age_s=0.5, timeout_s=1.0) == "state 1"
    clock.now += 0.4
    assert cache.fresh(max_age_s=0.5, timeout_s=1.0) == "state 1"
    clock.step = 0.1                      # the clock now runs: the old state ages out, none comes
    clock.now += 0.2
    assert cache.fresh(max_age_s=0.5, timeout_s=1.0) is None


def test_no_joint_state_at_all_waits_out_the_timeout():
    clock = FakeClock(step=0.05)
    start = clock.now
    assert JointStateCache(clock).fresh(max_age_s=0.5, timeout_s=2.0) is None
    assert clock.now - start >= 2.0


@pytest.mark.parametrize("value", [1, 1024, MAX_LISTEN_BACKLOG])
def test_a_backlog_in_range_is_allowed(value):
    assert read_all(MOVEMENT_PARAMS, lambda name, default: value if name == "~listen_backlog" else default
                    )["listen_backlog"] == value


@pytest.mark.parametrize("value", [0, -3, MAX_LISTEN_BACKLOG + 1, True, 2.5, "1024", "x" * 100])
def test_a_backlog_out_of_range_says_why(value):
    with pytest.raises(ValueError) as err:
        read_all(MOVEMENT_PARAMS, lambda name, default: value if name == "~listen_backlog" else default)
    problem = str(err.value)
    assert problem.startswith("~listen_backlog = ") and f"an integer 1 .. {MAX_LISTEN_BACKLOG}" in problem
    assert len(problem) < 120                             # a long value is cut


def test_the_path_message_holds_every_point_at_its_time():
    path = planning.plan_for_world_pose(world.HOME_Q_RAD, [0.03, 0.03], (0.4, 0.5, 0.889), (0, 0, 0, 1), "X1-Y2-Z2")
    msg = path_message(path)
    assert list(msg.joint_names) == list(path.joint_names)
    assert len(msg.points) == len(path.times)
    np.testing.assert_allclose([p.positions for p in msg.points], np.asarray(path.positions))
    np.testing.assert_allclose([p.time_from_start.to_sec() for p in msg.points], np.asarray(path.times), atol=1e-9)
    assert ur5_motion.ARM_JOINT_NAMES[0] == msg.joint_names[0]
