"""The seeded scene generator: which classes, which colours and where.

Blocks rest on the table at random yaw, with their footprints (rotated rectangles) at least a
gap apart, clear of the table edges, of the elevated strip and of the disc under the UR5 base
axis that the arm cannot reach with the tool pointing down. With poses "upright" every block
stands on its bottom; with "any" each one rests on a face drawn with the seed (its bottom, one
of its four lateral faces or its top: block_pose.FACES a third each), and its footprint and
height are then another pair of its three sizes (its studs included). All draws come from one
numpy Generator in a fixed order (classes, colours, [faces,] poses), so a seed fixes the scene;
"upright" draws exactly what it drew before faces existed. Given keep_clear rectangles (world,
axis-aligned: a structure's site) no footprint overlaps any of them: a pose over one is a failed
try like the other checks, so without rectangles the draws and the scene are the same as before.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ur5_block_sorter import block_classes, block_pose, world
from ur5_block_sorter.frames import rotation_from_quaternion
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

_HALF_TURN = math.sqrt(0.5)
#: The resting faces a scene of poses "any" draws from: (face down, its block_pose name, the
#: turn (quaternion x, y, z, w) that puts it down, before the yaw about world z), with the chance
#: of each: a third for the bottom, the top and the lateral faces together.
RESTING_FACES: tuple[tuple[str, str, tuple[float, float, float, float], float], ...] = (
    ("-z", block_pose.BOTTOM, (0.0, 0.0, 0.0, 1.0), 1 / 3),
    ("+y", block_pose.SIDE, (-_HALF_TURN, 0.0, 0.0, _HALF_TURN), 1 / 12),   # a long side
    ("-y", block_pose.SIDE, (_HALF_TURN, 0.0, 0.0, _HALF_TURN), 1 / 12),
    ("+x", block_pose.SIDE, (0.0, _HALF_TURN, 0.0, _HALF_TURN), 1 / 12),    # an end
    ("-x", block_pose.SIDE, (0.0, -_HALF_TURN, 0.0, _HALF_TURN), 1 / 12),
    ("+z", block_pose.TOP, (1.0, 0.0, 0.0, 0.0), 1 / 3),                    # on its studs
)


@dataclass(frozen=True)
class Placement:
    """Where one block is spawned: world (x, y) of its body centre (m), yaw (rad), colour; the
    face drawn to be down (block_pose name), the turn that puts it down (quaternion x, y, z, w,
    applied before the yaw) and the height of the body centre above the table top when it rests
    so (m)."""

    class_name: str
    x_m: float
    y_m: float
    yaw_rad: float
    colour_rgba: tuple[float, float, float, float]
    face: str
    turn_xyzw: tuple[float, float, float, float]
    centre_height_m: float

    def orientation_xyzw(self) -> tuple[float, float, float, float]:
        """The block's world attitude: the yaw about world z after the turn."""
        return quaternion_multiply((0.0, 0.0, math.sin(self.yaw_rad / 2), math.cos(self.yaw_rad / 2)),
                                   self.turn_xyzw)


def quaternion_multiply(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """a * b of quaternions (x, y, z, w): the rotation b, then a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def turned_extent(cls: block_classes.BlockClass, turn_xyzw: Sequence[float]
                  ) -> tuple[tuple[float, float], tuple[float, float], float]:
    """The box a block of class cls fills once turned by turn_xyzw (before any yaw), in a frame
    at its body centre with world axes: ((x min, x max), (y min, y max), z min) in metres. The
    box is the body with its studs (a slab STUD_HEIGHT_M thick over the whole top), so that a
    lying block's studs are part of its footprint and an upside-down block rests on them."""
    half = np.array([cls.length_m / 2, cls.width_m / 2, cls.height_m / 2])
    lo = -half
    hi = half + np.array([0.0, 0.0, block_classes.STUD_HEIGHT_M])
    corners = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                        for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    turned = corners @ rotation_from_quaternion(*turn_xyzw).T
    mins, maxs = turned.min(axis=0), turned.max(axis=0)
    return (float(mins[0]), float(maxs[0])), (float(mins[1]), float(maxs[1])), float(mins[2])


def choose_classes(rng: np.random.Generator, n_blocks: int) -> list[str]:
    """n random class names: without replacement while n <= 11 (each class has one slot on
    the strip), with replacement beyond."""
    names = block_classes.CLASS_NAMES
    if n_blocks <= len(names):
        idx = rng.choice(len(names), size=n_blocks, replace=False)
    else:
        idx = rng.integers(0, len(names), size=n_blocks)
    return [names[int(i)] for i in idx]


def footprint_corners(length: float, width: float, x: float, y: float, yaw: float,
                      offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(4, 2) world corners of a length x width rectangle turned by yaw about (x, y), whose
    centre is `offset` from (x, y) before the turn (m; a lying block's studs make its footprint
    reach farther on one side of its body centre)."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * np.array([length / 2, width / 2]) + np.array(offset)
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def draw_faces(rng: np.random.Generator, n_blocks: int, poses: str) -> list[int]:
    """Indices into RESTING_FACES, one per block: all upright (nothing drawn) for poses
    "upright", drawn with RESTING_FACES' chances for "any"."""
    if block_pose.check_poses(poses) == block_pose.UPRIGHT:
        return [0] * n_blocks
    chances = [f[3] for f in RESTING_FACES]
    return [int(i) for i in rng.choice(len(RESTING_FACES), size=n_blocks, p=chances)]


@dataclass(frozen=True)
class RestingShape:
    """A class resting on one face: its footprint before the yaw (length along x, width along y,
    centre offset from the body centre, m), the height of its body centre above the table (m),
    and the face (block_pose name) and turn of RESTING_FACES."""

    length_m: float
    width_m: float
    offset_m: tuple[float, float]
    centre_height_m: float
    face: str
    turn_xyzw: tuple[float, float, float, float]


def resting_shape(cls: block_classes.BlockClass, face_index: int) -> RestingShape:
    """The footprint and height of a block of class cls resting on RESTING_FACES[face_index]."""
    _, face, turn, _ = RESTING_FACES[face_index]
    (x0, x1), (y0, y1), z0 = turned_extent(cls, turn)
    if face_index == 0:      # upright: the body's own footprint, exactly as before faces existed
        return RestingShape(cls.length_m, cls.width_m, (0.0, 0.0), cls.height_m / 2, face, turn)
    return RestingShape(x1 - x0, y1 - y0, ((x0 + x1) / 2, (y0 + y1) / 2), -z0, face, turn)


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


def check_keep_clear(keep_clear: Sequence[Sequence[float]]) -> list[np.ndarray]:
    """The keep_clear rectangles (x_min, y_min, x_max, y_max), world metres, as (4, 2) corner
    arrays for rectangles_apart. ValueError naming the field, the index, the value and what is
    allowed for a rectangle that is not 4 finite numbers with x_min < x_max and y_min < y_max."""
    allowed = ("allowed: 4 finite numbers (x_min, y_min, x_max, y_max) in metres with x_min < x_max "
               "and y_min < y_max")
    polygons = []
    for index, rect in enumerate(keep_clear):
        try:
            if isinstance(rect, (str, bytes)):   # "1234" would iterate as four digits
                raise TypeError
            values = [float(v) for v in rect]
        except (TypeError, ValueError):
            raise ValueError(f"keep_clear[{index}] = {rect!r} is not allowed; {allowed}") from None
        if len(values) != 4 or not all(math.isfinite(v) for v in values) \
                or not (values[0] < values[2] and values[1] < values[3]):
            raise ValueError(f"keep_clear[{index}] = {rect!r} is not allowed; {allowed}")
        x0, y0, x1, y1 = values
        polygons.append(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    return polygons


def _clear_of(corners: np.ndarray, keep_clear: Sequence[np.ndarray]) -> bool:
    """True when the footprint does not overlap any keep_clear rectangle. No gap is added: the
    caller's rectangle already holds its own margin, and touching counts as clear."""
    return all(rectangles_apart(corners, rect, 0.0) for rect in keep_clear)


#: The most blocks a scene may ask for: the spawner fits 40 blocks of random classes in the
#: reachable part of the table (seeds 0-4, 0.4 s each); a larger count is refused at once, before
#: any class is drawn (2**31 - 1 blocks once took 4 GB and the node).
MAX_BLOCKS: int = 40


def layout(rng: np.random.Generator, n_blocks: int, classes: Sequence[str] | None,
           cfg: SimConfig, poses: str = block_pose.UPRIGHT,
           keep_clear: Sequence[tuple[float, float, float, float]] = ()) -> list[Placement]:
    """A random scene of n_blocks (or of the given classes, which may repeat; then n_blocks is
    ignored), every block upright (poses "upright") or each on a face drawn with the seed ("any"),
    no footprint overlapping a keep_clear rectangle (world x_min, y_min, x_max, y_max, metres).

    Raises ValueError for bad poses, bad keep_clear rectangles, an unknown class or when the
    blocks do not fit; a count above MAX_BLOCKS, bad poses and bad rectangles are refused before
    anything is drawn."""
    block_pose.check_poses(poses)
    clear_rects = check_keep_clear(keep_clear)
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
    shapes = [resting_shape(block_classes.block_class(name), f)
              for name, f in zip(names, draw_faces(rng, len(names), poses))]
    # Crowded scenes relax the gap, never below hard_min_gap_m.
    gaps = [cfg.min_gap_m, (cfg.min_gap_m + cfg.hard_min_gap_m) / 2, cfg.hard_min_gap_m]
    for gap in gaps:
        placed: list[tuple[np.ndarray, Placement]] = []
        for name, colour, shape in zip(names, colours, shapes):
            for _ in range(MAX_TRIES_PER_BLOCK):
                x = float(rng.uniform(*cfg.spawn_x_range_m))
                y = float(rng.uniform(*cfg.spawn_y_range_m))
                yaw = float(rng.uniform(-math.pi, math.pi))
                corners = footprint_corners(shape.length_m, shape.width_m, x, y, yaw, shape.offset_m)
                if not _pose_ok(corners, x, y, cfg) or not _clear_of(corners, clear_rects):
                    continue
                if all(rectangles_apart(corners, other, gap) for other, _ in placed):
                    placed.append((corners, Placement(name, x, y, yaw, colour, shape.face, shape.turn_xyzw,
                                                      shape.centre_height_m)))
                    break
            else:
                break
        if len(placed) == len(names):
            return [p for _, p in placed]
    clear = f" clear of {len(clear_rects)} keep_clear rectangle(s)" if clear_rects else ""
    raise ValueError(f"could not place {len(names)} blocks with gaps >= {cfg.hard_min_gap_m} m "
                     f"in the reachable part of the table{clear}")
