"""How a built structure compares with its design: for each design block, the block of its class
that ended nearest its design pose (each block counted once), how far off it is (position,
yaw modulo the class's symmetry, tilt) and whether it stands within the tolerance.

Benchmarks and reports only: the poses compared are the simulation's ground truth (world frame,
metres and radians), never what vision or the client believe.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ur5_block_sorter.block_classes import block_class, yaw_error_rad
from ur5_block_sorter.design.format import PlacedBlock

#: A block stands as designed within these (the course's fourth assignment's targets).
MAX_OFF_M = 0.003
MAX_OFF_RAD = math.radians(3.0)


@dataclass(frozen=True)
class BlockPose:
    """A block as it stands: class, centre (world, m), yaw about world z and tilt from upright (rad)."""

    class_name: str
    position_m: tuple[float, float, float]
    yaw_rad: float
    tilt_rad: float


@dataclass(frozen=True)
class BlockVerdict:
    block_id: str
    class_name: str
    design_m: tuple[float, float, float]
    final_m: tuple[float, float, float] | None   # None: no block of its class is left to match
    off_m: float                                 # inf when unmatched
    yaw_off_rad: float
    tilt_rad: float

    @property
    def as_designed(self) -> bool:
        return self.off_m <= MAX_OFF_M and self.yaw_off_rad <= MAX_OFF_RAD and self.tilt_rad <= MAX_OFF_RAD


def compare(placed: Sequence[PlacedBlock], final: Sequence[BlockPose]) -> list[BlockVerdict]:
    """One verdict per design block, in the order given. Matching is greedy over all (design
    block, final block) pairs of a class, nearest first, so that two blocks of a class that stand
    each where the other was designed still both count."""
    pairs = sorted(((float(np.linalg.norm(np.subtract(f.position_m, p.centre_m))), i, j)
                    for i, p in enumerate(placed) for j, f in enumerate(final) if f.class_name == p.class_name))
    match: dict[int, int] = {}
    taken: set[int] = set()
    for _, i, j in pairs:
        if i not in match and j not in taken:
            match[i] = j
            taken.add(j)
    out = []
    for i, p in enumerate(placed):
        if i not in match:
            out.append(BlockVerdict(p.id, p.class_name, tuple(p.centre_m), None, math.inf, math.inf, math.inf))
            continue
        f = final[match[i]]
        symmetry = block_class(p.class_name).yaw_symmetry_rad
        out.append(BlockVerdict(p.id, p.class_name, tuple(p.centre_m), tuple(f.position_m),
                                float(np.linalg.norm(np.subtract(f.position_m, p.centre_m))),
                                yaw_error_rad(f.yaw_rad, p.yaw_rad, symmetry), f.tilt_rad))
    return out
