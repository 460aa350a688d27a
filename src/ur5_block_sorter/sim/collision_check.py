"""How true a block's collision is to its mesh, measured with rays.

Rays are cast at the mesh (an exact triangle mesh in PyBullet) and at the collision shape the
physics uses: each convex part as Bullet collides with it, a box primitive as the box (its
margin lies inside) and a hull grown by Bullet's margin (its faces moved out by it; Bullet
rounds the edges instead, which differs by under 0.1 mm at the studs' facets). The parts are
cast analytically: PyBullet's own ray test against a hull with a margin is off by up to
0.8 mm at grazing rays, more than what is measured here. Rays go from every side, from above, from below
and, in a hollow block, from inside each cell towards its walls. Where both are hit, the
distances along the ray must agree; a ray that hits one and misses the other disagrees by the
ray's whole length. Rays at an edge of the mesh (a neighbour on the grid, 0.5 mm away, reads
more than EDGE_JUMP_M further or nearer) are left out: there a 0.5 mm shift of the ray changes
everything, and the faces beside the edge are measured by the rays that meet them face on.
From below the studs' discs are left out: the collision's studs are solid from outside. Over a
shallow cell (Z1) the collision leaves the foot of each stud open (the band between the plate
and the height a lower stud reaches, 1 mm), so that a lower stud enters the bore as it does the
shell's: side rays through that band are left out too (BlockBox.open_bands).

Block frame (block_classes), metres; PyBullet in a DIRECT client of its own.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRID_STEP_M: float = 0.0005
EDGE_JUMP_M: float = 0.001
MISS: float = np.inf


@dataclass
class RaySet:
    """Rays on a 2-D grid (rows x cols), all in one direction, or a free list (grid None)."""

    name: str
    origins: np.ndarray        # (n, 3)
    direction: np.ndarray      # (n, 3) unit
    length_m: float
    grid: tuple[int, int] | None
    keep: np.ndarray           # (n,) bool: rays that measure something


@dataclass(frozen=True)
class Deviation:
    """The worst disagreement of one ray set: distance (m), where (block frame) and the set."""

    worst_m: float
    where_m: tuple[float, float, float]
    ray_set: str
    n_rays: int

    def describe(self) -> str:
        x, y, z = (1e3 * v for v in self.where_m)
        return (f"{1e3 * self.worst_m:.2f} mm {self.ray_set} at ({x:.1f}, {y:.1f}, {z:.1f}) mm (block frame)")


@dataclass(frozen=True)
class BlockBox:
    """What the rays need of a block: outer size, bottom and top z, the cells' inside
    (x0, x1, y0, y1, ceiling z) and the studs' discs (x, y, radius); metres, block frame."""

    length_m: float
    width_m: float
    bottom_z_m: float
    top_z_m: float
    cells: list[tuple[float, float, float, float, float]]
    stud_discs: list[tuple[float, float, float]]
    open_bands: list[tuple[float, float, float, float, float]] = ()   # (x, y, radius, z0, z1)


def _grid(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ga, gb = np.meshgrid(a, b, indexing="ij")
    return ga.ravel(), gb.ravel()


def ray_sets(box: BlockBox, step_m: float = GRID_STEP_M) -> list[RaySet]:
    """The rays that measure a block (see the module's docstring)."""
    hl, hw, pad = box.length_m / 2, box.width_m / 2, 0.02
    xs = np.arange(-hl - 0.001, hl + 0.001 + 1e-9, step_m)
    ys = np.arange(-hw - 0.001, hw + 0.001 + 1e-9, step_m)
    zs = np.arange(box.bottom_z_m + 0.0003, box.top_z_m + 0.001, step_m)
    sets = []
    def outside_bands(across: np.ndarray, z: np.ndarray, axis: int) -> np.ndarray:
        keep = np.ones(len(z), bool)
        for bx, by, r, z0, z1 in box.open_bands:
            keep &= ~((np.abs(across - (bx, by)[axis]) < r + 0.0003) & (z > z0 - 0.0003) & (z < z1 + 0.0003))
        return keep

    for sign in (1, -1):
        x, z = _grid(xs, zs)
        o = np.column_stack([x, np.full(len(x), sign * (hw + pad)), z])
        sets.append(RaySet(f"from {'+' if sign > 0 else '-'}y", o, np.tile([0, -sign, 0], (len(x), 1)),
                           2 * (hw + pad), (len(xs), len(zs)), outside_bands(x, z, 0)))
        y, z = _grid(ys, zs)
        o = np.column_stack([np.full(len(y), sign * (hl + pad)), y, z])
        sets.append(RaySet(f"from {'+' if sign > 0 else '-'}x", o, np.tile([-sign, 0, 0], (len(y), 1)),
                           2 * (hl + pad), (len(ys), len(zs)), outside_bands(y, z, 1)))
    x, y = _grid(xs, ys)
    span = box.top_z_m - box.bottom_z_m + 2 * pad
    sets.append(RaySet("from above", np.column_stack([x, y, np.full(len(x), box.top_z_m + pad)]),
                       np.tile([0, 0, -1], (len(x), 1)), span, (len(xs), len(ys)), np.ones(len(x), bool)))
    below = np.ones(len(x), bool)
    for sx, sy, r in box.stud_discs:
        below &= np.hypot(x - sx, y - sy) > r + 0.0003
    sets.append(RaySet("from below", np.column_stack([x, y, np.full(len(x), box.bottom_z_m - pad)]),
                       np.tile([0, 0, 1], (len(x), 1)), span, (len(xs), len(ys)), below))
    cell_o, cell_d = [], []
    angles = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    for x0, x1, y0, y1, ceiling in box.cells:
        for z in np.arange(box.bottom_z_m + 0.001, ceiling - 0.001, 0.001):
            for a in angles:
                cell_o.append([(x0 + x1) / 2, (y0 + y1) / 2, z])
                cell_d.append([np.cos(a), np.sin(a), 0.0])
    if cell_o:
        sets.append(RaySet("from inside a cell", np.array(cell_o), np.array(cell_d), 2 * box.length_m, None,
                           np.ones(len(cell_o), bool)))
    return sets


def cast(client: int, rays: RaySet, chunk: int = 16000) -> np.ndarray:
    """Distance (m) along each ray to the first hit in the client's world; MISS where none."""
    import pybullet as pb

    out = np.full(len(rays.origins), MISS)
    ends = rays.origins + rays.direction * rays.length_m
    for i in range(0, len(ends), chunk):
        hits = pb.rayTestBatch(rays.origins[i:i + chunk].tolist(), ends[i:i + chunk].tolist(),
                               numThreads=0, physicsClientId=client)
        frac = np.array([h[2] if h[0] >= 0 else np.nan for h in hits])
        out[i:i + chunk] = np.where(np.isfinite(frac), frac * rays.length_m, MISS)
    return out


def _edge_free(dist: np.ndarray, grid: tuple[int, int] | None) -> np.ndarray:
    """Rays whose grid neighbours read within EDGE_JUMP_M of them (misses alike)."""
    if grid is None:
        return np.ones(len(dist), bool)
    d = np.where(np.isfinite(dist), dist, 1e3).reshape(grid)
    ok = np.ones(grid, bool)
    for axis in (0, 1):
        jump = np.abs(np.diff(d, axis=axis)) > EDGE_JUMP_M
        lo = [slice(None)] * 2
        hi = [slice(None)] * 2
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        ok[tuple(lo)] &= ~jump
        ok[tuple(hi)] &= ~jump
    return ok.ravel()


def compare(rays: RaySet, mesh_m: np.ndarray, collision_m: np.ndarray) -> Deviation:
    """The worst disagreement of one ray set."""
    valid = rays.keep & _edge_free(mesh_m, rays.grid)
    both_miss = ~np.isfinite(mesh_m) & ~np.isfinite(collision_m)
    both_hit = np.isfinite(mesh_m) & np.isfinite(collision_m)
    dev = np.full(len(mesh_m), rays.length_m)
    dev[both_hit] = np.abs(mesh_m[both_hit] - collision_m[both_hit])
    dev = np.where(both_miss | ~valid, 0.0, dev)
    k = int(np.argmax(dev))
    hit = mesh_m[k] if np.isfinite(mesh_m[k]) else collision_m[k]
    where = rays.origins[k] + rays.direction[k] * (hit if np.isfinite(hit) else 0.0)
    return Deviation(float(dev[k]), tuple(float(v) for v in where), rays.name, int(valid.sum()))


class RayWorld:
    """A DIRECT PyBullet client to cast rays at one body at a time."""

    def __init__(self) -> None:
        import pybullet as pb

        self._pb = pb
        self.client = pb.connect(pb.DIRECT)

    def mesh_body(self, triangles: np.ndarray) -> int:
        """A static exact triangle mesh (no margin) of (m, 3, 3) triangles."""
        pb = self._pb
        verts = np.asarray(triangles, float).reshape(-1, 3)
        shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=verts.tolist(),
                                        indices=list(range(len(verts))), flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
                                        physicsClientId=self.client)
        return pb.createMultiBody(0, shape, physicsClientId=self.client)

    def remove(self, body: int) -> None:
        self._pb.removeBody(body, physicsClientId=self.client)

    def close(self) -> None:
        self._pb.disconnect(self.client)

    def __enter__(self) -> "RayWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class Polytope:
    """A convex part as half-spaces: inside where normals @ p <= offsets (block frame, m)."""

    normals: np.ndarray     # (f, 3) unit
    offsets: np.ndarray     # (f,)


def box_polytope(centre, size, rotation: np.ndarray) -> Polytope:
    """A box of full size (3,) at centre, its axes the columns of rotation (3, 3)."""
    axes = np.asarray(rotation, float).T
    normals = np.vstack([axes, -axes])
    half = np.asarray(size, float) / 2
    c = normals @ np.asarray(centre, float)
    return Polytope(normals, c + np.concatenate([half, half]))


def hull_polytope(points: np.ndarray, grow_m: float = 0.0) -> Polytope:
    """The convex hull of points, its faces moved out by grow_m (Bullet's margin)."""
    from scipy.spatial import ConvexHull

    eq = ConvexHull(np.asarray(points, float)).equations
    return Polytope(eq[:, :3], -eq[:, 3] + grow_m)


def polytope_distances(origins: np.ndarray, directions: np.ndarray, part: Polytope,
                       chunk: int = 20000) -> np.ndarray:
    """Distance along each ray to where it enters the part (0 if it starts inside); MISS if never."""
    out = np.full(len(origins), MISS)
    for i in range(0, len(origins), chunk):
        o, d = origins[i:i + chunk], directions[i:i + chunk]
        num = part.offsets[None, :] - o @ part.normals.T          # (n, f): >= 0 on the inside
        den = d @ part.normals.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        enter = np.where(den < -1e-12, t, -np.inf).max(axis=1)
        leave = np.where(den > 1e-12, t, np.inf).min(axis=1)
        parallel_out = ((np.abs(den) <= 1e-12) & (num < 0)).any(axis=1)
        hit = (enter <= leave) & (leave >= 0) & ~parallel_out
        out[i:i + chunk] = np.where(hit, np.maximum(enter, 0.0), MISS)
    return out


def parts_distances(rays: RaySet, parts: list[Polytope]) -> np.ndarray:
    """Distance along each ray to the nearest of the parts (MISS where none is met)."""
    d = np.full(len(rays.origins), MISS)
    for part in parts:
        d = np.minimum(d, polytope_distances(rays.origins, rays.direction, part))
    return np.where(d <= rays.length_m, d, MISS)


def measure(triangles: np.ndarray, parts: list[Polytope], box: BlockBox) -> list[Deviation]:
    """Each ray set's worst disagreement between the mesh (block frame) and the collision parts."""
    sets = ray_sets(box)
    with RayWorld() as rw:
        body = rw.mesh_body(triangles)
        mesh_d = [cast(rw.client, s) for s in sets]
        rw.remove(body)
    return [compare(s, m, parts_distances(s, parts)) for s, m in zip(sets, mesh_d)]
