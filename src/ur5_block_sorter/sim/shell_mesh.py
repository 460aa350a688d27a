"""The hollow shell of a block, as the course's blocks are made, and its mass properties.

SPEC's blocks are shells: four outer walls from the bottom to the body's top, a cross wall
between neighbouring units (one cell per unit, open at the bottom), a top plate under the
body's top, and each stud a tube with a wall and a cap, open from below into its cell. This
module builds that solid with exact booleans (manifold3d) from block_shapes' description
(ShapeParams: sizes, the top's profile, the wall thicknesses), so the default models' visual
mesh, the exported STL files and the course-like test meshes come from one construction.

Block frame (block_classes): origin at the centre of the nominal body, x along the long side,
z up; metres. The booleans run in millimetres (manifold's tolerances are relative, but round
numbers read better in its errors).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import HalfspaceIntersection

from ur5_block_sorter.block_classes import BlockClass
from ur5_block_sorter.block_shapes import NOMINAL, ShapeParams, body_halfspaces, stud_centres_m
from ur5_block_sorter.sim.block_structure import cell_spans

#: Segments of a stud's circle (Blender's default cylinder has 32; CAD exports 32-64).
STUD_SEGMENTS: int = 48
#: A stud starts this far inside the plate, so that the union has no seam (metres).
STUD_SINK_M: float = 0.0005
ABS_DENSITY_KG_M3: float = 1050.0      # the blocks' plastic


def _manifold():
    import manifold3d          # imported here: only model generation needs it
    return manifold3d


def body_bottom_shift_m(cls: BlockClass, params: ShapeParams) -> float:
    """z shift from a model set's body-centred frame to the block frame (the bottom stays at
    -H_nominal / 2 whatever the set's height)."""
    return (params.size_m(cls)[2] - cls.height_m) / 2


def _halfspace_hull(normals: np.ndarray, offsets: np.ndarray, inside: np.ndarray):
    """The manifold of {p: normals @ p <= offsets} (mm), given a point strictly inside."""
    hs = HalfspaceIntersection(np.column_stack([normals, -offsets]), inside)
    return _manifold().Manifold.hull_points(hs.intersections)


def unit_centres_m(cls: BlockClass, params: ShapeParams) -> tuple[list[float], list[float]]:
    """Block-frame x of every unit's centre along the long side, y across it (metres)."""
    p = params.pitch_m
    return ([(i - (cls.ny - 1) / 2) * p for i in range(cls.ny)],
            [(j - (cls.nx - 1) / 2) * p for j in range(cls.nx)])


def cell_bounds_m(cls: BlockClass, params: ShapeParams) -> list[tuple[float, float, float, float]]:
    """(x0, x1, y0, y1) of every cell's inside (metres, body-centred): the outer walls and the
    cross walls (centred between neighbouring units) cut the footprint into one cell per unit."""
    length, width, _ = params.size_m(cls)
    xs, ys = unit_centres_m(cls, params)
    return [(x0, x1, y0, y1) for x0, x1 in cell_spans(xs, length / 2, params.wall_m)
            for y0, y1 in cell_spans(ys, width / 2, params.wall_m)]


def shell_manifold(cls: BlockClass, params: ShapeParams = NOMINAL, segments: int = STUD_SEGMENTS):
    """The block's solid in millimetres, body-centred frame of `params` (see shell_triangles)."""
    mf = _manifold()
    _, _, height = params.size_m(cls)
    hh = height / 2
    normals, offsets = body_halfspaces(cls, params)
    body = _halfspace_hull(normals, 1e3 * offsets, np.zeros(3))
    top_z = 1e3 * hh
    r, c = 1e3 * params.stud_radius_m, 1e3 * params.stud_chamfer_m
    z0, z1 = top_z - 1e3 * STUD_SINK_M, top_z + 1e3 * params.stud_height_m
    studs = []
    for x, y in stud_centres_m(cls, params):
        stud = mf.Manifold.cylinder(z1 - c - z0, r, r, segments).translate((0, 0, z0))
        if c > 0:
            stud = stud + mf.Manifold.cylinder(c, r, r - c, segments).translate((0, 0, z1 - c))
        studs.append(stud.translate((1e3 * x, 1e3 * y, 0)))
    solid = mf.Manifold.batch_boolean([body] + studs, mf.OpType.Add)
    if not params.hollow:
        return solid
    # Cells: under the top faces offset inwards by the plate, inside the walls, open below.
    top = normals[:, 2] > 0.05
    cells = []
    for x0, x1, y0, y1 in cell_bounds_m(cls, params):
        n = np.vstack([normals[top], [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, -1]]])
        d = np.concatenate([1e3 * (offsets[top] - params.plate_m),
                            1e3 * np.array([x1, -x0, y1, -y0, hh + 0.001])])
        inside = np.array([1e3 * (x0 + x1) / 2, 1e3 * (y0 + y1) / 2, 1e3 * (-hh + 0.002)])
        cells.append(_halfspace_hull(n, d, inside))
    # Each stud's bore, from its cell up to under the cap; under the chamfer it narrows the
    # same way, one wall thickness (normal to the chamfer) inside it.
    bores = [_bore(params, segments).translate((1e3 * x, 1e3 * y, top_z)) for x, y in stud_centres_m(cls, params)]
    return solid - mf.Manifold.batch_boolean(cells + bores, mf.OpType.Add)


def _bore(params: ShapeParams, segments: int):
    """A stud's bore (mm) on its axis, z from the body's top: from under the plate up to the
    cap, narrowing under a 45-degree chamfer to keep the wall's thickness."""
    mf = _manifold()
    r, c = 1e3 * params.stud_radius_m, 1e3 * params.stud_chamfer_m
    wall, cap = 1e3 * params.stud_wall_m, 1e3 * params.stud_cap_m
    h = 1e3 * params.stud_height_m
    ri, z0, z_top = r - wall, -1e3 * params.plate_m - 0.5, h - cap
    z_cone = min(z_top, h - c - wall * (2 ** 0.5 - 1)) if c > 0 else z_top
    bore = mf.Manifold.cylinder(z_cone - z0, ri, ri, segments).translate((0, 0, z0))
    if z_top - z_cone > 1e-6:
        bore = bore + mf.Manifold.cylinder(z_top - z_cone, ri, ri - (z_top - z_cone), segments).translate((0, 0, z_cone))
    return bore


def shell_triangles(cls: BlockClass, params: ShapeParams = NOMINAL, segments: int = STUD_SEGMENTS) -> np.ndarray:
    """(m, 3, 3) outward triangles of the block's solid (hollow unless params.hollow is False)
    in the block frame, metres: the bottom at -H_nominal / 2."""
    mesh = shell_manifold(cls, params, segments).to_mesh64()
    verts = np.asarray(mesh.vert_properties, float)[:, :3] / 1e3
    verts[:, 2] += body_bottom_shift_m(cls, params)
    return verts[np.asarray(mesh.tri_verts, int)]


@dataclass(frozen=True)
class MassProperties:
    """Of a solid of uniform density: mass (kg), centre of mass (block frame, m) and the inertia
    tensor about the centre of mass (kg m^2)."""

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray
    volume_m3: float


def mass_properties(triangles: np.ndarray, density_kg_m3: float = ABS_DENSITY_KG_M3) -> MassProperties:
    """Mass, centre and inertia of the closed, outward-wound triangle mesh (m, 3, 3), from the
    signed tetrahedra each triangle makes with the origin (divergence theorem)."""
    a, b, c = (np.asarray(triangles, float)[:, k] for k in range(3))
    vol6 = np.einsum("ij,ij->i", a, np.cross(b, c))
    volume = float(vol6.sum() / 6.0)
    if volume <= 0:
        raise ValueError("the mesh encloses no volume (open or inward-wound)")
    com = (vol6[:, None] * (a + b + c)).sum(axis=0) / (24.0 * volume)
    # Second moments of each tetrahedron (origin, a, b, c): integral of x_i x_j dV.
    s = a + b + c
    second = (vol6[:, None, None] / 120.0) * (np.einsum("ni,nj->nij", a, a) + np.einsum("ni,nj->nij", b, b)
                                               + np.einsum("ni,nj->nij", c, c) + np.einsum("ni,nj->nij", s, s))
    m_ij = density_kg_m3 * second.sum(axis=0)
    mass = density_kg_m3 * volume
    m_ij -= mass * np.outer(com, com)          # about the centre of mass
    inertia = np.trace(m_ij) * np.eye(3) - m_ij
    return MassProperties(mass, com, inertia, volume)


def class_mass_properties(cls: BlockClass) -> MassProperties:
    """The mass properties of the class's real block: the nominal ABS shell. Every model of the
    class (the project's, a user's mesh, hollow or solid) weighs this: the mass is the block's,
    not its model's."""
    return mass_properties(shell_triangles(cls, NOMINAL))


def perturbed_params(rng: np.random.Generator) -> ShapeParams:
    """Dimensions of a course-like mesh set another CAD export might have: walls, plate and
    sizes a little off SPEC's (within tenths of a millimetre)."""
    return ShapeParams(pitch_m=NOMINAL.pitch_m + float(rng.uniform(-0.0002, 0.0002)),
                       side_gap_m=NOMINAL.side_gap_m + float(rng.uniform(-0.0002, 0.0002)),
                       height_pitch_m=NOMINAL.height_pitch_m + float(rng.uniform(-0.0002, 0.0002)),
                       stud_radius_m=NOMINAL.stud_radius_m + float(rng.uniform(-0.0002, 0.0002)),
                       stud_height_m=NOMINAL.stud_height_m + float(rng.uniform(-0.0003, 0.0003)),
                       stud_chamfer_m=NOMINAL.stud_chamfer_m + float(rng.uniform(-0.0003, 0.0003)),
                       wall_m=float(rng.uniform(0.0010, 0.0014)),
                       plate_m=float(rng.uniform(0.0010, 0.0014)),
                       stud_wall_m=float(rng.uniform(0.0010, 0.0014)),
                       stud_cap_m=float(rng.uniform(0.0010, 0.0014)))



#: Segments of a stud's circle in the course-like test meshes (CAD exports: 32-64).
COURSE_LIKE_SEGMENTS: int = 64


def course_like_triangles(cls: BlockClass, rng: np.random.Generator) -> np.ndarray:
    """(m, 3, 3) triangles of a hollow block like the course's files, in the block frame: the
    shell with dimensions a little off SPEC's (perturbed_params) and finely faceted studs."""
    return shell_triangles(cls, perturbed_params(rng), COURSE_LIKE_SEGMENTS)
