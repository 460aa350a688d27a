"""Hostile requests for the system's services: what a careless or malicious caller sends.

Pure generators (no ROS): each HostileRequest names its service, its fields and whether a
correct system must serve it (`valid`) or refuse it with a message. bench/fuzz_bench.py and
tests/test_hostile_input.py send them to a running system and score the answers:
- a valid request must be served (a path, ok = true);
- a bad one must be refused (a ServiceException or ok = false, with a message);
- none may go unanswered, kill a node, or leave the simulation broken.

Valid block poses lie where the planner serves every class: at least 0.25 m from the base axis
and away from the strip (y 0.6 .. 0.72), at the class's resting height. (Nearer the axis the
planner refuses some thin blocks: the pads would pass above them at the lean it needs.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ur5_block_sorter import block_classes, frames
from ur5_block_sorter.ros.names import MOVEMENT_HANDLER, SIM_PUSH_BLOCK, SIM_RESET, in_root

#: The services these requests go to, by their names in the root namespace (ros.names.in_root):
#: the default system that start_system and the tests run.
MOVEMENT = in_root(MOVEMENT_HANDLER)
RESET = in_root(SIM_RESET)
PUSH = in_root(SIM_PUSH_BLOCK)
SERVICES: tuple[str, ...] = (MOVEMENT, RESET, PUSH)
HUGE: tuple[float, ...] = (100.0, 1e4, 1e6, 1e9, 1e30, 1e200, 1e308, -1e308, -1e6)
NON_FINITE: tuple[float, ...] = (math.nan, math.inf, -math.inf)


@dataclass(frozen=True)
class HostileRequest:
    """One request: the service, its fields (plain Python values) and what a correct system does."""

    service: str
    fields: dict = field(default_factory=dict)
    valid: bool = False
    what: str = ""


def _valid_pose(rng: np.random.Generator) -> tuple[list[float], tuple, str]:
    cls = block_classes.BLOCK_CLASSES[int(rng.integers(len(block_classes.BLOCK_CLASSES)))]
    x, y = float(rng.uniform(0.15, 0.85)), float(rng.uniform(0.6, 0.72))
    return [x, y, cls.rest_centre_z_m], frames.yaw_to_quaternion(float(rng.uniform(-math.pi, math.pi))), cls.name


def _movement(position, quaternion, block_id, valid: bool, what: str) -> HostileRequest:
    return HostileRequest(MOVEMENT, {"position": list(position), "orientation": list(quaternion),
                                     "block_id": block_id}, valid, what)


def movement_requests(rng: np.random.Generator, n: int) -> list[HostileRequest]:
    """n /movement_handler requests: about a fifth valid, the rest bad in one field each."""
    out = []
    for _ in range(n):
        position, quat, name = _valid_pose(rng)
        kind = int(rng.integers(9))
        if kind == 0:
            out.append(_movement(position, quat, name, True, "valid"))
        elif kind == 1:
            axis = int(rng.integers(3))
            position[axis] = float(rng.choice(HUGE))
            out.append(_movement(position, quat, name, False, f"huge position[{axis}]"))
        elif kind == 2:
            axis = int(rng.integers(3))
            position[axis] = float(rng.choice(NON_FINITE))
            out.append(_movement(position, quat, name, False, f"non-finite position[{axis}]"))
        elif kind == 3:
            off = [(-0.05, position[1]), (1.05, position[1]), (position[0], -0.02), (position[0], 0.85)]
            position[0], position[1] = off[int(rng.integers(len(off)))]
            out.append(_movement(position, quat, name, False, "off the table"))
        elif kind == 4:
            position[2] = float(rng.choice([0.5, 0.86, position[2] + 0.02, position[2] - 0.02, 1.04, 1.5]))
            out.append(_movement(position, quat, name, False, "not at its resting height"))
        elif kind == 5:
            bad_q = [(0, 0, 0, 0), (0, 0, 0.5, 0.5), (0, 0, 0, 2), (math.sin(0.5), 0, 0, math.cos(0.5)),
                     (math.nan, 0, 0, 1), (0, 0, math.inf, 1)]
            out.append(_movement(position, bad_q[int(rng.integers(len(bad_q)))], name, False, "bad quaternion"))
        elif kind == 6:
            ids = ["", "X9-Y9-Z9", "nonsense", "X1-Y2-Z3", "x1-y2-z2", "X" * 1_000_000, "X1-Y2-Z2\x00",
                   "\u00e9\u00e8\u4e2d", "X1-Y2-Z2 "]
            out.append(_movement(position, quat, ids[int(rng.integers(len(ids)))], False, "bad block id"))
        elif kind == 7:
            position[int(rng.integers(2))] = float(rng.choice(HUGE))
            position[2] = float(rng.choice(HUGE))
            out.append(_movement(position, quat, name, False, "huge position"))
        else:
            out.append(_movement([0.5, 0.36, position[2]], quat, name, False, "under the base axis"))
    return out


def reset_requests(rng: np.random.Generator, n: int) -> list[HostileRequest]:
    """n /sim/reset requests: a third valid scenes, the rest too many blocks or bad classes."""
    out = []
    for _ in range(n):
        kind = int(rng.integers(6))
        seed = int(rng.integers(0, 2**31 - 1))
        if kind in (0, 1):
            out.append(HostileRequest(RESET, {"seed": seed, "n_blocks": int(rng.integers(0, 12)),
                                              "classes": []}, True, "valid"))
        elif kind == 2:
            out.append(HostileRequest(RESET, {"seed": seed, "n_blocks": int(rng.choice(
                [2**31 - 1, 10**7, 10**6, 1000, 41, -1, -2**31])), "classes": []}, False, "n_blocks out of range"))
        elif kind == 3:
            bad = [["X9"], ["X" * 1_000_000], ["X1-Y2-Z2", ""], ["X1-Y2-Z2"] * 1000, ["\u4e2d"]]
            out.append(HostileRequest(RESET, {"seed": seed, "n_blocks": 3,
                                              "classes": bad[int(rng.integers(len(bad)))]}, False, "bad classes"))
        elif kind == 4:
            out.append(HostileRequest(RESET, {"seed": seed, "n_blocks": 0, "classes": ["X1-Y1-Z2"] * 41},
                                      False, "too many classes"))
        else:
            names = list(rng.choice(block_classes.CLASS_NAMES, size=int(rng.integers(1, 6))))
            out.append(HostileRequest(RESET, {"seed": seed, "n_blocks": 0, "classes": names}, True,
                                      "valid classes"))
    return out


def push_requests(rng: np.random.Generator, n: int, n_blocks: int) -> list[HostileRequest]:
    """n /sim/push_block requests against a scene of n_blocks: a quarter valid."""
    out = []
    for _ in range(n):
        kind = int(rng.integers(8))
        index = int(rng.integers(n_blocks)) if n_blocks else 0
        if kind == 0 and n_blocks:
            v = rng.uniform(-0.3, 0.3, size=3).tolist()
            out.append(HostileRequest(PUSH, {"index": index, "mode": "velocity", "velocity": v},
                                      True, "valid push"))
        elif kind == 1 and n_blocks:
            out.append(HostileRequest(PUSH, {"index": index, "mode": "place", "x": float(
                rng.uniform(0.15, 0.85)), "y": float(rng.uniform(0.45, 0.7)), "yaw": 0.3}, True, "valid place"))
        elif kind == 2:
            v = [0.0, 0.0, 0.0]
            v[int(rng.integers(3))] = float(rng.choice(HUGE + NON_FINITE))
            out.append(HostileRequest(PUSH, {"index": index, "mode": "velocity", "velocity": v},
                                      False, "velocity out of range"))
        elif kind == 3:
            out.append(HostileRequest(PUSH, {"index": int(rng.choice([-1, n_blocks, 10**9, -2**31])),
                                             "mode": "velocity", "velocity": [0.1, 0, 0]},
                                      False, "index out of range"))
        elif kind == 4:
            out.append(HostileRequest(PUSH, {"index": index, "mode": str(rng.choice(
                ["fly", "VELOCITY", "x" * 100_000])), "velocity": [0.1, 0, 0]}, False, "bad mode"))
        elif kind == 5:
            xy = [(float(rng.choice(HUGE + NON_FINITE)), 0.5), (0.5, float(rng.choice(HUGE + NON_FINITE))),
                  (-0.05, 0.4), (1.05, 0.4), (0.3, 0.85)][int(rng.integers(5))]
            out.append(HostileRequest(PUSH, {"index": index, "mode": "place", "x": xy[0], "y": xy[1],
                                             "yaw": 0.0}, False, "place off the table"))
        else:
            out.append(HostileRequest(PUSH, {"index": index, "mode": "place", "x": 0.5, "y": 0.5,
                                             "yaw": float(rng.choice(NON_FINITE))}, False, "bad yaw"))
    return out


def command_messages(rng: np.random.Generator, n: int) -> list[list[float]]:
    """n bad joint commands (Float64MultiArray data): wrong length, non-finite, out of limits."""
    out = []
    for _ in range(n):
        kind = int(rng.integers(4))
        if kind == 0:
            out.append(rng.uniform(-1, 1, size=int(rng.choice([0, 1, 6, 7, 9, 1000]))).tolist())
        elif kind == 1:
            q = [-0.32, -0.78, -2.56, -1.63, -1.57, 3.49, 0.03, 0.03]
            q[int(rng.integers(8))] = float(rng.choice(NON_FINITE))
            out.append(q)
        elif kind == 2:
            q = [-0.32, -0.78, -2.56, -1.63, -1.57, 3.49, 0.03, 0.03]
            q[int(rng.integers(8))] = float(rng.choice(HUGE))
            out.append(q)
        else:
            out.append([-0.32, -0.78, -2.56, -1.63, -1.57, 3.49, 0.5, -0.1])
    return out
