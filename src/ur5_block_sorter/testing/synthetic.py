"""Synthetic organised point clouds of boxes on the table, seen from the ZED camera of SPEC.md.

A small ray caster for tests and quick benchmarks that need neither PyBullet nor the detector:
every pixel's ray (pinhole, camera optical frame x right, y down, z forward) is intersected with
the table top (z = 0.87, slab x in [0, 1], y in [0, 0.8]) and with upright blocks (footprint
length x width, body height, the top's shape and the studs of block_shapes). The hit point
is expressed in the camera frame and depth noise is added the way a stereo camera has it:
Gaussian on the optical-frame depth z, the point moved along its ray. Pixels whose ray hits nothing are NaN, as in the simulation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import block_classes, frames, world
from ur5_block_sorter.block_shapes import body_halfspaces, stud_centres_m
from ur5_block_sorter.camera_model import Intrinsics


@dataclass(frozen=True)
class SynthBlock:
    """One upright block: class name, world centre of the footprint (x, y) in metres, yaw (rad)."""

    class_name: str
    x_m: float
    y_m: float
    yaw_rad: float

    @property
    def cls(self) -> block_classes.BlockClass:
        return block_classes.block_class(self.class_name)

    def footprint_corners_xy(self) -> np.ndarray:
        """(4, 2) world xy corners of the footprint, counter-clockwise."""
        c = self.cls
        hl, hw = c.length_m / 2, c.width_m / 2
        local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
        cs, sn = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        rot = np.array([[cs, -sn], [sn, cs]])
        return local @ rot.T + np.array([self.x_m, self.y_m])

    def corners_world(self) -> np.ndarray:
        """(8, 3) world corners of the block's box, studs included (bottom four, then top four)."""
        xy = self.footprint_corners_xy()
        z0 = world.TABLE_TOP_Z_M
        z1 = z0 + self.cls.top_of_studs_m
        return np.vstack([np.c_[xy, np.full(4, z0)], np.c_[xy, np.full(4, z1)]])


@dataclass
class SynthFrame:
    """What `render` returns: the organised cloud (camera frame, metres, NaN where nothing),
    a colour image, the per-pixel block index (-1 = none) and the intrinsics (`intrinsics`:
    pixel centres at index + 1/2)."""

    points_cam: np.ndarray   # float32 (H, W, 3)
    rgb: np.ndarray          # uint8 (H, W, 3)
    segmentation: np.ndarray  # int32 (H, W)
    intrinsics: Intrinsics


def body_planes(cls: block_classes.BlockClass) -> tuple[np.ndarray, np.ndarray]:
    """The body of a class (studs left out) as a convex polyhedron in the block frame: outward
    unit normals (k, 3) and offsets (k,), inside where normals @ p <= offsets."""
    return body_halfspaces(cls)


def _stud_hits(o_local: np.ndarray, d_local: np.ndarray, cls: block_classes.BlockClass) -> np.ndarray:
    """Ray parameter (n,) of the first hit on any stud of `cls` (inf for none): vertical
    cylinders of block_classes' stud radius from the body's top up by STUD_HEIGHT_M (the
    chamfer of their top edge left out)."""
    r = block_classes.STUD_RADIUS_M
    z0 = cls.height_m / 2
    z1 = z0 + block_classes.STUD_HEIGHT_M
    best = np.full(len(d_local), np.inf)
    dx, dy, dz = d_local[:, 0], d_local[:, 1], d_local[:, 2]
    a = dx * dx + dy * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cap = (z1 - o_local[2]) / dz
        for sx, sy in stud_centres_m(cls):
            ox, oy = o_local[0] - sx, o_local[1] - sy
            b = 2 * (ox * dx + oy * dy)
            c = ox * ox + oy * oy - r * r
            disc = b * b - 4 * a * c
            t_side = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
            z_side = o_local[2] + t_side * dz
            side_ok = (disc >= 0) & (t_side > 0) & (z_side >= z0) & (z_side <= z1)
            cx_, cy_ = ox + t_cap * dx, oy + t_cap * dy
            cap_ok = (t_cap > 0) & (cx_ * cx_ + cy_ * cy_ <= r * r)
            t = np.minimum(np.where(side_ok, t_side, np.inf), np.where(cap_ok, t_cap, np.inf))
            best = np.minimum(best, t)
    return best


def intrinsics(width: int, height: int) -> Intrinsics:
    """The intrinsics of the camera rendered width x height here (square pixels): SPEC's focal
    length, the principal point at the image centre with pixel centres at index + 1/2
    (cx = W/2; the simulation's Intrinsics.zed_left has them at the index, cx = W/2 - 1/2)."""
    f = frames.camera_focal_px(width)
    return Intrinsics(width, height, f, f, width / 2.0, height / 2.0)


def pixel_rays_cam(width: int, height: int) -> np.ndarray:
    """(H, W, 3) ray directions in the camera optical frame with z = 1 (pixel centres)."""
    intr = intrinsics(width, height)
    u = (np.arange(width) + 0.5 - intr.cx) / intr.fx
    v = (np.arange(height) + 0.5 - intr.cy) / intr.fy
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu, vv, np.ones_like(uu)], axis=-1)


def render(blocks: list[SynthBlock], width: int = 1280, height: int = 720,
           noise_sigma_m: float = 0.0, rng: np.random.Generator | None = None,
           stray_points: int = 0) -> SynthFrame:
    """Ray-cast the table and `blocks`; `stray_points` random pixels get a random depth (outliers)."""
    rng = rng or np.random.default_rng(0)
    intr = intrinsics(width, height)
    rays_cam = pixel_rays_cam(width, height).reshape(-1, 3)
    dirs = rays_cam @ frames.WORLD_R_CAMERA.T          # world direction per unit of camera depth
    origin = frames.WORLD_P_CAMERA
    n = dirs.shape[0]
    best_t = np.full(n, np.inf)
    seg = np.full(n, -1, dtype=np.int32)

    # Table top plane.
    z_top = world.TABLE_TOP_Z_M
    with np.errstate(divide="ignore", invalid="ignore"):
        t_table = (z_top - origin[2]) / dirs[:, 2]
    hit = t_table > 0
    pts = origin + dirs * t_table[:, None]
    on_table = hit & (pts[:, 0] >= world.TABLE_X_RANGE_M[0]) & (pts[:, 0] <= world.TABLE_X_RANGE_M[1]) \
        & (pts[:, 1] >= world.TABLE_Y_RANGE_M[0]) & (pts[:, 1] <= world.TABLE_Y_RANGE_M[1])
    best_t[on_table] = t_table[on_table]

    for index, block in enumerate(blocks):
        # Only the rays of the pixels the block's box projects to can hit it.
        uv = project_world(block.corners_world(), intr)
        u0, v0 = np.floor(uv.min(axis=0)).astype(int) - 2
        u1, v1 = np.ceil(uv.max(axis=0)).astype(int) + 2
        u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, width), min(v1, height)
        if u0 >= u1 or v0 >= v1:
            continue
        rows = np.arange(v0, v1)[:, None] * width + np.arange(u0, u1)[None, :]
        rays = rows.ravel()
        c = block.cls
        cs, sn = math.cos(block.yaw_rad), math.sin(block.yaw_rad)
        rot_t = np.array([[cs, sn, 0.0], [-sn, cs, 0.0], [0.0, 0.0, 1.0]])  # world -> block local
        centre = np.array([block.x_m, block.y_m, z_top + c.height_m / 2])
        o_local = rot_t @ (origin - centre)
        d_local = dirs[rays] @ rot_t.T
        normals, offsets = body_planes(c)
        with np.errstate(divide="ignore", invalid="ignore"):
            denom = d_local @ normals.T                       # (n, planes)
            t_plane = (offsets[None, :] - o_local @ normals.T) / denom
        entering, exiting = denom < 0, denom > 0
        t_near = np.max(np.where(entering, t_plane, -np.inf), axis=1)
        t_far = np.min(np.where(exiting, t_plane, np.inf), axis=1)
        # a ray parallel to a plane and outside it misses the body
        outside = np.any((denom == 0) & (o_local @ normals.T > offsets[None, :]), axis=1)
        t_far[outside] = -np.inf
        t_body = np.where((t_near <= t_far) & (t_near > 0), t_near, np.inf)
        t_hit = np.minimum(t_body, _stud_hits(o_local, d_local, c))
        hit = t_hit < best_t[rays]
        best_t[rays[hit]] = t_hit[hit]
        seg[rays[hit]] = index

    valid = np.isfinite(best_t)
    depth = np.where(valid, best_t, np.nan)  # camera-frame z, since rays have z = 1
    if noise_sigma_m > 0:
        depth = depth + rng.normal(0.0, noise_sigma_m, size=n)
    if stray_points > 0:
        idx = rng.choice(np.flatnonzero(valid), size=min(stray_points, int(valid.sum())), replace=False)
        depth[idx] = depth[idx] * rng.uniform(0.9, 0.99, size=idx.size)
    points = (rays_cam * depth[:, None]).astype(np.float32).reshape(height, width, 3)

    rgb = np.zeros((n, 3), dtype=np.uint8)
    rgb[on_table] = (150, 150, 150)
    palette = np.array([(200, 40, 40), (40, 160, 40), (40, 60, 200), (220, 180, 30), (160, 50, 160),
                        (30, 170, 170), (230, 120, 20), (90, 90, 30)], dtype=np.uint8)
    has_block = seg >= 0
    rgb[has_block] = palette[seg[has_block] % len(palette)]
    return SynthFrame(points, rgb.reshape(height, width, 3), seg.reshape(height, width), intr)


def project_world(points_world: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """(N, 2) pixel coordinates (u, v) of world points (N, 3) in the pinhole camera."""
    return intrinsics.project(frames.world_to_camera(np.asarray(points_world, dtype=float)).reshape(-1, 3))


def box_of_block(block: SynthBlock, intrinsics: Intrinsics) -> tuple[float, float, float, float]:
    """Tight image box (u0, v0, u1, v1) in pixels of a block's body: what a perfect detector gives."""
    uv = project_world(block.corners_world(), intrinsics)
    return (float(uv[:, 0].min()), float(uv[:, 1].min()), float(uv[:, 0].max()), float(uv[:, 1].max()))


@dataclass(frozen=True)
class SynthDetection:
    """A detector's answer for one block (same fields as ur5_block_sorter.detector.Detection)."""

    class_name: str
    confidence: float
    box_xyxy: tuple[float, float, float, float]


class OracleDetector:
    """A perfect detector for tests: the tight box of each block's body, a fixed confidence.
    `overrides` maps a block index to (class_name, confidence) to play a wrong or unsure one;
    `extra` adds boxes (e.g. one covering two blocks)."""

    def __init__(self, blocks: list[SynthBlock], width: int, height: int, confidence: float = 0.95,
                 overrides: dict[int, tuple[str, float]] | None = None,
                 extra: list[SynthDetection] | None = None) -> None:
        intr = intrinsics(width, height)
        dets = []
        for i, block in enumerate(blocks):
            name, conf = (overrides or {}).get(i, (block.class_name, confidence))
            dets.append(SynthDetection(name, conf, box_of_block(block, intr)))
        dets.extend(extra or [])
        self.detections = sorted(dets, key=lambda d: -d.confidence)

    def predict(self, image_rgb: np.ndarray) -> list[SynthDetection]:
        return list(self.detections)


class SegmentationOracle:
    """A perfect detector built from a simulator's segmentation image (for tests and benchmarks
    only: vision itself never sees ground truth). Box = the pixels of each block, widened by one
    pixel; class = the block's true class."""

    def __init__(self, segmentation: np.ndarray, class_names: list[str], confidence: float = 0.95,
                 min_pixels: int = 20) -> None:
        dets = []
        for i, name in enumerate(class_names):
            vv, uu = np.nonzero(segmentation == i)
            if uu.size < min_pixels:
                continue
            dets.append(SynthDetection(name, confidence, (float(uu.min()) - 1.0, float(vv.min()) - 1.0,
                                                          float(uu.max()) + 1.0, float(vv.max()) + 1.0)))
        self.detections = dets

    def predict(self, image_rgb: np.ndarray) -> list[SynthDetection]:
        return list(self.detections)
