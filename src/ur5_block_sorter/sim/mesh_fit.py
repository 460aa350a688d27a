"""The structure of a block measured on a mesh (a user's STL), for its collision.

The course's blocks are shells of a known structure (SPEC.md): outer walls, a cross wall
between units, a top plate, studs that are tubes. `fit_structure` measures that structure's
dimensions on a mesh with rays (no dimension is taken from SPEC but the number of units): the
top's profile along the long side, whether the cells are open, the walls' and the plate's
thickness, each stud's outside (its own vertices) and bore. The result is a
block_structure.StructureSpec, or None when the mesh is not of that structure (then
sim.block_meshes falls back to a convex decomposition). Whether the fit is good is not decided
here: collision_check measures it.

Block frame (block_classes), metres; the mesh is expected centred on its bounding box.
"""
from __future__ import annotations

import numpy as np

from ur5_block_sorter.block_classes import SIDE_GAP_M, BlockClass
from ur5_block_sorter.sim import shell_mesh
from ur5_block_sorter.sim.block_structure import StructureSpec, StudSpec
from ur5_block_sorter.sim.collision_check import RaySet, RayWorld, cast

PROFILE_STEP_M: float = 0.00025
#: Rays along the top run this far inside the side faces: clear of the studs (13.3 mm from
#: their axes, 14.9 mm to the side) and of an edge's rounding.
PROFILE_INSET_M: float = 0.0006


def _rays(client: int, origins: np.ndarray, direction, length: float) -> np.ndarray:
    origins = np.atleast_2d(np.asarray(origins, float))
    d = np.tile(np.asarray(direction, float), (len(origins), 1))
    return cast(client, RaySet("fit", origins, d, length, None, np.ones(len(origins), bool)))


def _units(cls: BlockClass, length: float, width: float) -> tuple[list[float], list[float], float]:
    """Unit centres along x and y, and the pitch, from the measured outside."""
    pitch = (length + SIDE_GAP_M) / cls.ny
    pitch_y = (width + SIDE_GAP_M) / cls.nx
    return ([(i - (cls.ny - 1) / 2) * pitch for i in range(cls.ny)],
            [(j - (cls.nx - 1) / 2) * pitch_y for j in range(cls.nx)], pitch)


def _profile(client: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
    """(k, 2) top of the body along x (the lower of two lines near the sides); None on a miss."""
    xs = np.arange(lo[0] + 0.0001, hi[0] - 0.0001 + 1e-9, PROFILE_STEP_M)
    z_start, span = hi[2] + 0.01, hi[2] - lo[2] + 0.02
    tops = []
    for y in (lo[1] + PROFILE_INSET_M, hi[1] - PROFILE_INSET_M):
        d = _rays(client, np.column_stack([xs, np.full(len(xs), y), np.full(len(xs), z_start)]), [0, 0, -1], span)
        if not np.isfinite(d).all():
            return None
        tops.append(z_start - d)
    z = np.minimum(*tops)
    xs[0], xs[-1] = lo[0], hi[0]
    return np.column_stack([xs, z])


def _studs(tris: np.ndarray, client: int, centres: list[tuple[float, float]], top_z: float,
           hollow: bool) -> list[StudSpec] | None:
    """Each stud from the mesh's vertices above the body's top, nearest to its expected centre."""
    pts = np.unique(np.round(tris.reshape(-1, 3), 8), axis=0)
    above = pts[pts[:, 2] > top_z + 0.0002]
    if not len(above):
        return None
    c = np.asarray(centres)
    owner = np.argmin(np.linalg.norm(above[:, None, :2] - c[None], axis=2), axis=1)
    studs = []
    for k in range(len(c)):
        own = above[owner == k]
        if len(own) < 8:
            return None
        xy = (own[:, :2].min(0) + own[:, :2].max(0)) / 2
        r = np.linalg.norm(own[:, :2] - xy, axis=1)
        radius = float(r.max())
        rim = own[r > 0.97 * radius]
        base = np.column_stack([rim[:, :2], np.full(len(rim), top_z - shell_mesh.STUD_SINK_M)])
        bore = radius
        if hollow:       # a ray out from the axis, 2 mm above the plate, meets the bore's wall
            o = np.array([[xy[0], xy[1], top_z + 0.002]])
            hits = [_rays(client, o, [np.cos(a), np.sin(a), 0.0], 2 * radius)[0] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
            finite = [h for h in hits if np.isfinite(h)]
            bore = float(np.median(finite)) if finite else radius
        studs.append(StudSpec(float(xy[0]), float(xy[1]), radius, np.vstack([own, base]), bore))
    return studs


def fit_structure(cls: BlockClass, tris: np.ndarray) -> StructureSpec | None:
    """The block structure measured on triangles (m, 3, 3) in the block frame (centred on their
    bounding box); None when the mesh is not of the course's structure."""
    pts = tris.reshape(-1, 3)
    lo, hi = pts.min(0), pts.max(0)
    length, width = float(hi[0] - lo[0]), float(hi[1] - lo[1])
    bottom = float(lo[2])
    ux, uy, pitch = _units(cls, length, width)
    with RayWorld() as rw:
        rw.mesh_body(tris)
        profile = _profile(rw.client, lo, hi)
        if profile is None:
            return None
        top_z = float(profile[:, 1].max())
        # Open cells: a ray up from each unit's centre goes far before it meets the shell.
        depth = np.array([_rays(rw.client, [[x, y, bottom - 0.01]], [0, 0, 1], 0.2)[0] - 0.01
                          for x in ux for y in uy])
        if np.all(depth > 0.005):
            hollow = True
        elif np.all(depth < 0.001):
            hollow = False
        else:
            return None
        wall = plate = 0.0012
        if hollow:
            z = bottom + 0.004
            walls = []
            for x in ux:            # from the outer units towards their side walls
                for y, direction, face in ((uy[0], [0, -1, 0], uy[0] - lo[1]), (uy[-1], [0, 1, 0], hi[1] - uy[-1])):
                    d = _rays(rw.client, [[x, y, z]], direction, 0.2)[0]
                    if np.isfinite(d):
                        walls.append(face - d)
            for x, direction, face in ((ux[0], [-1, 0, 0], ux[0] - lo[0]), (ux[-1], [1, 0, 0], hi[0] - ux[-1])):
                d = _rays(rw.client, [[x, uy[0], z]], direction, 0.2)[0]
                if np.isfinite(d):
                    walls.append(face - d)
            ceilings = _plate_depths(rw.client, lo, hi, bottom, top_z, profile, ux, uy,
                                     _stud_centres(cls, ux, uy, profile, top_z))
            if not walls or not ceilings:
                return None
            wall, plate = float(np.median(walls)), float(np.median(ceilings))
            if not (0.0003 < wall < 0.006 and 0.0003 < plate < 0.008):
                return None
        studs = _studs(tris, rw.client, _stud_centres(cls, ux, uy, profile, top_z), top_z, hollow)
    if studs is None:
        return None
    stud_height = float(np.median([st.outer_points[:, 2].max() for st in studs])) - top_z
    return StructureSpec(length, width, bottom, profile, ux, uy, studs, stud_height, hollow, wall, plate)


def _plate_depths(client: int, lo, hi, bottom: float, top_z: float, profile: np.ndarray,
                  ux: list[float], uy: list[float], studs: list[tuple[float, float]]) -> list[float]:
    """The plate's thickness under the flat top: rays up from below on a 2 mm grid, where the
    top is flat, clear of the studs (14.5 mm from their axes) and of the walls (3 mm)."""
    xs = np.arange(lo[0] + 0.003, hi[0] - 0.003, 0.002)
    ys = np.arange(lo[1] + 0.003, hi[1] - 0.003, 0.002)
    gx, gy = (a.ravel() for a in np.meshgrid(xs, ys, indexing="ij"))
    near = lambda v, centres: np.min(np.abs(v[:, None] - np.array(centres)[None]), axis=1)  # noqa: E731
    walls_x = [(a + b) / 2 for a, b in zip(ux, ux[1:])] or [1e3]
    walls_y = [(a + b) / 2 for a, b in zip(uy, uy[1:])] or [1e3]
    flat = np.ones(len(gx), bool)
    for dx in (-0.001, 0.0, 0.001):
        flat &= np.abs(np.interp(gx + dx, profile[:, 0], profile[:, 1]) - top_z) < 1e-4
    clear = flat & (near(gx, walls_x) > 0.003) & (near(gy, walls_y) > 0.003)
    for sx, sy in studs:
        clear &= np.hypot(gx - sx, gy - sy) > 0.0145
    if not clear.any():
        return []
    o = np.column_stack([gx[clear], gy[clear], np.full(int(clear.sum()), bottom - 0.01)])
    d = _rays(client, o, [0, 0, 1], 0.2)
    return [float(top_z - (bottom - 0.01 + v)) for v in d if np.isfinite(v)]


def _stud_centres(cls: BlockClass, ux: list[float], uy: list[float], profile: np.ndarray,
                  top_z: float) -> list[tuple[float, float]]:
    """The expected stud centres: the units on the flat part of the top (TWINFILLET: the
    middle), as block_shapes has them; the measured ones come from the mesh's vertices."""
    if cls.top == "TWINFILLET":
        xs = [0.0]
    else:
        flat_x = profile[np.abs(profile[:, 1] - top_z) < 1e-4, 0]
        xs = [x for x in ux if flat_x.size and flat_x.min() - 1e-3 <= x <= flat_x.max() + 1e-3]
    return [(x, y) for x in xs for y in uy]
