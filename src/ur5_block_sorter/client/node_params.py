"""The client node's private parameters, read and checked in one place (no ROS: `get` is any
get_param(name, default) function, rospy's in the node, a dict's in a test; the checks are
ur5_block_sorter.params').

~park_q (6 arm joints, rad; default the home configuration): where the arm goes when the pose
it stands in hides part of the table from the camera; ~max_rounds_without_progress (3);
~max_rounds (60); ~vision_attempts (5); ~arrival_timeout_s (5.0, simulation seconds);
~result_path ("": none; else the episode as JSON); ~vision_ahead (true: ask vision while the
round's last path leaves the camera's view, instead of after it); ~max_looks (2: looks again at
a block before it is rejected, 0 .. MAX_LOOKS); ~verify_strip (true: check the placements on the
strip by vision/strip, client.strip_check); ~max_sets_again (2: a class's block picked off the
strip and set again at most, 0 .. MAX_SETS_AGAIN)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ur5_block_sorter import world
from ur5_block_sorter.client.cascade import CascadeConfig
from ur5_block_sorter.params import int_in, seconds_in, text

#: ~max_looks at most: each look is a pick and place of its own.
MAX_LOOKS = 5
#: ~max_sets_again at most.
MAX_SETS_AGAIN = 5


@dataclass(frozen=True)
class ClientParams:
    park_q: np.ndarray            # (8,): 6 arm joints (rad), then the fingers (left as they are)
    arrival_timeout_s: float      # simulation seconds
    result_path: str
    config: CascadeConfig
    verify_strip: bool = True


def read_params(get: Callable[[str, Any], Any]) -> ClientParams:
    """The client's parameters; ValueError naming the parameter, its value and what is allowed."""
    park_arm = get("~park_q", list(world.HOME_Q_RAD))
    try:
        park = np.array(park_arm, dtype=float)
    except (TypeError, ValueError):
        park = np.array([])
    if park.shape != (6,) or not np.isfinite(park).all():
        raise ValueError(f"~park_q must be 6 finite joint positions, got {park_arm!r:.80}")
    vision_ahead = get("~vision_ahead", True)
    if not isinstance(vision_ahead, bool):
        raise ValueError(f"~vision_ahead = {vision_ahead!r:.40} is not allowed; allowed: true or false")
    verify_strip = get("~verify_strip", True)
    if not isinstance(verify_strip, bool):
        raise ValueError(f"~verify_strip = {verify_strip!r:.40} is not allowed; allowed: true or false")
    timeout = seconds_in(get, "~arrival_timeout_s", 5.0, 600.0)
    result_path = text(get, "~result_path", "")
    config = CascadeConfig(
        max_rounds_without_progress=int_in(get, "~max_rounds_without_progress", 3, 1, 1000),
        max_rounds=int_in(get, "~max_rounds", 60, 1, 100000),
        vision_attempts=int_in(get, "~vision_attempts", 5, 1, 1000),
        vision_ahead=vision_ahead,
        max_looks=int_in(get, "~max_looks", 2, 0, MAX_LOOKS),
        max_sets_again=int_in(get, "~max_sets_again", 2, 0, MAX_SETS_AGAIN))
    return ClientParams(np.r_[park, 0.0, 0.0], timeout, result_path, config, verify_strip)
