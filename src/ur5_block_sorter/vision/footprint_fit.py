"""The better estimator: the class's known footprint rectangle fitted to all of a block's points.

The report's method uses a few slice points (the far ends A and B of the visible sides), so the
pixel spacing (up to 8 mm per pixel along world x at the far edge) and the noise of those two
points go straight into the centre. Here every point of the block takes part:
- side points (world z below the lowest point of the block's top, see `side_band_height_m`) lie
  on the visible side faces, so their signed distance to the rectangle's boundary should be zero;
- top points (top face, studs, chamfers/fillets) lie inside the footprint, so only their distance
  outside the rectangle counts.
The rectangle (length x width of the class, world xy) has three unknowns: centre (x, y) and yaw.
They minimise the sum of Huber-weighted squared residuals, by Gauss-Newton with an analytic
Jacobian (a few ms for a few hundred points), started from OpenCV's minimum-area rectangle of
the points at its two orientations (one for a square), and from there moved along a side that
shows shorter than the class's (`_starts`); the best end is kept.

The returned block's pose is then refined along the camera's rays (`refine_along_rays`): depth
noise moves a point along its ray, so a residual measured along the normal n of the side nearest
to it carries that noise times |n . ray|. A point on a face the camera sees at a grazing angle is
moved along the face, hardly off it, and says more about where the face is than a point on a
face seen head-on; weighted by that (the inverse variance, up to a floor), the same points give a
better yaw. The weights start only from the converged plain fit: from the fit's starting poses
they sometimes led to another minimum (20 deg off on a far synthetic cube), and the class checks
keep the plain fit that they were made with.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ur5_block_sorter import block_classes, block_shapes, world
from ur5_block_sorter.vision.vertices import wrap_half_pi


MAX_TOP_POINTS: int = 400
#: Gauss-Newton steps of every starting pose, and in all for the best of them.
SCOUT_ITERATIONS: int = 3
FIT_ITERATIONS: int = 10
#: Points within this distance of the fitted rectangle are its inliers (metres).
INLIER_M: float = 0.005
#: A point this far outside the fitted rectangle belongs to something the rectangle does not
#: cover (metres): counted in FootprintFit.far_outside.
FAR_OUTSIDE_M: float = 0.008


@dataclass(frozen=True)
class FootprintFit:
    """Fitted pose (world xy metres, yaw rad in [-pi/2, pi/2)) and how well the points agree.

    rms_m: root mean square residual of the inliers (points within INLIER_M of the rectangle);
    extents_m: the inliers' extent along the fitted long and short axes (what the block shows of
    its length and width; stray points behind an edge do not count); inside_share: the inliers'
    share of all the points (low when the rectangle is too small for the cluster); far_outside:
    how many points lie more than FAR_OUTSIDE_M outside the rectangle."""

    centre_xy: np.ndarray
    yaw_rad: float
    rms_m: float
    extents_m: tuple[float, float]
    inside_share: float
    far_outside: int = 0   # points more than FAR_OUTSIDE_M outside the rectangle

    def sides_match(self, length_m: float, width_m: float, tol_m: float, min_inside: float = 0.8) -> bool:
        """True when the inliers span the class's length and width (within tol) and the rectangle
        holds at least `min_inside` of the points."""
        return (abs(self.extents_m[0] - length_m) <= tol_m and abs(self.extents_m[1] - width_m) <= tol_m
                and self.inside_share >= min_inside)


#: The least share of the depth noise a residual is taken to carry, however grazing its ray:
#: the rest of what moves a point off the model (a mesh's chamfered edges and studs where the
#: box has none, the depth median's mixing at an edge) does not vanish with |n . ray|. Chosen on
#: rendered scenes the benchmark does not use (seeds 500-529 and 1000-1059 at depth noise 7 mm,
#: seeds 0-29 at 2 mm): yaw p95 2.42 / 2.04 / 0.95 deg with 0.3, 2.45 / 2.25 / 1.19 with 0.2,
#: 2.57 / 2.18 / 1.25 with 0.1 (the plain fit: 2.49 / 2.48 / 1.02).
RAY_WEIGHT_FLOOR: float = 0.3


def _residuals_and_jacobian(params, xy: np.ndarray, is_side: np.ndarray, half: np.ndarray,
                            rays_xy: np.ndarray | None = None, jacobian: bool = True
                            ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Residuals (N,) of the points against the rectangle params = (cx, cy, yaw), their analytic
    Jacobian (N, 3; None unless `jacobian`) and weights (N,): side points give their signed
    distance to the boundary, top points their distance outside it (0 inside). Weight
    1 / (|n . ray|^2 + floor^2), n the world normal of the rectangle's side nearest the point,
    ray the point's unit 3D camera ray (rays_xy: its xy part); None (all 1) without rays."""
    cx, cy, yaw = params
    cs, sn = math.cos(yaw), math.sin(yaw)
    dx, dy = xy[:, 0] - cx, xy[:, 1] - cy
    qx, qy = cs * dx + sn * dy, -sn * dx + cs * dy
    ax, ay = np.abs(qx) - half[0], np.abs(qy) - half[1]
    ox, oy = np.maximum(ax, 0.0), np.maximum(ay, 0.0)
    outside_dist = np.hypot(ox, oy)
    is_out = outside_dist > 0
    x_wins = ax >= ay
    r = np.where(is_out, outside_dist, np.where(is_side, np.maximum(ax, ay), 0.0))
    jac = None
    if jacobian:
        safe = np.where(is_out, outside_dist, 1.0)
        # d r / d ax and d r / d ay
        gx = np.where(is_out, ox / safe, 0.0)
        gy = np.where(is_out, oy / safe, 0.0)
        inside_side = is_side & ~is_out
        gx = np.where(inside_side & x_wins, 1.0, gx)
        gy = np.where(inside_side & ~x_wins, 1.0, gy)
        sx, sy = np.sign(qx) * gx, np.sign(qy) * gy
        jac = np.column_stack([-cs * sx + sn * sy, -sn * sx - cs * sy, qy * sx - qx * sy])
    if rays_xy is None:
        return r, jac, None
    # the ray's components along the rectangle's local x and y axes; the nearest side's normal
    # is the axis whose side is nearer (x_wins)
    along_x = cs * rays_xy[:, 0] + sn * rays_xy[:, 1]
    along_y = -sn * rays_xy[:, 0] + cs * rays_xy[:, 1]
    cos_ray = np.where(x_wins, along_x, along_y)
    return r, jac, 1.0 / (cos_ray ** 2 + RAY_WEIGHT_FLOOR ** 2)


def _weighted_huber(r: np.ndarray, w: np.ndarray | None, huber_m: float) -> tuple[np.ndarray, float]:
    """IRLS weights (N,) and the Huber cost of residuals r whose inverse variances are w (the
    Huber scale applies to the residual in units of a head-on point's noise, r * sqrt(w));
    w None: all 1."""
    a = np.abs(r) if w is None else np.abs(r) * np.sqrt(w)
    small = a <= huber_m
    irls = np.where(small, 1.0, huber_m / np.maximum(a, 1e-12))
    if w is not None:
        irls *= w
    cost = float(np.sum(np.where(small, 0.5 * a * a, huber_m * (a - 0.5 * huber_m))))
    return irls, cost


def _solve3(h: np.ndarray, g: np.ndarray) -> tuple[float, float, float]:
    """h^-1 g for a symmetric 3x3 h (Cramer's rule: numpy's solve costs more than the rest of a
    Gauss-Newton step for a few hundred points)."""
    a, b, c = h[0, 0], h[0, 1], h[0, 2]
    e, f, i = h[1, 1], h[1, 2], h[2, 2]
    co0, co1, co2 = e * i - f * f, c * f - b * i, b * f - c * e
    det = a * co0 + b * co1 + c * co2
    g0, g1, g2 = g
    x0 = (co0 * g0 + co1 * g1 + co2 * g2) / det
    x1 = (co1 * g0 + (a * i - c * c) * g1 + (b * c - a * f) * g2) / det
    x2 = (co2 * g0 + (b * c - a * f) * g1 + (a * e - b * b) * g2) / det
    return x0, x1, x2


def _gauss_newton(params: np.ndarray, xy: np.ndarray, is_side: np.ndarray, half: np.ndarray,
                  huber_m: float, iterations: int = 10, rays_xy: np.ndarray | None = None
                  ) -> tuple[np.ndarray, float]:
    # 10 iterations: the piecewise residuals make the last steps dither by microns rather than
    # converge; on 10 rendered scenes at depth noise 2 and 7 mm the poses after 10 and after 20
    # iterations gave the same errors to the micron (vision_bench --oracle), at 2/3 of the time.
    cx, cy, yaw = (float(v) for v in params)
    for _ in range(iterations):
        r, jac, ray_w = _residuals_and_jacobian((cx, cy, yaw), xy, is_side, half, rays_xy)
        w, _ = _weighted_huber(r, ray_w, huber_m)
        jw = jac * w[:, None]
        h = jw.T @ jac
        h[0, 0] += 1e-9
        h[1, 1] += 1e-9
        h[2, 2] += 1e-9
        d0, d1, d2 = _solve3(h, jw.T @ r)
        d0, d1, d2 = min(max(-d0, -0.01), 0.01), min(max(-d1, -0.01), 0.01), min(max(-d2, -0.2), 0.2)
        cx, cy, yaw = cx + d0, cy + d1, yaw + d2
        if abs(d0) < 1e-6 and abs(d1) < 1e-6 and abs(d2) < 1e-5:
            break
    r, _, ray_w = _residuals_and_jacobian((cx, cy, yaw), xy, is_side, half, rays_xy, jacobian=False)
    _, cost = _weighted_huber(r, ray_w, huber_m)
    return np.array([cx, cy, yaw]), cost


def side_band_height_m(cls: block_classes.BlockClass) -> float:
    """Height above the table (m) below which a block's points can only be on its side faces:
    4 mm under a flat top; for a CHAMFER/FILLET/TWINFILLET top (sloping down to about half the
    body height, block_shapes) 1 mm under the low end of the slope."""
    if cls.top == "STUDS":
        return cls.height_m - 0.004
    return block_shapes.low_end_height_m(cls) - 0.001


#: A side that the points show this much shorter than the class's (metres) is partly hidden.
HIDDEN_PART_M: float = 0.004


def _starts(xy: np.ndarray, centre: np.ndarray, yaw: float, length_m: float, width_m: float
            ) -> list[tuple[float, float, float]]:
    """Starting poses (x, y, yaw) of the fit at orientation `yaw`: the centre of the visible
    points, and where a side shows shorter than the class's, that centre moved by the hidden
    part along that side, either way. A sloped top's low end or a neighbour can hide a third of
    a block: a fit started from the visible part's centre slides only slowly towards the hidden
    part (the points that pull it there lie beyond the Huber scale), and stopped 17 mm short
    on a far X1-Y3-Z2-FILLET whose studs hide its fillet."""
    axes = (np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)]))
    starts = [(float(centre[0]), float(centre[1]), yaw)]
    for axis, side_m in zip(axes, (length_m, width_m)):
        along = xy @ axis
        hidden = side_m - float(along.max() - along.min())
        if hidden > HIDDEN_PART_M:
            mid = centre + axis * (0.5 * (along.max() + along.min()) - float(centre @ axis))
            for sign in (1.0, -1.0):
                c = mid + sign * 0.5 * hidden * axis
                starts.append((float(c[0]), float(c[1]), yaw))
    return starts


def _check_fit_input(points: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 5:
        raise ValueError(f"need at least 5 points of shape (N, 3), got {pts.shape}")
    if not (length_m > 0 and width_m > 0 and length_m >= width_m):
        raise ValueError(f"bad footprint {length_m} x {width_m} m (length >= width > 0)")
    return pts


def _fit_points(pts: np.ndarray, side_band_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the points that take part in a fit, and which of all the points are side points.

    At most MAX_TOP_POINTS top points (an even stride through them) take part: the top face of a
    near block has thousands, which add time and nothing to the fit."""
    is_side_all = pts[:, 2] < world.TABLE_TOP_Z_M + side_band_m
    top_idx = np.flatnonzero(~is_side_all)
    if top_idx.size > MAX_TOP_POINTS:
        top_idx = top_idx[np.linspace(0, top_idx.size - 1, MAX_TOP_POINTS).astype(int)]
    return np.sort(np.r_[np.flatnonzero(is_side_all), top_idx]), is_side_all


def fit_footprint(points: np.ndarray, length_m: float, width_m: float, side_band_m: float,
                  huber_m: float = 0.003, extra_inits: list[tuple[float, float, float]] | None = None
                  ) -> FootprintFit:
    """Fit the length x width rectangle to a block's world points (N, 3; metres).

    Points lower than `side_band_m` above the table count as side points (`side_band_height_m`);
    `extra_inits` adds (x, y, yaw) starting poses (e.g. the report's estimate)."""
    pts = _check_fit_input(points, length_m, width_m)
    used, is_side_all = _fit_points(pts, side_band_m)
    xy = pts[used, :2]
    is_side = is_side_all[used]
    half = np.array([length_m / 2, width_m / 2])

    (rcx, rcy), (rw, rh), rangle = cv2.minAreaRect(xy.astype(np.float32))
    angle = math.radians(rangle)
    if rh > rw:
        angle += math.pi / 2
    inits = []
    turns = [0.0] if math.isclose(length_m, width_m) else [0.0, math.pi / 2]
    for turn in turns:
        inits.extend(_starts(xy, np.array([rcx, rcy]), angle + turn, length_m, width_m))
    inits.extend(extra_inits or [])

    # Every start takes a few steps; only the best goes on to converge (a start in the wrong
    # quarter turn is far behind after three steps, and each step costs the same for all).
    starts = [_gauss_newton(np.array(init, dtype=float), xy, is_side, half, huber_m, SCOUT_ITERATIONS)
              for init in inits]
    best = min(starts, key=lambda pc: pc[1])[0]
    params, _ = _gauss_newton(best, xy, is_side, half, huber_m, FIT_ITERATIONS - SCOUT_ITERATIONS)
    r_all, _, _ = _residuals_and_jacobian(params, pts[:, :2], is_side_all, half, jacobian=False)
    inliers = np.abs(r_all) <= INLIER_M
    cs, sn = math.cos(params[2]), math.sin(params[2])
    rel = pts[inliers, :2] - params[:2]
    if len(rel) >= 5:
        local_x, local_y = rel @ np.array([cs, sn]), rel @ np.array([-sn, cs])
        (x_lo, x_hi), (y_lo, y_hi) = np.percentile(local_x, (0.5, 99.5)), np.percentile(local_y, (0.5, 99.5))
        extents = (float(x_hi - x_lo), float(y_hi - y_lo))
    else:
        extents = (0.0, 0.0)
    yaw = wrap_half_pi(float(params[2]))
    r_used = r_all[inliers]
    return FootprintFit(np.array(params[:2]), yaw,
                        float(np.sqrt(np.mean(r_used ** 2))) if r_used.size else float("inf"),
                        extents, float(np.mean(inliers)), int(np.count_nonzero(r_all > FAR_OUTSIDE_M)))


#: Gauss-Newton steps of `refine_along_rays` (it stops earlier once the steps are below a micron
#: and 1e-5 rad; the piecewise residuals keep the last steps dithering). On 150 rendered scenes
#: at depth noise 7 mm (four sets) 10 steps gave yaw p95s of 2.2-2.5 deg, 3 steps 2.1-2.9.
RAY_REFINE_ITERATIONS: int = 10


def refine_along_rays(points: np.ndarray, length_m: float, width_m: float, side_band_m: float,
                      centre_xy: np.ndarray, yaw_rad: float, camera_xyz_m: np.ndarray,
                      huber_m: float = 0.003) -> tuple[np.ndarray, float]:
    """The pose (centre world xy m, yaw rad) of a fitted rectangle moved to the minimum of the
    ray-weighted residuals (module doc; weights in `_residuals_and_jacobian`), from the fit's
    pose (centre_xy, yaw_rad); camera_xyz_m: the camera's position in the world frame (metres)
    that the points (N, 3, world) were seen from. The yaw keeps the fit's branch: yaw_rad plus
    the (small) change, unwrapped."""
    pts = _check_fit_input(points, length_m, width_m)
    used, is_side_all = _fit_points(pts, side_band_m)
    rays = pts[used] - np.asarray(camera_xyz_m, dtype=float)
    rays_xy = rays[:, :2] / np.maximum(np.linalg.norm(rays, axis=1), 1e-9)[:, None]
    start = np.array([centre_xy[0], centre_xy[1], yaw_rad], dtype=float)
    params, _ = _gauss_newton(start, pts[used, :2], is_side_all[used], np.array([length_m / 2, width_m / 2]),
                              huber_m, RAY_REFINE_ITERATIONS, rays_xy)
    return params[:2], float(params[2])
