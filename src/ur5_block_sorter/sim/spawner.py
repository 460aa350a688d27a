"""The seeded scene generator: which classes, which colours and where.

Blocks stand upright on the table, at random yaw, with their footprints (rotated rectangles)
at least a gap apart, clear of the table edges, of the elevated strip and of the disc under
the UR5 base axis that the arm cannot reach with the tool pointing down. All draws come from
one numpy Generator in a fixed order (classes, colours, poses), so a seed fixes the scene.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ur5_block_sorter import block_classes, world
from ur5_block_sorter.sim.config import SimConfig

#: Block colours (RGBA), one drawn per block.
PALETTE: tuple[tuple[float, float, float, float], ...] = (
    (0.85, 0.12, 0.10, 1.0),   # red
    (0.10, 0.55, 0.20, 1.0),   # green
    (0.12, 0.30, 0.85, 1.0),   # blue
    (0.95, 0.80, 0.10, 1.0),   # yellow
    (0.95, 0.50, 0.08, 1.0),   # orange
    (0.55, 0.20, 0.70, 1.0),   # purple
    (0.10, 0.75, 0.80, 1.0),   # cyan
    (0.95, 0.45, 0.65, 1.0),   # pink
    (0.55, 0.85, 0.20, 1.0),   # lime
    (0.15, 0.15, 0.18, 1.0),   # black
    (0.96, 0.96, 0.94, 1.0),   # white
)

MAX_TRIES_PER_BLOCK = 400


@dataclass(frozen=True)
class Placement:
    """Where one block is spawned: world (x, y) of its centre (m), yaw (rad), colour."""

    class_name: str
    x_m: float
    y_m: float
    yaw_rad: float
    colour_rgba: tuple[float, float, float, float]


def choose_classes(rng: np.random.Generator, n_blocks: int) -> list[str]:
    """n random class names: without replacement while n <= 11 (each class has one slot on
    the strip), with replacement beyond."""
    names = block_classes.CLASS_NAMES
    if n_blocks <= len(names):
        idx = rng.choice(len(names), size=n_blocks, replace=False)
    else:
        idx = rng.integers(0, len(names), size=n_blocks)
    return [names[int(i)] for i in idx]


def footprint_corners(length: float, width: float, x: float, y: float, yaw: float) -> np.ndarray:
    """(4, 2) world corners of a length x width rectangle centred at (x, y), turned by yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * np.array([length / 2, width / 2])
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def rectangles_apart(a: np.ndarray, b: np.ndarray, gap: float) -> bool:
    """True when convex polygons a, b (k, 2) are at least `gap` apart along some edge normal
    (separating axis test; conservative at corners)."""
    for poly in (a, b):
        for k in range(len(poly)):
            edge = poly[(k + 1) % len(poly)] - poly[k]
            n = np.array([-edge[1], edge[0]])
            n /= np.linalg.norm(n)
            pa, pb = a @ n, b @ n
            if pa.max() + gap <= pb.min() or pb.max() + gap <= pa.min():
                return True
    return False


def _pose_ok(corners: np.ndarray, x: float, y: float, cfg: SimConfig) -> bool:
    x0, x1 = world.TABLE_X_RANGE_M
    y0, y1 = world.TABLE_Y_RANGE_M
    m = cfg.edge_margin_m
    if corners[:, 0].min() < x0 + m or corners[:, 0].max() > x1 - m:
        return False
    strip_front = world.STRIP_CENTRE_M[1] + world.STRIP_SIZE_M[1] / 2
    if corners[:, 1].min() < max(y0, strip_front) + m or corners[:, 1].max() > y1 - m:
        return False
    bx, by = world.BASE_AXIS_XY_M
    return math.hypot(x - bx, y - by) >= cfg.base_clearance_m


#: The most blocks a scene may ask for: the spawner fits 40 blocks of random classes in the
#: reachable part of the table (seeds 0-4, 0.4 s each); a larger count is refused at once, before
#: any class is drawn (2**31 - 1 blocks once took 4 GB and the node).
MAX_BLOCKS: int = 40


def layout(rng: np.random.Generator, n_blocks: int, classes: Sequence[str] | None,
           cfg: SimConfig) -> list[Placement]:
    """A random scene of n_blocks (or of the given classes, then n_blocks is ignored).

    Raises ValueError for an unknown class or when the blocks do not fit; a count above
    MAX_BLOCKS is refused before anything is drawn."""
    if classes is None:
        if not 0 <= n_blocks <= MAX_BLOCKS:
            raise ValueError(f"n_blocks = {n_blocks} is out of range; allowed 0 .. {MAX_BLOCKS} "
                             "(what the reachable part of the table holds)")
        names = choose_classes(rng, n_blocks)
    else:
        if len(classes) > MAX_BLOCKS:
            raise ValueError(f"classes: {len(classes)} names is out of range; allowed 0 .. {MAX_BLOCKS}")
        names = [block_classes.block_class(c).name for c in classes]   # validates
    colours = [PALETTE[int(i)] for i in rng.integers(0, len(PALETTE), size=len(names))]
    # Crowded scenes relax the gap, never below hard_min_gap_m.
    gaps = [cfg.min_gap_m, (cfg.min_gap_m + cfg.hard_min_gap_m) / 2, cfg.hard_min_gap_m]
    for gap in gaps:
        placed: list[tuple[np.ndarray, Placement]] = []
        for name, colour in zip(names, colours):
            cls = block_classes.block_class(name)
            for _ in range(MAX_TRIES_PER_BLOCK):
                x = float(rng.uniform(*cfg.spawn_x_range_m))
                y = float(rng.uniform(*cfg.spawn_y_range_m))
                yaw = float(rng.uniform(-math.pi, math.pi))
                corners = footprint_corners(cls.length_m, cls.width_m, x, y, yaw)
                if not _pose_ok(corners, x, y, cfg):
                    continue
                if all(rectangles_apart(corners, other, gap) for other, _ in placed):
                    placed.append((corners, Placement(name, x, y, yaw, colour)))
                    break
            else:
                break
        if len(placed) == len(names):
            return [p for _, p in placed]
    raise ValueError(f"could not place {len(names)} blocks with gaps >= {cfg.hard_min_gap_m} m "
                     f"in the reachable part of the table")
