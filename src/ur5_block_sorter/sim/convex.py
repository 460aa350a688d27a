"""Convex pieces of collision shapes: Bullet's margin, and the OBJ files that hold them.

Bullet wraps a convex-hull collision shape in a margin (about 1 mm in PyBullet) that stands
outside the hull, so a block whose collision is its exact hull rests 1 mm above the table. Its
collision hulls are therefore inset by COLLISION_MARGIN_M: hull + margin = the real shape.
(changeDynamics(collisionMargin=0) does not reach the children of a compound shape.)
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection

COLLISION_MARGIN_M: float = 0.001


def inset_hull(points: np.ndarray, margin_m: float = COLLISION_MARGIN_M) -> np.ndarray:
    """Vertices of the convex hull of `points` (k, 3) moved inwards by margin_m on every face;
    the hull itself when it is too thin to inset (under 3 x margin_m across somewhere)."""
    pts = np.asarray(points, float)
    hull = ConvexHull(pts)
    centre = pts[hull.vertices].mean(axis=0)
    eq = hull.equations.copy()
    eq[:, 3] += margin_m
    if np.any(eq[:, :3] @ centre + eq[:, 3] > -margin_m / 2):
        return pts[hull.vertices]
    return HalfspaceIntersection(eq, centre).intersections


def outward_triangles(hull: ConvexHull) -> np.ndarray:
    """(m, 3) vertex indices of a hull's triangles, each wound counter-clockwise seen from outside
    (qhull's simplices come in either winding)."""
    tris = hull.simplices.copy()
    a, b, c = (hull.points[tris[:, k]] for k in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), hull.equations[:, :3]) < 0
    tris[inward] = tris[inward][:, [0, 2, 1]]
    return tris


def read_obj_parts(text: str) -> list[np.ndarray]:
    """The vertex sets of the objects ('o' lines) of an OBJ file, in order."""
    parts: list[list[list[float]]] = [[]]
    for line in text.splitlines():
        if line.startswith("o ") and parts[-1]:
            parts.append([])
        elif line.startswith("v "):
            parts[-1].append([float(v) for v in line.split()[1:4]])
    return [np.array(p) for p in parts if len(p) >= 4]


def hulls_obj_text(parts: list[np.ndarray], name: str = "hull") -> str:
    """An OBJ file of one object per convex part (outward triangles of each part's hull)."""
    lines, base = [], 1
    for k, pts in enumerate(parts):
        hull = ConvexHull(pts)
        lines.append(f"o {name}_{k}")
        lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in hull.points]
        lines += ["f " + " ".join(str(base + v) for v in tri) for tri in outward_triangles(hull)]
        base += len(hull.points)
    return "\n".join(lines) + "\n"
