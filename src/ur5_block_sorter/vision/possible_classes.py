"""The classes a block's cloud cannot rule out: how sure vision is of the class it returns.

A block shows the camera only part of itself. A far block whose sloped end faces away shows its
studded end alone (the camera sees the far half of the table 22-30 degrees above horizontal,
and the slopes fall at 27-30 degrees), so an X1-Y3-Z2-FILLET, an X1-Y2-Z2-CHAMFER and an X1-Y1-Z2
can look alike there; the detector then decides from a few pixels and is sometimes wrong. This
module asks the cloud, for every one of the 11 classes, whether the block could be of that class
at some pose that covers its points. Two tests, both from the classes' geometry (block_shapes)
and the camera's, none from any scene:

- explained: the block's points lie on or inside the class's solid (body and studs) at that pose,
  within a margin: no more than a few of them outside its footprint, or above its top where it
  has no stud;
- free space: the camera's rays do not pass through the solid on their way to what they
  measured. Where the class would have a surface the camera sees, the cloud shows it: a ray that
  reaches the table (or a lower part of the block) through the place where the class has its
  body says the body is not there.

A class is possible when one of its poses passes both. A pixel without a point says nothing: at
the table's far edge the rays that pass over a block leave the table, so there a block's far
part, even a stud, is never ruled out. Poses tried: the long side along the
block's fitted yaw or across it; the rectangle anchored at either end of the points along each
axis or centred on them (a hidden part lies beyond one end); for a sloped top both ways round
(for a square, all four). Margins grow with the cloud's measured height noise.

No rospy here (the vision node returns the result).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import block_classes, block_shapes, frames, world
from ur5_block_sorter.block_classes import STUD_HEIGHT_M, STUD_RADIUS_M, BlockClass
from ur5_block_sorter.camera_model import Intrinsics


#: The solid's top is taken this much lower than the class's (metres): the stud height and the
#: top's curve of another set of meshes of the same blocks may differ by a millimetre or two.
TOP_MARGIN_M: float = 0.002


@dataclass(frozen=True)
class PossibleConfig:
    """Margins (metres) and bounds of the tests."""

    margin_xy_m: float = 0.004       # a point may stand this far outside the footprint / studs
    margin_z_m: float = 0.004        # ... and this far above the top
    noise_factor: float = 3.0        # margins grow to this many times the cloud's height noise
    max_bad_share: float = 0.02      # unexplained points allowed: this share of them ...
    min_bad_points: int = 4          # ... or this many, whichever is more
    path_margin_m: float = 0.006     # a ray may run this far inside the solid ...
    path_noise_factor: float = 6.0   # ... plus this many times the height noise (the depth
    #                                  noise along a ray is about twice a table point's height noise)
    min_violation_px: int = 8        # rays through the solid that rule a pose out (pixels: a
    #                                  ray of a strided window counts for stride**2 of them)
    solid_margin_m: float = 0.003    # the free-space test draws the footprint and studs in by this
    max_points: int = 300            # block points used by the explained test (even stride)
    max_rays: int = 3000             # rays of the free-space test of one block (pixel stride)
    ray_step_m: float = 0.004        # height step of the samples along each ray


@dataclass(frozen=True)
class CameraRays:
    """The organised cloud (H, W, 3; camera optical frame, metres, NaN where nothing) and its
    intrinsics (pixels): every pixel's ray and how far it saw; depth_scale (H, W), where given,
    moves each point along its ray to its median depth (cloud.depth_scale), applied only to the
    pixels a test reads."""

    points_cam: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    depth_scale: np.ndarray | None = None

    @classmethod
    def of_image(cls, points_cam: np.ndarray, intrinsics: Intrinsics, corner_uv: tuple[int, int] = (0, 0),
                 depth_scale: np.ndarray | None = None) -> "CameraRays":
        """The rays of `points_cam`, the part of an image of `intrinsics` whose top left pixel
        is corner_uv (u0, v0) of the image: the principal point moved to that corner."""
        u0, v0 = corner_uv
        return cls(points_cam, intrinsics.fx, intrinsics.fy, intrinsics.cx - u0, intrinsics.cy - v0, depth_scale)


def rays_of_prepared(prepared, points_cam: np.ndarray, intrinsics: Intrinsics) -> tuple[CameraRays, float]:
    """The de-noised table region of a prepared cloud (cloud.PreparedCloud) as CameraRays (the
    principal point moved to the region's corner), and its height noise (m): the tests read
    depths against the cloud the blocks' points came from, at its lower noise (a 5 x 5 median
    leaves about a quarter of it)."""
    from ur5_block_sorter.vision import cloud as cloud_mod   # (no cycle: cloud imports nothing here)
    u0, v0, u1, v1 = prepared.region
    region, scale = points_cam[v0:v1, u0:u1], prepared.region_scale
    # the noise of the de-noised table, on every third pixel (as table_height_noise samples it)
    noise = cloud_mod.table_height_noise(region[::3, ::3] * scale[::3, ::3, None], stride=1)
    return CameraRays.of_image(region, intrinsics, (u0, v0), scale), noise


@dataclass(frozen=True)
class Pose:
    """A class's footprint on the table: centre (world xy, m) and yaw of its long side (rad);
    the block frame's +x (the studded end of a sloped top) points along the yaw."""

    centre_xy: tuple[float, float]
    yaw_rad: float
    orientation: int = 0          # which orientation of the block's Spans it lies along
    along_m: float = 0.0          # its centre in that orientation's frame (m)
    across_m: float = 0.0
    turned: bool = False          # its +x against the orientation's axis


def margins_m(noise_m: float, config: PossibleConfig = PossibleConfig()) -> tuple[float, float]:
    """(xy, z) margins for a cloud of measured height noise `noise_m` (NaN: the defaults)."""
    grow = config.noise_factor * noise_m if math.isfinite(noise_m) else 0.0
    return max(config.margin_xy_m, grow), max(config.margin_z_m, grow)


@functools.lru_cache(maxsize=None)
def _top_profile(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(x, height above the bottom) knots of the class's body top (block frame, m; cached:
    block_shapes draws the curve anew on every call)."""
    cls = block_classes.block_class(name)
    prof = block_shapes.top_profile(cls)
    return prof[:, 0].copy(), prof[:, 1] + cls.height_m / 2


def _body_top_m(cls: BlockClass, lx: np.ndarray) -> np.ndarray:
    """Height of the body's top above the table (m) at block-frame x (studs left out)."""
    xs, hs = _top_profile(cls.name)
    return np.interp(lx, xs, hs)


def _local(points_xy: np.ndarray, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    d = points_xy - np.asarray(pose.centre_xy)
    return d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c


@functools.lru_cache(maxsize=None)
def _stud_centres(name: str) -> np.ndarray:
    """(k, 2) block-frame stud centres of the class (m; cached)."""
    return np.array(block_shapes.stud_centres_m(block_classes.block_class(name)), dtype=float)


def _near_stud(cls: BlockClass, lx: np.ndarray, ly: np.ndarray, radius_m: float) -> np.ndarray:
    studs = _stud_centres(cls.name)
    d2 = (lx[:, None] - studs[None, :, 0]) ** 2 + (ly[:, None] - studs[None, :, 1]) ** 2
    return np.any(d2 <= radius_m * radius_m, axis=1)


def unexplained_points(points: np.ndarray, cls: BlockClass, pose: Pose, margin_xy_m: float,
                       margin_z_m: float, stop_above: float | None = None,
                       local: tuple[np.ndarray, np.ndarray] | None = None) -> int:
    """How many world points (N, 3) lie outside the class's solid at `pose` by more than the
    margins: beyond its footprint, or above its body's top where no stud stands (or above a
    stud's top). With stop_above, a count of the points beyond the footprint alone over it is
    returned as soon as it is known (the caller only asks whether the count exceeds it).
    local: the points' block-frame (x, y) at the pose, when already known."""
    lx, ly = _local(points[:, :2], pose) if local is None else local
    outside = (np.abs(lx) > cls.length_m / 2 + margin_xy_m) | (np.abs(ly) > cls.width_m / 2 + margin_xy_m)
    n_outside = int(np.count_nonzero(outside))
    if stop_above is not None and n_outside > stop_above:
        return n_outside
    inside = ~outside
    lx, ly, z = lx[inside], ly[inside], points[inside, 2] - world.TABLE_TOP_Z_M
    over_body = z > _body_top_m(cls, lx) + margin_z_m      # only a stud may explain these
    lx, ly, z = lx[over_body], ly[over_body], z[over_body]
    on_stud = _near_stud(cls, lx, ly, STUD_RADIUS_M + margin_xy_m)
    above = ~on_stud | (z > cls.height_m + STUD_HEIGHT_M + margin_z_m)
    return n_outside + int(np.count_nonzero(above))


@dataclass(frozen=True)
class RaySamples:
    """Points along the camera's rays over a part of the table, each before the point its ray
    measured: ray index, height above the table (m), world xy (m); and per ray the length of
    ray (m) that one height step stands for."""

    ray: np.ndarray           # (S,) int
    height_m: np.ndarray      # (S,)
    xy: np.ndarray            # (S, 2)
    path_per_step_m: np.ndarray   # (M,)
    pixels_per_ray: int = 1       # the window's pixel stride squared


def _window(centre_xy: np.ndarray, radius_m: float, top_m: float, rays: CameraRays
            ) -> tuple[int, int, int, int] | None:
    """(u0, v0, u1, v1), half-open, of the image rectangle that holds the upright cylinder of
    radius_m around centre_xy (world) from the table up to top_m above it."""
    angles = np.linspace(0, 2 * math.pi, 16, endpoint=False)
    ring = np.column_stack([centre_xy[0] + radius_m * np.cos(angles), centre_xy[1] + radius_m * np.sin(angles)])
    pts = np.vstack([np.column_stack([ring, np.full(len(ring), world.TABLE_TOP_Z_M + h)]) for h in (0.0, top_m)])
    cam = frames.world_to_camera(pts)
    if np.any(cam[:, 2] <= 0):
        return None
    u = rays.fx * cam[:, 0] / cam[:, 2] + rays.cx
    v = rays.fy * cam[:, 1] / cam[:, 2] + rays.cy
    height, width = rays.points_cam.shape[:2]
    u0, u1 = max(0, int(math.floor(u.min())) - 1), min(width, int(math.ceil(u.max())) + 2)
    v0, v1 = max(0, int(math.floor(v.min())) - 1), min(height, int(math.ceil(v.max())) + 2)
    if u0 >= u1 or v0 >= v1:
        return None
    return u0, v0, u1, v1


def sample_rays(rays: CameraRays, centre_xy: np.ndarray, radius_m: float,
                config: PossibleConfig = PossibleConfig(), top_m: float | None = None) -> RaySamples:
    """The rays of the pixels that see the cylinder of radius_m around centre_xy up to the
    tallest block (at most config.max_rays of them, an even pixel stride), sampled every
    config.ray_step_m of height from the table up to top_m (default: the tallest block's top),
    before the point each measured. Pixels without a point say nothing and are left out."""
    top = max(c.top_of_studs_m for c in block_classes.BLOCK_CLASSES) if top_m is None else top_m
    empty = RaySamples(np.zeros(0, int), np.zeros(0), np.zeros((0, 2)), np.zeros(0))
    box = _window(np.asarray(centre_xy, float), radius_m, top, rays)
    if box is None:
        return empty
    u0, v0, u1, v1 = box
    stride = max(1, int(math.ceil(math.sqrt((u1 - u0) * (v1 - v0) / config.max_rays))))
    q_cam = rays.points_cam[v0:v1:stride, u0:u1:stride].astype(np.float64)
    if rays.depth_scale is not None:
        q_cam = q_cam * rays.depth_scale[v0:v1:stride, u0:u1:stride, None]
    q_cam = q_cam.reshape(-1, 3)
    q_cam = q_cam[np.all(np.isfinite(q_cam), axis=1) & (q_cam[:, 2] > 0)]
    q = frames.camera_to_world(q_cam)
    origin = frames.WORLD_P_CAMERA
    drop = origin[2] - q[:, 2]                            # > 0: the ray goes down to its point
    q, drop = q[drop > 1e-6], drop[drop > 1e-6]
    if not len(q):
        return empty
    heights = np.arange(config.ray_step_m / 2, top, config.ray_step_m)
    z = world.TABLE_TOP_Z_M + heights
    ray, k = np.nonzero(z[None, :] > q[:, 2:3])
    t = (origin[2] - z[k]) / drop[ray]
    xy = origin[:2] + t[:, None] * (q[ray, :2] - origin[:2])
    # each height step is step / sin(elevation) of the ray's length
    per_step = config.ray_step_m * np.linalg.norm(q - origin, axis=1) / drop
    return RaySamples(ray, heights[k], xy, per_step, stride * stride)


@dataclass(frozen=True)
class AxisSamples:
    """Ray samples in the frame of one orientation of a block (`Spans`): coordinates along it
    and across it (m), sorted along it, so that the samples a footprint of that orientation can
    hold are one slice (found by bisection)."""

    along: np.ndarray     # (S,) sorted
    across: np.ndarray    # (S,)
    ray: np.ndarray       # (S,)
    height_m: np.ndarray  # (S,)
    path_per_step_m: np.ndarray  # (M,)
    pixels_per_ray: int = 1


def axis_samples(samples: RaySamples, yaw_rad: float) -> AxisSamples:
    """The samples in the frame of the orientation yaw_rad (world), sorted along it."""
    u = np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
    a = samples.xy @ u
    order = np.argsort(a)
    b = samples.xy @ np.array([-u[1], u[0]])
    return AxisSamples(a[order], b[order], samples.ray[order], samples.height_m[order],
                       samples.path_per_step_m, samples.pixels_per_ray)


def rays_through_solid(cls: BlockClass, pose: Pose, samples: AxisSamples, margin_m: float,
                       allowed_path_m: float) -> int:
    """How many of the sampled rays (in the frame of the pose's orientation) travel more than
    allowed_path_m inside the class's solid at `pose` (its footprint drawn in by margin_m)
    before the point they measured. The length along the ray, not the depth under the
    surface: a ray that meets a slope at a grazing angle and goes on to the table far behind
    runs a long way through it while never more than a few millimetres under its surface; the
    depth noise is along the ray too."""
    half_l, half_w = cls.length_m / 2 - margin_m, cls.width_m / 2 - margin_m
    lo, hi = np.searchsorted(samples.along, (pose.along_m - half_l, pose.along_m + half_l))
    lx = samples.along[lo:hi] - pose.along_m
    ly = samples.across[lo:hi] - pose.across_m
    height = samples.height_m[lo:hi]
    foot = (np.abs(ly) < half_w) & (height < cls.top_of_studs_m)
    lx, ly, height = lx[foot], ly[foot], height[foot]
    if pose.turned:
        lx, ly = -lx, -ly
    # under the body's top a sample is inside; over it, only where a stud stands
    inside = height < _body_top_m(cls, lx) - TOP_MARGIN_M
    over = np.flatnonzero(~inside)
    inside[over] = (height[over] < cls.height_m + STUD_HEIGHT_M - TOP_MARGIN_M) & \
        _near_stud(cls, lx[over], ly[over], STUD_RADIUS_M - margin_m)
    ray = samples.ray[lo:hi][foot][inside]
    path_m = np.bincount(ray, minlength=len(samples.path_per_step_m)) * samples.path_per_step_m
    return int(np.count_nonzero(path_m > allowed_path_m))


@dataclass(frozen=True)
class Spans:
    """Where a block's points lie along two axes, for each of two orientations (the fitted
    yaw and a quarter turn from it): (yaw, (lo, hi) along it, (lo, hi) across it), metres,
    from the 1st and 99th percentiles (a stray point does not widen them); and the points'
    coordinates along and across each orientation."""

    rows: tuple[tuple[float, tuple[float, float], tuple[float, float]], ...]
    coords: tuple[tuple[np.ndarray, np.ndarray], ...] = ()


def spans_of(points_xy: np.ndarray, yaw_rad: float) -> Spans:
    rows, coords = [], []
    for base in (yaw_rad, yaw_rad + math.pi / 2):
        u = np.array([math.cos(base), math.sin(base)])
        a = points_xy @ u
        b = points_xy @ np.array([-u[1], u[0]])
        pa, pb = np.percentile(a, (1, 99)), np.percentile(b, (1, 99))
        rows.append((base, (float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1]))))
        coords.append((a, b))
    return Spans(tuple(rows), tuple(coords))


def _pose_local(spans: Spans, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The points' block-frame (x, y) at `pose`, from their coordinates in its orientation."""
    a, b = spans.coords[pose.orientation]
    lx, ly = a - pose.along_m, b - pose.across_m
    return (-lx, -ly) if pose.turned else (lx, ly)


def candidate_poses(spans: Spans, cls: BlockClass, tol_m: float) -> list[Pose]:
    """Poses of `cls` that could cover the points: long side along either orientation of
    `spans`; on each axis the rectangle anchored at either end of the points or centred on
    them (an axis the points overfill by more than tol_m gives none); both ways round for a
    sloped top."""
    poses: list[Pose] = []
    turns = (0.0, math.pi) if cls.top != "STUDS" else (0.0,)
    # a plain square's solid is the same a quarter turn round: one orientation gives them all
    rows = spans.rows[:1] if cls.top == "STUDS" and cls.nx == cls.ny else spans.rows
    for orientation, (base, (a_lo, a_hi), (b_lo, b_hi)) in enumerate(rows):
        u = np.array([math.cos(base), math.sin(base)])
        v = np.array([-u[1], u[0]])
        for ca in _anchors(a_lo, a_hi, cls.length_m, tol_m):
            for cb in _anchors(b_lo, b_hi, cls.width_m, tol_m):
                centre = ca * u + cb * v
                for turn in turns:
                    poses.append(Pose((float(centre[0]), float(centre[1])), base + turn,
                                      orientation, ca, cb, turn != 0.0))
    return poses


def _anchors(lo: float, hi: float, side_m: float, tol_m: float) -> list[float]:
    """Centre coordinates on one axis for a side of side_m over points spanning [lo, hi]."""
    if hi - lo > side_m + tol_m:
        return []
    mid = 0.5 * (lo + hi)
    out = [mid]
    for c in (lo + side_m / 2, hi - side_m / 2):
        if all(abs(c - o) > 0.002 for o in out):
            out.append(c)
    return out


class _LazySamples:
    """The ray samples of a block in the frame of each orientation of its Spans, drawn when a
    pose first needs them (a block whose alternatives all fail the explained test needs none)."""

    def __init__(self, draw, spans: Spans) -> None:
        self._draw, self._spans = draw, spans
        self._drawn: RaySamples | None = None
        self._axes: dict[int, AxisSamples] = {}

    def __getitem__(self, orientation: int) -> AxisSamples:
        if orientation not in self._axes:
            if self._drawn is None:
                self._drawn = self._draw()
            self._axes[orientation] = axis_samples(self._drawn, self._spans.rows[orientation][0])
        return self._axes[orientation]


def class_possible(points: np.ndarray, cls: BlockClass, spans: Spans, samples,
                   noise_m: float, config: PossibleConfig = PossibleConfig(),
                   poses: list[Pose] | None = None) -> Pose | None:
    """A pose at which a block of class `cls` explains the points (N, 3, world; their spans
    `spans_of`) and leaves the sampled rays free (`sample_rays` around the points, in the frame
    of each orientation of `spans`: indexable by orientation), or None when none does (the
    class is ruled out). poses:
    the candidate poses, when already drawn (`candidate_poses`)."""
    m_xy, m_z = margins_m(noise_m, config)
    allowed_bad = max(config.min_bad_points, config.max_bad_share * len(points))
    noise = noise_m if math.isfinite(noise_m) else 0.0
    allowed_path = config.path_margin_m + config.path_noise_factor * noise
    for pose in poses if poses is not None else candidate_poses(spans, cls, 2 * m_xy):
        local = _pose_local(spans, pose) if spans.coords else None
        if unexplained_points(points, cls, pose, m_xy, m_z, allowed_bad, local) > allowed_bad:
            continue
        through = rays_through_solid(cls, pose, samples[pose.orientation], config.solid_margin_m,
                                     allowed_path)
        if through * samples[pose.orientation].pixels_per_ray < config.min_violation_px:
            return pose
    return None


def possible_classes(points: np.ndarray, returned: str, yaw_rad: float, rays: CameraRays,
                     noise_m: float, config: PossibleConfig = PossibleConfig()) -> list[str]:
    """The classes the block's points (N, 3, world; its cluster) cannot rule out: `returned`
    (the class vision gives it) first, then the others that pass both tests, in class order.
    yaw_rad: the block's fitted yaw; noise_m: the height noise of the cloud `rays` holds."""
    return [name for name, _ in possible_poses(points, returned, yaw_rad, rays, noise_m, config)]


def possible_poses(points: np.ndarray, returned: str, yaw_rad: float, rays: CameraRays,
                   noise_m: float, config: PossibleConfig = PossibleConfig()
                   ) -> list[tuple[str, Pose | None]]:
    """`possible_classes` with, for each class but `returned` (whose pose is the fit's: None),
    the first pose at which it passes both tests."""
    if len(points) > config.max_points:
        points = points[np.linspace(0, len(points) - 1, config.max_points).astype(int)]
    spans = spans_of(points[:, :2], yaw_rad)
    m_xy, m_z = margins_m(noise_m, config)
    allowed_bad = max(config.min_bad_points, config.max_bad_share * len(points))
    z = points[:, 2] - world.TABLE_TOP_Z_M
    # a class whose top of studs is lower than more than allowed_bad points explains them at
    # no pose (they stand above all of it): out at once
    low = {cls.name for cls in block_classes.BLOCK_CLASSES
           if np.count_nonzero(z > cls.top_of_studs_m + m_z) > allowed_bad}
    poses = {cls.name: candidate_poses(spans, cls, 2 * m_xy) for cls in block_classes.BLOCK_CLASSES
             if cls.name != returned and cls.name not in low}
    poses = {name: p for name, p in poses.items() if p}
    if not poses:
        return [(returned, None)]
    # the rays any of those poses can meet, sampled once: the circle around the points that
    # holds every pose's footprint, up to the tallest of their classes
    centre = points[:, :2].mean(axis=0)
    radius = max(math.hypot(pose.centre_xy[0] - centre[0], pose.centre_xy[1] - centre[1])
                 + math.hypot(block_classes.block_class(name).length_m, block_classes.block_class(name).width_m) / 2
                 for name, ps in poses.items() for pose in ps)
    top = max(block_classes.block_class(name).top_of_studs_m for name in poses)
    samples = _LazySamples(lambda: sample_rays(rays, centre, radius, config, top), spans)
    out: list[tuple[str, Pose | None]] = [(returned, None)]
    for name in poses:
        pose = class_possible(points, block_classes.block_class(name), spans, samples, noise_m, config,
                              poses[name])
        if pose is not None:
            out.append((name, pose))
    return out
