"""The shape of each block class: the profile of its top along the long side and its studs.

One definition for the simulation's meshes (sim.block_models), the synthetic ray caster of the
tests (testing.synthetic) and whoever reasons about tops (vision.top_shape). The shapes are the
course's own block models (locosim's Gazebo meshes), as measured in docs/blocks.md. Block frame
as in block_classes: origin at the body centre, x along the long side, y along the short side,
z up; metres. (The course's mesh files put the origin at the centre of the bottom face and the
long side along the mesh's y: block x = mesh y, block y = -mesh x, block z = mesh z - H / 2.)

- STUDS: flat, one stud per footprint unit (X2: two per row).
- CHAMFER (X1-Y2-Z2): one stud on the +x unit; from x = +1 mm a straight slope falls to 19 mm
  above the bottom at the -x end.
- FILLET (X1-Y3-Z2, X2-Y2-Z2): studs on the +x unit; the -x part is a convex curve falling to
  about 19 mm above the bottom at the -x end.
- TWINFILLET (X1-Y2-Z2): one stud at the centre, both ends rounded alike.
Every body is convex; every class has at least one stud on the flat part of its top.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.spatial import ConvexHull

from ur5_block_sorter.block_classes import (HEIGHT_GAP_M, SIDE_GAP_M, STUD_CHAMFER_M, STUD_HEIGHT_M,
                                            STUD_RADIUS_M, UNIT_XY_M, UNIT_Z_M, BlockClass)

#: Samples of a curved top (FILLET, TWINFILLET) between its knots.
CURVE_SAMPLES: int = 24

# The measured tops of the sloped classes: (x, height above the bottom) in millimetres, block
# frame x (mesh y), from the +x (stud) side towards -x. Between knots the top is the monotone
# cubic (PCHIP) through them; a straight chamfer has two knots.
_SLOPED_TOP_KNOTS_MM: dict[str, tuple[tuple[float, float], ...]] = {
    # the slope measured from +1 to -31 mm (19.3 mm), carried on to the end
    "X1-Y2-Z2-CHAMFER": ((1.0, 37.5), (-31.5, 19.0)),
    "X1-Y3-Z2-FILLET": ((15.0, 37.5), (11.0, 37.4), (3.0, 36.7), (-7.0, 35.2), (-25.0, 30.0),
                        (-37.0, 24.6), (-47.5, 18.8)),
    "X2-Y2-Z2-FILLET": ((-13.0, 37.5), (-15.0, 37.4), (-17.0, 37.0), (-21.0, 35.7), (-25.0, 33.1),
                        (-29.0, 28.2), (-31.0, 23.2), (-31.5, 19.0)),
    # TWINFILLET: the +x half; the -x half is its mirror.
    "X1-Y2-Z2-TWINFILLET": ((13.0, 37.5), (15.0, 37.4), (19.0, 36.6), (23.0, 34.8), (27.0, 31.4),
                            (29.0, 28.6), (31.0, 23.6), (31.5, 19.0)),
}


@dataclass(frozen=True)
class ShapeParams:
    """The dimensions of one model set (metres). The defaults are the course's blocks; the data
    set's randomised model sets vary them (sim.block_models.random_params)."""

    pitch_m: float = UNIT_XY_M
    side_gap_m: float = SIDE_GAP_M
    height_pitch_m: float = UNIT_Z_M
    height_gap_m: float = HEIGHT_GAP_M
    stud_radius_m: float = STUD_RADIUS_M
    stud_height_m: float = STUD_HEIGHT_M
    stud_chamfer_m: float = STUD_CHAMFER_M
    edge_chamfer_m: float = 0.0          # the body's vertical and top long edges cut by this
    # The shell (SPEC: every course block is hollow): walls, cross walls between units and the
    # top plate this thick, open at the bottom; each stud a tube with a wall and a cap.
    hollow: bool = True
    wall_m: float = 0.0012
    plate_m: float = 0.0012
    stud_wall_m: float = 0.0012
    stud_cap_m: float = 0.0012

    def size_m(self, cls: BlockClass) -> tuple[float, float, float]:
        """(length, width, body height) of `cls` in this model set."""
        return (cls.ny * self.pitch_m - self.side_gap_m, cls.nx * self.pitch_m - self.side_gap_m,
                cls.nz * self.height_pitch_m - self.height_gap_m)

    @property
    def scale(self) -> float:
        """Lengths of the top's knots scale with the pitch."""
        return self.pitch_m / UNIT_XY_M


NOMINAL = ShapeParams()


def _sloped_profile_mm(cls: BlockClass, length_mm: float, height_mm: float, scale: float) -> np.ndarray:
    """(k, 2) profile (x, height above the bottom) in mm of a sloped top, x from -L/2 to +L/2."""
    knots = np.array(_SLOPED_TOP_KNOTS_MM[cls.name], float)
    knots = np.column_stack([knots[:, 0] * scale, knots[:, 1] * height_mm / 37.5])
    half = length_mm / 2
    if cls.top == "TWINFILLET":
        knots[-1, 0] = half
        side = _curve(knots)
        left = side[::-1] * np.array([-1.0, 1.0])
        return np.vstack([left, side])
    knots[-1, 0] = -half
    curve = _curve(knots[::-1]) if cls.top == "FILLET" else knots[::-1]
    return np.vstack([curve, [[half, knots[0, 1]]]])


def _curve(knots: np.ndarray) -> np.ndarray:
    """The PCHIP curve through knots (x increasing or decreasing): CURVE_SAMPLES samples and
    the knots themselves."""
    order = np.argsort(knots[:, 0])
    xs, zs = knots[order, 0], knots[order, 1]
    fine = np.union1d(np.linspace(xs[0], xs[-1], CURVE_SAMPLES + 1), xs)
    pts = np.column_stack([fine, PchipInterpolator(xs, zs)(fine)])
    return pts if knots[0, 0] < knots[-1, 0] else pts[::-1]


def top_profile(cls: BlockClass, params: ShapeParams = NOMINAL) -> np.ndarray:
    """(k, 2) points of the top profile (x, z) in the block frame (metres, z from the body centre),
    x from -L/2 to +L/2, extruded across the whole width."""
    length, _, height = params.size_m(cls)
    if cls.top == "STUDS":
        return np.array([[-length / 2, height / 2], [length / 2, height / 2]])
    prof_mm = _sloped_profile_mm(cls, 1e3 * length, 1e3 * height, params.scale)
    return np.column_stack([prof_mm[:, 0] / 1e3, prof_mm[:, 1] / 1e3 - height / 2])


def block_to_mesh_frame(cls: BlockClass, points: np.ndarray) -> np.ndarray:
    """Points (..., 3) from the block frame to the course's mesh frame (origin at the centre of
    the bottom face, long side along y): mesh = (-block y, block x, block z + H / 2)."""
    p = np.asarray(points, float)
    return np.stack([-p[..., 1], p[..., 0], p[..., 2] + cls.height_m / 2], axis=-1)


def mesh_to_block_frame(cls: BlockClass, points: np.ndarray) -> np.ndarray:
    """The inverse of block_to_mesh_frame: block = (mesh y, -mesh x, mesh z - H / 2)."""
    p = np.asarray(points, float)
    return np.stack([p[..., 1], -p[..., 0], p[..., 2] - cls.height_m / 2], axis=-1)


def top_height_m(cls: BlockClass, x_m: np.ndarray, params: ShapeParams = NOMINAL) -> np.ndarray:
    """Height of the body's top above its bottom (metres) at block-frame x (studs left out)."""
    prof = top_profile(cls, params)
    _, _, height = params.size_m(cls)
    return np.interp(np.asarray(x_m, float), prof[:, 0], prof[:, 1]) + height / 2


def stud_centres_m(cls: BlockClass, params: ShapeParams = NOMINAL) -> list[tuple[float, float]]:
    """Block-frame (x, y) of every stud (metres): on the unit centres of the flat part of the top."""
    p = params.pitch_m
    unit_x = [(i - (cls.ny - 1) / 2) * p for i in range(cls.ny)]
    unit_y = [(j - (cls.nx - 1) / 2) * p for j in range(cls.nx)]
    if cls.top == "TWINFILLET":
        unit_x = [0.0]
    elif cls.top != "STUDS":
        unit_x = [unit_x[-1]]                    # the sloped classes keep the +x unit's studs
    return [(x, y) for x in unit_x for y in unit_y]


def body_halfspaces(cls: BlockClass, params: ShapeParams = NOMINAL) -> tuple[np.ndarray, np.ndarray]:
    """The body as half-spaces in a frame centred on this model set's body: outward unit normals
    (k, 3) and offsets (k,), inside where normals @ p <= offsets: the hull of the top profile
    extruded across the width down to the bottom, cut by the edge chamfers of `params`."""
    length, width, height = params.size_m(cls)
    hl, hw, hh = length / 2, width / 2, height / 2
    prof = top_profile(cls, params)
    outline = np.vstack([prof, [[hl, -hh], [-hl, -hh]]])
    pts = np.vstack([np.column_stack([outline[:, 0], np.full(len(outline), y), outline[:, 1]])
                     for y in (-hw, hw)])
    eq = ConvexHull(pts).equations
    normals, offsets = [tuple(n) for n in eq[:, :3]], list(-eq[:, 3])
    c = params.edge_chamfer_m
    if c > 0:
        r2 = math.sqrt(0.5)
        for sx in (1, -1):
            for sy in (1, -1):
                normals.append((sx * r2, sy * r2, 0.0))
                offsets.append((hl + hw - c) * r2)
        for sy in (1, -1):
            normals.append((0.0, sy * r2, r2))
            offsets.append((hw + hh - c) * r2)
    return np.array(normals, float), np.array(offsets, float)


def low_end_height_m(cls: BlockClass, params: ShapeParams = NOMINAL) -> float:
    """Height above the bottom (metres) of the lowest point of the body's top: the body height
    for a flat top, the low end of a slope (about 19 mm) otherwise."""
    prof = top_profile(cls, params)
    _, _, height = params.size_m(cls)
    return float(prof[:, 1].min() + height / 2)


def stud_span_m(cls: BlockClass, params: ShapeParams = NOMINAL) -> tuple[float, float]:
    """(lowest, highest) block-frame x (metres) covered by the studs (their radius included)."""
    xs = [x for x, _ in stud_centres_m(cls, params)]
    return min(xs) - params.stud_radius_m, max(xs) + params.stud_radius_m
