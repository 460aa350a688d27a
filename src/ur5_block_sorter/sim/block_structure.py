"""A block's collision as a few convex parts that follow its structure: walls, plate, studs.

A hollow block (SPEC: the course's are) collides as its shell does: the outer walls, the cross
walls between units and the top plate are boxes, a sloped top is a few boxes along chords of
its profile (the plate), the walls' part under a rounded top (a fillet: an arc of a circle) is
one cylinder per wall and arc, under a top of any other slope boxes along chords, and each
stud is solid from outside (a convex hull of its outer surface). Boxes and cylinders are
Bullet primitives, whose collision margin lies inside their size, so a 1.2 mm wall collides
1.2 mm thick (a convex hull's margin
stands about 1 mm outside it: a hull thinner than two margins cannot be inset, sim.convex). The
stud hulls are thick enough to be inset by the margin.

Nesting: a block set on another of the same pitch takes the lower studs into its cells. A
Z2 cell (36.3 mm deep) swallows a 19.5 mm stud whole; a Z1 cell is 17.3 mm deep, so there the
lower stud's chamfered top enters the upper stud's bore. The collision then leaves an octagonal
hole in the plate under each stud (bars and corner boxes around it) and starts the stud's solid
at the lower stud's height, which lets the lower stud in as the shell does.

Everything here is in the block frame (block_classes: origin at the nominal body centre, x the
long side, z up), metres; the parts come from a StructureSpec, which the project's models fill
from block_shapes and sim.block_meshes from a measured mesh.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ur5_block_sorter.sim.convex import hulls_obj_text, inset_hull

#: A sloped top becomes chords that lie under the profile by at most this (metres).
CHORD_TOLERANCE_M: float = 0.0002
#: The side walls' part under a sloped top follows coarser chords: they only need to reach
#: into the plate (1.2 mm), which lies over them and is what is seen from above (metres).
WALL_CHORD_TOLERANCE_M: float = 0.0008
#: Wall parts reach this far into each other so that no ray slips between them (metres).
OVERLAP_M: float = 0.0005
#: How far the corner boxes of a holed plate may stand out of the block's side (metres).
CORNER_OUT_M: float = 0.00015
#: A cell shallower than the studs are tall plus this gets holes under its studs (metres).
NEST_CLEARANCE_M: float = 0.0003
#: PyBullet loads a URDF's cylinders as cylinder primitives (exact, their margin inside) only
#: with this flag; without it, as 32-sided hulls with a margin outside.
CYLINDER_URDF_FLAGS: int = 128          # pybullet.URDF_USE_IMPLICIT_CYLINDER
#: Sides of the prism that stands for a cylinder in collision_check's rays.
CYLINDER_SIDES: int = 128
#: A sloped run of the top is an arc when a circle fits its points within this (metres).
ARC_FIT_M: float = 0.0001
#: A wall's cylinder under an arc has the arc's radius less this, so that it stays under the
#: top where the measured arc is a little off a circle (metres).
ARC_INSET_M: float = 0.00005


@dataclass(frozen=True)
class Box:
    """A box primitive: centre (3,), full size (3,) in its own axes, rpy (roll, pitch, yaw)."""

    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    what: str = ""


@dataclass(frozen=True)
class Hull:
    """A convex hull of points (k, 3); inset by Bullet's margin when written."""

    points: np.ndarray
    what: str = ""


@dataclass(frozen=True)
class Cylinder:
    """A cylinder primitive: centre (3,), radius and full length along its own z axis, rpy
    turning that axis into place. (PyBullet makes a URDF cylinder a hull unless the URDF is
    loaded with URDF_USE_IMPLICIT_CYLINDER: CYLINDER_URDF_FLAGS.)"""

    centre: tuple[float, float, float]
    radius_m: float
    length_m: float
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    what: str = ""


@dataclass(frozen=True)
class Arc:
    """A sloped run of the top profile that is an arc of a circle: centre (x, z), radius, and the
    x range of the run (metres, block frame)."""

    x_c: float
    z_c: float
    radius_m: float
    x0: float
    x1: float


@dataclass
class StudSpec:
    """One stud: its axis (x, y), outer radius, and the points of its outer surface from its
    base up (block frame; the hull of these is the stud's solid)."""

    x: float
    y: float
    radius_m: float
    outer_points: np.ndarray
    bore_radius_m: float = 0.0121


@dataclass
class StructureSpec:
    """What the collision needs of a block (metres, block frame).

    profile: (k, 2) points (x, z) of the body's top from x = -length/2 to +length/2 (the top is
    this profile extruded across the width; convex). unit_x / unit_y: the units' centres (the
    cross walls stand between them)."""

    length_m: float
    width_m: float
    bottom_z_m: float
    profile: np.ndarray
    unit_x: list[float]
    unit_y: list[float]
    studs: list[StudSpec]
    stud_height_m: float
    hollow: bool = True
    wall_m: float = 0.0012
    plate_m: float = 0.0012
    chords: np.ndarray = field(init=False)
    wall_chords: np.ndarray = field(init=False)
    arcs: list[Arc] = field(init=False)

    def __post_init__(self) -> None:
        self.chords = simplify_profile(np.asarray(self.profile, float), CHORD_TOLERANCE_M)
        self.wall_chords = simplify_profile(np.asarray(self.profile, float),
                                            min(WALL_CHORD_TOLERANCE_M, 0.6 * self.plate_m))
        self.arcs = profile_arcs(np.asarray(self.profile, float), self.length_m / 2, self.bottom_z_m)

    @property
    def top_z_m(self) -> float:
        """z of the body's highest (flat) top."""
        return float(self.profile[:, 1].max())

    @property
    def low_z_m(self) -> float:
        """z of the top's lowest point (the low end of a slope; the top itself when flat)."""
        return float(self.profile[:, 1].min())

    def top_at(self, x: np.ndarray | float) -> np.ndarray:
        """z of the chords' top at block x."""
        return np.interp(x, self.chords[:, 0], self.chords[:, 1])

    @property
    def shallow_cells(self) -> bool:
        """True when a lower block's studs do not fit under the plate (Z1 cells)."""
        return self.hollow and self.top_z_m - self.plate_m - self.bottom_z_m < self.stud_height_m + NEST_CLEARANCE_M


def simplify_profile(profile: np.ndarray, tol_m: float) -> np.ndarray:
    """The fewest vertices of the polyline (k, 2) whose chords stay within tol_m of it
    (Douglas-Peucker; the ends kept). Chords of a convex top lie under it."""
    keep = np.zeros(len(profile), bool)
    keep[[0, -1]] = True
    stack = [(0, len(profile) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = profile[i], profile[j]
        d = b - a
        n = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-12)
        dist = np.abs((profile[i + 1:j] - a) @ n)
        k = int(np.argmax(dist))
        if dist[k] > tol_m:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return profile[keep]


def fit_circle(points: np.ndarray) -> tuple[float, float, float]:
    """(x_c, z_c, radius) of the least-squares circle through points (k, 2) (Kasa's fit)."""
    x, z = points[:, 0], points[:, 1]
    a = np.column_stack([x, z, np.ones(len(x))])
    (d, e, f), *_ = np.linalg.lstsq(a, -(x ** 2 + z ** 2), rcond=None)
    x_c, z_c = -d / 2, -e / 2
    return float(x_c), float(z_c), float(math.sqrt(max(x_c ** 2 + z_c ** 2 - f, 0.0)))


def _sloped_runs(profile: np.ndarray) -> list[np.ndarray]:
    """The runs of profile points below its flat top, each with the flat point beside it."""
    low = profile[:, 1] < profile[:, 1].max() - 1e-4
    runs, i = [], 0
    while i < len(profile):
        if not low[i]:
            i += 1
            continue
        j = i
        while j + 1 < len(profile) and low[j + 1]:
            j += 1
        runs.append(profile[max(i - 1, 0):min(j + 2, len(profile))])
        i = j + 1
    return runs


def profile_arcs(profile: np.ndarray, half_length_m: float, bottom_z_m: float) -> list[Arc]:
    """The sloped runs of a profile (k, 2) that are arcs, each fitted within ARC_FIT_M and its
    whole disc (radius less ARC_INSET_M) inside the side of the block: within its ends, over its
    bottom and under the profile's points; each run reaches an end of the block. Every run must be
    one, else [] (the walls then follow chords)."""
    arcs = []
    for run in _sloped_runs(profile):
        if len(run) < 4:
            return []
        x_c, z_c, r = fit_circle(run)
        if np.max(np.abs(np.hypot(run[:, 0] - x_c, run[:, 1] - z_c) - r)) > ARC_FIT_M:
            return []
        r_in = r - ARC_INSET_M
        # Over the disc every measured point of the profile lies outside it (radially: near a
        # steep end a small error along the arc is a large one in z), none under its centre.
        dx, dz = profile[:, 0] - x_c, profile[:, 1] - z_c
        over = np.abs(dx) < r_in
        outside = (np.hypot(dx, dz) >= r_in - ARC_FIT_M) & (dz >= -ARC_FIT_M)
        at_end = run[:, 0].min() <= -half_length_m + 1e-3 or run[:, 0].max() >= half_length_m - 1e-3
        if (not outside[over].all() or abs(x_c) + r_in > half_length_m + ARC_FIT_M
                or z_c - r_in < bottom_z_m or not at_end):
            return []
        arcs.append(Arc(x_c, z_c, r, float(run[:, 0].min()), float(run[:, 0].max())))
    return arcs


def _chord_frame(p1: np.ndarray, p2: np.ndarray) -> tuple[float, float, np.ndarray]:
    """(length, angle about -y as URDF pitch, downward unit normal (x, z)) of a chord."""
    d = p2 - p1
    theta = math.atan2(d[1], d[0])
    return float(np.hypot(*d)), -theta, np.array([math.sin(theta), -math.cos(theta)])


def _box_under_chord(p1, p2, y_c: float, width_y: float, depth: float, what: str) -> Box:
    """A box whose top face is the chord p1-p2 (x, z), depth down from it, width_y across."""
    length, pitch, down = _chord_frame(np.asarray(p1), np.asarray(p2))
    mid = (np.asarray(p1) + np.asarray(p2)) / 2 + down * depth / 2
    return Box((float(mid[0]), y_c, float(mid[1])), (length, width_y, depth), (0.0, pitch, 0.0), what)


def _vertical_box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, what: str) -> Box:
    return Box(((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), (x1 - x0, y1 - y0, z1 - z0), (0.0, 0.0, 0.0), what)


def _long_wall(spec: StructureSpec, y_c: float, what: str) -> list[Box | Cylinder]:
    """A wall along x at y_c: a box up to the top's low point, and above it under a rounded
    top a cylinder per arc, under any other a box from each chord down into that box."""
    hl, w = spec.length_m / 2, spec.wall_m
    parts: list[Box | Cylinder] = [_vertical_box(-hl, hl, y_c - w / 2, y_c + w / 2, spec.bottom_z_m, spec.low_z_m, what)]
    if spec.arcs:
        # Between the arcs the top is flat: a box from the low point up to it, reaching each
        # arc's centre, where the disc is as high as the top.
        x0, x1 = -hl, hl
        for arc in spec.arcs:
            parts.append(Cylinder((arc.x_c, y_c, arc.z_c), arc.radius_m - ARC_INSET_M, w, (math.pi / 2, 0.0, 0.0),
                                  what + " under the top"))
            if arc.x0 + arc.x1 < 0:
                x0 = max(x0, min(arc.x_c, arc.x1))
            else:
                x1 = min(x1, max(arc.x_c, arc.x0))
        if x1 > x0:
            parts.append(_vertical_box(x0, x1, y_c - w / 2, y_c + w / 2, spec.low_z_m - OVERLAP_M, spec.top_z_m,
                                       what + " under the top"))
        return parts
    for p1, p2 in zip(spec.wall_chords[:-1], spec.wall_chords[1:]):
        rise = max(p1[1], p2[1]) - spec.low_z_m
        if rise < 1e-4:
            continue
        _, pitch, _ = _chord_frame(p1, p2)
        parts.append(_box_under_chord(p1, p2, y_c, w, (rise + OVERLAP_M) / math.cos(pitch), what + " under the top"))
    # At an end of the block where a steep chord ends above the wall's box, the box under the
    # chord is cut square to it and leaves a sliver of the wall by the end: a box fills it.
    for p1, p2 in (spec.wall_chords[:2], spec.wall_chords[-2:]):
        low = min(p1[1], p2[1])
        if abs(p2[1] - p1[1]) > abs(p2[0] - p1[0]) and low > spec.low_z_m + 1e-5:
            parts.append(_vertical_box(min(p1[0], p2[0]), max(p1[0], p2[0]), y_c - w / 2, y_c + w / 2,
                                       spec.low_z_m - OVERLAP_M, low, what + " by the end"))
    return parts


def _cross_wall(spec: StructureSpec, x_c: float, what: str) -> Box:
    """A wall across the block at x_c, up to the lowest top over its thickness."""
    w, hw = spec.wall_m, spec.width_m / 2
    xs = np.linspace(max(x_c - w / 2, -spec.length_m / 2), min(x_c + w / 2, spec.length_m / 2), 5)
    top = float(spec.top_at(xs).min())
    return _vertical_box(xs[0], xs[-1], -hw, hw, spec.bottom_z_m, top, what)


def _plate(spec: StructureSpec) -> list[Box]:
    """The top plate: a box under each chord (the flat one holed under the studs when the
    cells are shallow)."""
    parts = []
    for p1, p2 in zip(spec.chords[:-1], spec.chords[1:]):
        flat = abs(p1[1] - spec.top_z_m) < 1e-6 and abs(p2[1] - spec.top_z_m) < 1e-6
        if flat and spec.shallow_cells:
            parts += _holed_plate(spec, float(p1[0]), float(p2[0]))
        else:
            parts.append(_box_under_chord(p1, p2, 0.0, spec.width_m, spec.plate_m, "plate"))
    return parts


def hole_apothem_m(stud: StudSpec) -> float:
    """Apothem of the octagonal hole under a stud: the stud's bore (the hole the shell has
    there), but with its corners inside the stud's solid (a 48-gon of the stud's radius), so
    that from above the plate and the stud leave no gap."""
    return min(stud.bore_radius_m, 0.92 * stud.radius_m)


def _holed_plate(spec: StructureSpec, x_lo: float, x_hi: float) -> list[Box]:
    """The flat plate from x_lo to x_hi with an octagonal hole under every stud: strips
    between the rows of holes, bars between the holes of a row, four corner boxes per hole."""
    t = spec.plate_m
    z0, z1 = spec.top_z_m - t, spec.top_z_m
    hw = spec.width_m / 2
    rows = sorted({round(s.y, 6) for s in spec.studs})
    s = min(hole_apothem_m(st) for st in spec.studs)
    parts = []
    y_edges = [-hw] + [e for y in rows for e in (y - s, y + s)] + [hw]
    for y0, y1 in zip(y_edges[0::2], y_edges[1::2]):
        parts.append(_vertical_box(x_lo, x_hi, y0, y1, z0, z1, "plate"))
    for y in rows:
        xs = sorted(st.x for st in spec.studs if abs(st.y - y) < 1e-6)
        x_edges = [x_lo] + [e for x in xs for e in (x - s, x + s)] + [x_hi]
        for x0, x1 in zip(x_edges[0::2], x_edges[1::2]):
            if x1 - x0 > 1e-5:
                parts.append(_vertical_box(x0, x1, y - s, y + s, z0, z1, "plate"))
    a = s * math.tan(math.pi / 8)                 # half a side of the octagon
    for st in spec.studs:
        same_row = [abs(o.x - st.x) / 2 for o in spec.studs if o is not st and abs(o.y - st.y) < 1e-6]
        other_rows = [abs(o.y - st.y) / 2 for o in spec.studs if abs(o.y - st.y) > 1e-6]
        reach_x = min([st.x - x_lo, x_hi - st.x] + same_row)
        reach_y = min([hw - st.y, st.y + hw] + other_rows)
        # Each corner box lies on the octagon's diagonal side and reaches the corner (s, s)
        # of the hole's square. Its own outer corners would stand out of a narrow block's side
        # (X1: 15.5 mm from the stud's axis): each end is cut back along the side by what
        # stands out beyond CORNER_OUT_M (a sliver of the plate at the octagon's vertex is
        # left open instead: under 0.3 mm across).
        depth = s * (math.sqrt(2) - 1)
        out_x = max(0.0, math.sqrt(2) * (s + depth / math.sqrt(2) - reach_x - CORNER_OUT_M))
        out_y = max(0.0, math.sqrt(2) * (s + depth / math.sqrt(2) - reach_y - CORNER_OUT_M))
        for sx in (1, -1):
            for sy in (1, -1):
                nu = np.array([sx, sy]) / math.sqrt(2)
                tau = np.array([-sx, sy]) / math.sqrt(2)        # from the x-side vertex to the y-side one
                c = np.array([st.x, st.y]) + nu * (s + depth / 2) + tau * (out_x - out_y) / 2
                yaw = math.atan2(tau[1], tau[0])
                parts.append(Box((float(c[0]), float(c[1]), (z0 + z1) / 2), (2 * a - out_x - out_y, depth, t),
                                 (0.0, 0.0, yaw), "plate by a stud"))
    return parts


def _stud_hull(spec: StructureSpec, stud: StudSpec) -> Hull:
    """The stud solid from outside; over a shallow cell it starts at the height a lower stud
    reaches, so that the hole under it stays open."""
    pts = np.asarray(stud.outer_points, float)
    if spec.shallow_cells:
        z_start = spec.bottom_z_m + spec.stud_height_m
        ring = pts[np.argsort(pts[:, 2])][: max(8, len(pts) // 3)]
        low = np.column_stack([ring[:, :2], np.full(len(ring), z_start)])
        pts = np.vstack([low, pts[pts[:, 2] > z_start]])
    return Hull(pts, "stud")


def collision_parts(spec: StructureSpec) -> list[Box | Cylinder | Hull]:
    """The convex parts of the block's collision (see the module's docstring)."""
    if not spec.hollow:
        hl, hw = spec.length_m / 2, spec.width_m / 2
        outline = np.vstack([spec.chords, [[hl, spec.bottom_z_m], [-hl, spec.bottom_z_m]]])
        body = np.vstack([np.column_stack([outline[:, 0], np.full(len(outline), y), outline[:, 1]]) for y in (-hw, hw)])
        return [Hull(body, "body")] + [_stud_hull(spec, st) for st in spec.studs]
    hl, hw, w = spec.length_m / 2, spec.width_m / 2, spec.wall_m
    parts: list[Box | Cylinder | Hull] = []
    parts += _long_wall(spec, -hw + w / 2, "side wall") + _long_wall(spec, hw - w / 2, "side wall")
    parts += [_cross_wall(spec, -hl + w / 2, "end wall"), _cross_wall(spec, hl - w / 2, "end wall")]
    for a, b in zip(spec.unit_x, spec.unit_x[1:]):
        parts.append(_cross_wall(spec, (a + b) / 2, "cross wall"))
    for a, b in zip(spec.unit_y, spec.unit_y[1:]):
        parts += _long_wall(spec, (a + b) / 2, "cross wall")
    parts += _plate(spec)
    parts += [_stud_hull(spec, st) for st in spec.studs]
    return parts


def _primitive_xml(centre, rpy, geometry: str) -> str:
    return (f'    <collision>\n      <origin xyz="{centre[0]:.6f} {centre[1]:.6f} {centre[2]:.6f}" '
            f'rpy="{rpy[0]:.6f} {rpy[1]:.6f} {rpy[2]:.6f}"/>\n'
            f'      <geometry>{geometry}</geometry>\n    </collision>')


def collision_xml(parts: list[Box | Cylinder | Hull], hull_file: str | None) -> list[str]:
    """URDF <collision> elements: one per box or cylinder, and one mesh element for all the hulls
    (written with hulls_text into hull_file)."""
    out = []
    for p in parts:
        if isinstance(p, Box):
            out.append(_primitive_xml(p.centre, p.rpy, f'<box size="{p.size[0]:.6f} {p.size[1]:.6f} {p.size[2]:.6f}"/>'))
        elif isinstance(p, Cylinder):
            out.append(_primitive_xml(p.centre, p.rpy, f'<cylinder radius="{p.radius_m:.6f}" length="{p.length_m:.6f}"/>'))
    if any(isinstance(p, Hull) for p in parts):
        if hull_file is None:
            raise ValueError("the parts hold hulls: name the OBJ file that carries them")
        out.append(f'    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
                   f'      <geometry><mesh filename="{hull_file}"/></geometry>\n    </collision>')
    return out


def hulls_text(parts: list[Box | Cylinder | Hull], name: str) -> str | None:
    """The OBJ text of the parts' hulls, each inset by Bullet's margin; None when there is none."""
    hulls = [inset_hull(p.points) for p in parts if isinstance(p, Hull)]
    return hulls_obj_text(hulls, name) if hulls else None


def cell_spans(centres: list[float], half: float, wall: float) -> list[tuple[float, float]]:
    """(lo, hi) of each cell's inside along one axis: the outer walls at +-half and a cross
    wall centred between neighbouring unit centres, each `wall` thick."""
    walls = [(a + b) / 2 for a, b in zip(centres, centres[1:])]
    return list(zip([-half + wall] + [c + wall / 2 for c in walls], [c - wall / 2 for c in walls] + [half - wall]))


def cell_bounds(spec: StructureSpec) -> list[tuple[float, float, float, float, float]]:
    """(x0, x1, y0, y1, ceiling z) of every cell's inside: between the walls, under the plate
    (the ceiling is the lowest over the cell)."""
    if not spec.hollow:
        return []
    w, hl, hw = spec.wall_m, spec.length_m / 2, spec.width_m / 2
    out = []
    for x0, x1 in cell_spans(spec.unit_x, hl, w):
        ceiling = float(spec.top_at(np.linspace(x0, x1, 33)).min()) - spec.plate_m
        out += [(x0, x1, y0, y1, ceiling) for y0, y1 in cell_spans(spec.unit_y, hw, w)]
    return out


def ray_box(spec: StructureSpec):
    """What collision_check's rays need of this structure."""
    from ur5_block_sorter.sim.collision_check import BlockBox

    top = max(float(np.max(st.outer_points[:, 2])) for st in spec.studs) if spec.studs else spec.top_z_m
    bands = ([(st.x, st.y, st.radius_m, spec.top_z_m, spec.bottom_z_m + spec.stud_height_m) for st in spec.studs]
             if spec.shallow_cells else [])
    return BlockBox(spec.length_m, spec.width_m, spec.bottom_z_m, top, cell_bounds(spec),
                    [(st.x, st.y, st.radius_m) for st in spec.studs], bands)


def polytopes(parts: list[Box | Cylinder | Hull]):
    """The parts as Bullet collides with them, for collision_check: a box as it is, a cylinder
    as a prism of CYLINDER_SIDES sides around it (under 0.01 mm off it at 20 mm radius), a hull
    as written (inset by the margin) grown by the margin again."""
    from scipy.spatial.transform import Rotation

    from ur5_block_sorter.sim.collision_check import box_polytope, hull_polytope
    from ur5_block_sorter.sim.convex import COLLISION_MARGIN_M

    out = []
    for p in parts:
        if isinstance(p, Box):
            out.append(box_polytope(p.centre, p.size, Rotation.from_euler("xyz", p.rpy).as_matrix()))
        elif isinstance(p, Cylinder):
            a = np.linspace(0.0, 2 * math.pi, CYLINDER_SIDES, endpoint=False)
            ring = np.column_stack([p.radius_m * np.cos(a), p.radius_m * np.sin(a)])
            local = np.vstack([np.column_stack([ring, np.full(len(a), h)]) for h in (-p.length_m / 2, p.length_m / 2)])
            pts = local @ Rotation.from_euler("xyz", p.rpy).as_matrix().T + np.asarray(p.centre)
            out.append(hull_polytope(pts))
        else:
            out.append(hull_polytope(inset_hull(p.points), COLLISION_MARGIN_M))
    return out
