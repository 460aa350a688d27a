"""The client node's private parameters, declared once (CLIENT_PARAMS; docs/nodes.md lists them)
and read and checked in one place (no ROS: `get` is any get_param(name, default) function,
rospy's in the node, a dict's in a test; the checks are ur5_block_sorter.params')."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ur5_block_sorter import world
from ur5_block_sorter.client.cascade import CascadeConfig
from ur5_block_sorter.params import Param, read_all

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
    design: str = ""              # a design file or a shipped design's name to build; "": sort


CLIENT_PARAMS: tuple[Param, ...] = (
    Param("~park_q", list(world.HOME_Q_RAD), "custom", "where the arm goes when the pose it stands in hides "
          "part of the table (or, for the final look, of the strip) from the camera: 6 arm joints",
          "rad", allowed_text="6 finite numbers"),
    Param("~max_rounds_without_progress", 3, "int", "rounds in a row that place no block end the episode, "
          "naming what is left", lo=1, hi=1000),
    Param("~max_rounds", 60, "int", "vision rounds at most", lo=1, hi=100000),
    Param("~vision_attempts", 5, "int", "vision calls per round before the round counts as failed", lo=1, hi=1000),
    Param("~arrival_timeout_s", 5.0, "seconds", "simulated time the arm may take to arrive at a path's end "
          "or a check's pose", "s", hi=600.0),
    Param("~result_path", "", "text", "a file for the episode as JSON; empty: none"),
    Param("~vision_ahead", True, "bool", "ask vision while the round's last path leaves the camera's view, "
          "instead of after it"),
    Param("~max_looks", 2, "int", "looks again at a block vision is not sure of before it goes to the "
          "reject tray", lo=0, hi=MAX_LOOKS),
    Param("~verify_strip", True, "bool", "check the placements on the strip by vision/strip "
          "(client.strip_check)"),
    Param("~max_sets_again", 2, "int", "a class's block picked off the strip and set again at most",
          lo=0, hi=MAX_SETS_AGAIN),
    Param("~design", "", "text", "build this structure (a design file, docs/designs.md, or a shipped "
          "design's name) with the blocks on the table instead of sorting them; empty: sort"),
)


def read_params(get: Callable[[str, Any], Any]) -> ClientParams:
    """The client's parameters; ValueError naming the parameter, its value and what is allowed."""
    p = read_all(CLIENT_PARAMS, get)
    park_arm = p["park_q"]
    try:
        park = np.array(park_arm, dtype=float)
    except (TypeError, ValueError):
        park = np.array([])
    if park.shape != (6,) or not np.isfinite(park).all():
        raise ValueError(f"~park_q must be 6 finite joint positions, got {park_arm!r:.80}")
    config = CascadeConfig(
        max_rounds_without_progress=p["max_rounds_without_progress"], max_rounds=p["max_rounds"],
        vision_attempts=p["vision_attempts"], vision_ahead=p["vision_ahead"], max_looks=p["max_looks"],
        max_sets_again=p["max_sets_again"])
    return ClientParams(np.r_[park, 0.0, 0.0], p["arrival_timeout_s"], p["result_path"], config, p["verify_strip"],
                        p["design"])
