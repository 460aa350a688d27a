"""The report's vertex method (section 1.2): the visible corner and sides of a block from its slice.

The slice just above the table cuts the side faces the camera sees, so a block's slice cluster
is an "L" (two visible sides meeting at the corner nearest the camera, the middle vertex) or a
single segment (a side square to the line of sight). The report takes the rightmost point as a
first vertex, splits the cluster into quadrants around it to find the middle vertex, and the
quadrants around the middle vertex give the two sides; A and B are the far ends of the sides,
the centre is the midpoint of AB (the diagonal of the footprint), the yaw is the angle of the
longest side with world x, and the "accuracy" how close the angle AMB is to 90 degrees.

The report leaves the quadrant rule vague; this module makes it a robust equivalent, in world xy:
1. R = the rightmost point of the cluster in the image (camera x = world -y: the smallest y).
2. E = the cluster point farthest from R: the other end of the L (or of the segment).
3. M = the point farthest from the chord RE. If it is closer than `line_tol_m` to the chord, only
   one side is seen (the segment RE). Otherwise M is the middle vertex, and the bisector of the
   angle RME splits the points into the two sides (the quadrants around M).
4. Each side is a total-least-squares line through its points (one trimming pass); M is refined
   as the lines' intersection and A, B are the farthest projections of each side's points.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import frames


@dataclass(frozen=True)
class VertexEstimate:
    """The visible geometry of one cluster, world xy, metres / radians.

    middle: the middle vertex M (two sides) or the segment's end nearest the camera (one side);
    ends: the far ends of the visible sides (A, B), or the two ends of the one side;
    side_lengths_m: |MA|, |MB| (two sides) or the one side's length;
    centre_xy / yaw_rad: the report's centre (midpoint of AB) and yaw (longest side, in
    [-pi/2, pi/2)); None for a single side (the class's size is needed, see `one_side_pose`);
    accuracy: 1 - |angle AMB - 90 deg| / 90 deg (1.0 for a single side, which has no angle)."""

    n_sides: int
    middle: np.ndarray
    ends: tuple[np.ndarray, np.ndarray]
    side_lengths_m: tuple[float, ...]
    centre_xy: np.ndarray | None
    yaw_rad: float | None
    accuracy: float
    rightmost: np.ndarray

    @property
    def vertex_x_m(self) -> float:
        """World x of the vertex nearest the camera (the report's "closest to the ZED" key)."""
        return float(min(self.middle[0], self.ends[0][0], self.ends[1][0]))

    @property
    def reference_xy(self) -> np.ndarray:
        """A point inside (or on) the block: the centre, or the mid-point of the single side."""
        if self.centre_xy is not None:
            return self.centre_xy
        return (self.ends[0] + self.ends[1]) / 2


def wrap_half_pi(angle_rad: float) -> float:
    """Angle modulo pi, in [-pi/2, pi/2) (a side's direction has no sign)."""
    return (angle_rad + math.pi / 2) % math.pi - math.pi / 2


def _fit_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(point on line, unit direction) of the total-least-squares line, one 2.5-sigma trim."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    direction = vt[0]
    normal = np.array([-direction[1], direction[0]])
    dist = np.abs((points - centre) @ normal)
    if len(points) >= 8:
        keep = dist <= max(2.5 * np.sqrt(np.mean(dist ** 2)), 1e-4)
        if keep.sum() >= 3:
            centre = points[keep].mean(axis=0)
            _, _, vt = np.linalg.svd(points[keep] - centre, full_matrices=False)
            direction = vt[0]
    return centre, direction


def _intersect(p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray) -> np.ndarray | None:
    mat = np.column_stack([d1, -d2])
    if abs(np.linalg.det(mat)) < 1e-6:
        return None
    s, _ = np.linalg.solve(mat, p2 - p1)
    return p1 + s * d1


def _far_end(points: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The point of the line (origin, direction) at the points' farthest projection from origin."""
    proj = (points - origin) @ direction
    s = proj[np.argmax(np.abs(proj))]
    return origin + s * direction


def estimate_vertices(points_xy: np.ndarray, line_tol_m: float = 0.006) -> VertexEstimate:
    """The report's vertex analysis of one slice cluster (N, 2 or 3; world metres, x y used)."""
    pts = np.asarray(points_xy, dtype=float)[:, :2]
    if len(pts) < 3:
        raise ValueError(f"a cluster needs at least 3 points, got {len(pts)}")
    r = pts[np.argmin(pts[:, 1])]
    e = pts[np.argmax(np.linalg.norm(pts - r, axis=1))]
    chord = e - r
    chord_len = float(np.linalg.norm(chord))
    if chord_len < 1e-6:
        raise ValueError("degenerate cluster: all points coincide")
    normal = np.array([-chord[1], chord[0]]) / chord_len
    dist = np.abs((pts - r) @ normal)
    m_index = int(np.argmax(dist))

    if dist[m_index] < line_tol_m:
        return _one_side(pts, r)

    m = pts[m_index]
    u_r = (r - m) / max(np.linalg.norm(r - m), 1e-9)
    u_e = (e - m) / max(np.linalg.norm(e - m), 1e-9)
    rel = pts - m
    side_r = (rel @ u_r) >= (rel @ u_e)
    pts_r, pts_e = pts[side_r], pts[~side_r]
    if len(pts_r) < 3 or len(pts_e) < 3:
        return _one_side(pts, r)
    c_r, d_r = _fit_line(pts_r)
    c_e, d_e = _fit_line(pts_e)
    corner = _intersect(c_r, d_r, c_e, d_e)
    if corner is None or np.linalg.norm(corner - m) > 0.02:
        corner = m
    a = _far_end(pts_r, corner, d_r)
    b = _far_end(pts_e, corner, d_e)
    len_a, len_b = float(np.linalg.norm(a - corner)), float(np.linalg.norm(b - corner))
    va, vb = a - corner, b - corner
    cos_angle = float(np.dot(va, vb) / max(len_a * len_b, 1e-12))
    angle_deg = math.degrees(math.acos(max(-1.0, min(1.0, cos_angle))))
    accuracy = max(0.0, 1.0 - abs(angle_deg - 90.0) / 90.0)
    longest = va if len_a >= len_b else vb
    yaw = wrap_half_pi(math.atan2(longest[1], longest[0]))
    return VertexEstimate(2, corner, (a, b), (len_a, len_b), (a + b) / 2, yaw, accuracy, r)


def _one_side(pts: np.ndarray, r: np.ndarray) -> VertexEstimate:
    centre, direction = _fit_line(pts)
    proj = (pts - centre) @ direction
    p0, p1 = centre + proj.min() * direction, centre + proj.max() * direction
    cam = frames.WORLD_P_CAMERA[:2]
    near, far = (p0, p1) if np.linalg.norm(p0 - cam) <= np.linalg.norm(p1 - cam) else (p1, p0)
    return VertexEstimate(1, near, (near, far), (float(proj.max() - proj.min()),), None, None, 1.0, r)


def sides_match(estimate: VertexEstimate, length_m: float, width_m: float, tol_m: float) -> bool:
    """True when both measured sides equal the class's (length, width) in some order, within tol."""
    if estimate.n_sides != 2:
        return False
    measured = sorted(estimate.side_lengths_m)
    expected = sorted((length_m, width_m))
    return all(abs(a - b) <= tol_m for a, b in zip(measured, expected))


def one_side_pose(estimate: VertexEstimate, length_m: float, width_m: float,
                  tol_m: float) -> tuple[np.ndarray, float] | None:
    """Report special case 1: a single visible side. If its length matches the class's length or
    width (within tol), the centre lies half the other dimension behind the side's mid-point (away
    from the camera) and the yaw follows from which dimension it matched. None otherwise."""
    if estimate.n_sides != 1:
        return None
    side = estimate.side_lengths_m[0]
    p0, p1 = estimate.ends
    direction = (p1 - p0) / max(np.linalg.norm(p1 - p0), 1e-9)
    mid = (p0 + p1) / 2
    normal = np.array([-direction[1], direction[0]])
    if np.dot(normal, mid - frames.WORLD_P_CAMERA[:2]) < 0:
        normal = -normal
    # Prefer the dimension that matches best.
    options = sorted(((abs(side - length_m), length_m, width_m, 0.0),
                      (abs(side - width_m), width_m, length_m, math.pi / 2)))
    err, _, other, turn = options[0]
    if err > tol_m:
        return None
    centre = mid + normal * (other / 2)
    yaw = wrap_half_pi(math.atan2(direction[1], direction[0]) + turn)
    return centre, yaw
