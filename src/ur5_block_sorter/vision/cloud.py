"""From the camera's organised cloud to world points of the table region and the slice.

Frames: the cloud is in the ZED left optical frame (x right, y down, z forward, metres), organised
H x W (pixel (u, v) -> points[v, u]); world = table frame, z up (SPEC.md), p_world = R p_cam + t
(`frames.camera_to_world`).

Steps (report section 1.2, with the choices written here):
1. Only the table region of the image is used: the bounding box of the work area (step 3) and of
   what can stand on it (up to object_z_max_m), seen through the frame's intrinsics from SPEC's
   camera pose (at 1280 x 720 with SPEC's ZED: u 424-1037, v 250-599), widened by
   `REGION_MARGIN_PX` (at 1280 pixels wide; scaled with the width) and clipped to the image.
2. Depth de-noising (`median_px` 3 or 5): a median of the optical-frame depth over the pixel's
   neighbours, the point moved along its ray. The median keeps depth steps (block/table edges)
   sharp. Without it, at depth sigma 7 mm (height noise of a table point about 3.5 mm) a quarter
   of the table's points fall into the slice and DBSCAN finds blocks everywhere; a 5x5 median
   brings the noise to about a quarter. By default (`median_px = -1`) the window is chosen from
   the measured height noise of the table points: 3x3 below AUTO_MEDIAN_NOISE_M, else 5x5
   (a 5x5 window costs the slice's corners some sharpness, which the report's method feels).
3. Points to the world frame; only those above the work area (x in [-0.02, 1.02], y in
   [WORK_Y_MIN_M, 0.82]) are kept: y >= 0.165 leaves out the elevated strip (y up to 0.155) and
   the back wall, where no block is spawned (the arm's spawn region starts at y = 0.2).
4. The slice: world z in [z_lo, z_hi]. The report sliced at z = 0.875 with a dictionary keyed by
   z; a band is the same idea without the exact-float key. Default band [0.874, 0.884]: its bottom
   is 4 mm above the table top (2 sigma of the height noise a table point has at depth
   sigma 2 mm, the ray being about 30 degrees below horizontal), its top 4.5 mm below the top of
   the lowest (Z1, 18.5 mm) bodies, so that the slice holds only the side faces the camera sees.
5. Object points: everything between `object_z_min_m` and `object_z_max_m` above the work area
   (side faces, top faces, studs) - what the footprint fit uses.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from ur5_block_sorter import frames, world
from ur5_block_sorter.camera_model import Intrinsics

#: The table region's margin (pixels of an image 1280 wide, scaled with the width).
REGION_MARGIN_PX: int = 24
#: The work area (world.WORK_AREA_*: the one place it is written).
WORK_X_RANGE_M: tuple[float, float] = world.WORK_AREA_X_RANGE_M
WORK_Y_MIN_M, WORK_Y_MAX_M = world.WORK_AREA_Y_RANGE_M
#: Height noise of the table points (m, robust sigma) above which the 5x5 median is used.
AUTO_MEDIAN_NOISE_M: float = 0.002


@dataclass(frozen=True)
class CloudConfig:
    """Parameters of the cloud stage (metres, world z)."""

    slice_z_lo_m: float = world.TABLE_TOP_Z_M + 0.004
    slice_z_hi_m: float = world.TABLE_TOP_Z_M + 0.014
    object_z_min_m: float = world.TABLE_TOP_Z_M + 0.004
    object_z_max_m: float = world.TABLE_TOP_Z_M + 0.06
    median_px: int = -1  # 0 = no de-noising; 3 or 5 = median window of the depth; -1 = auto

    def __post_init__(self) -> None:
        if self.median_px not in (-1, 0, 3, 5):
            raise ValueError(f"median_px must be -1 (auto), 0, 3 or 5, got {self.median_px}")
        if not self.slice_z_lo_m < self.slice_z_hi_m:
            raise ValueError("slice_z_lo_m must be below slice_z_hi_m")


@dataclass
class PreparedCloud:
    """World points of the table region, flattened, with the pixel each came from.

    points_world: (N, 3) metres, world frame; pixels_uv: (N, 2) int (u, v) full-image pixels;
    in_slice / is_object: (N,) bool masks of the slice and of the object points."""

    points_world: np.ndarray
    pixels_uv: np.ndarray
    in_slice: np.ndarray
    is_object: np.ndarray
    median_px: int = 0
    table_noise_m: float = float("nan")
    table_seen_share: float = float("nan")   # see table_seen_share()
    #: the table region (u0, v0, u1, v1) of the image and each of its pixels' de-noising factor
    #: (depth_scale), for who reads the region's rays again (vision.possible_classes)
    region: tuple[int, int, int, int] = (0, 0, 0, 0)
    region_scale: np.ndarray | None = None

    @property
    def slice_points(self) -> np.ndarray:
        return self.points_world[self.in_slice]

    @property
    def object_points(self) -> np.ndarray:
        return self.points_world[self.is_object]


@dataclass(frozen=True)
class Surface:
    """A horizontal rectangle that blocks stand on (world frame, metres): its height and extent."""

    z_m: float
    x_range_m: tuple[float, float]
    y_range_m: tuple[float, float]


#: The table's top (SPEC.md): what the table pipeline's heights are measured from.
TABLE_SURFACE = Surface(world.TABLE_TOP_Z_M, world.TABLE_X_RANGE_M, world.TABLE_Y_RANGE_M)


@functools.lru_cache(maxsize=8)
def box_region(intrinsics: Intrinsics, x_range_m: tuple[float, float], y_range_m: tuple[float, float],
               z_range_m: tuple[float, float], margin_px: int = REGION_MARGIN_PX) -> tuple[int, int, int, int]:
    """(u0, v0, u1, v1), half-open, of the pixels that can see the world box x_range_m x
    y_range_m x z_range_m: the image's bounding box of its corners (SPEC's camera pose, these
    intrinsics), widened by margin_px (at 1280 pixels wide) and clipped to the image."""
    corners = np.array([(x, y, z) for x in x_range_m for y in y_range_m for z in z_range_m])
    uv = intrinsics.project(frames.world_to_camera(corners))
    margin = margin_px * intrinsics.width / 1280.0
    lo, hi = uv.min(axis=0) - margin, uv.max(axis=0) + margin
    w, h = intrinsics.width, intrinsics.height
    return (int(np.clip(np.floor(lo[0]), 0, w)), int(np.clip(np.floor(lo[1]), 0, h)),
            int(np.clip(np.ceil(hi[0]) + 1, 0, w)), int(np.clip(np.ceil(hi[1]) + 1, 0, h)))


@functools.lru_cache(maxsize=8)
def table_region(intrinsics: Intrinsics, top_m: float = 0.06,
                 margin_px: int = REGION_MARGIN_PX) -> tuple[int, int, int, int]:
    """(u0, v0, u1, v1), half-open, of the pixels that can see the work area (WORK_X_RANGE_M x
    WORK_Y_MIN_M..WORK_Y_MAX_M on the table top) or something on it up to `top_m` above it
    (`box_region`, widened by margin_px). Nothing outside it is kept."""
    return box_region(intrinsics, WORK_X_RANGE_M, (WORK_Y_MIN_M, WORK_Y_MAX_M),
                      (world.TABLE_TOP_Z_M, world.TABLE_TOP_Z_M + top_m), margin_px)


def check_cloud(points_cam: np.ndarray, width: int | None = None, height: int | None = None) -> None:
    """ValueError unless `points_cam` is an organised (H, W, 3) float cloud (of the image's size)."""
    if not isinstance(points_cam, np.ndarray) or points_cam.ndim != 3 or points_cam.shape[2] != 3:
        shape = getattr(points_cam, "shape", None)
        raise ValueError(f"the cloud must be organised H x W x 3 (x, y, z), got shape {shape}")
    if width is not None and height is not None and points_cam.shape[:2] != (height, width):
        raise ValueError(f"cloud is {points_cam.shape[1]}x{points_cam.shape[0]} but the image is "
                         f"{width}x{height}: they must be the same size")


def depth_scale(points_cam: np.ndarray, median_px: int) -> np.ndarray:
    """(H, W) float32 factors that move each point along its ray to the median depth of its
    median_px x median_px neighbourhood (1 where median_px is 0); NaN where the point or the
    median has no depth (NaN pixels count as far away, so they never pull a median nearer)."""
    z = points_cam[..., 2].astype(np.float32)
    valid = np.isfinite(z) & (z > 0)
    if median_px == 0:
        return np.where(valid, np.float32(1.0), np.float32(np.nan))
    z_filled = np.where(valid, z, np.float32(100.0))
    z_med = cv2.medianBlur(np.ascontiguousarray(z_filled), median_px)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(valid & (z_med < 50.0), z_med / z, np.float32(np.nan))


def prepare(points_cam: np.ndarray, config: CloudConfig = CloudConfig(),
            intrinsics: Intrinsics | None = None) -> PreparedCloud:
    """The table region of an organised camera-frame cloud, in the world frame, with its masks.
    intrinsics: the camera's, of the cloud's size; None: SPEC's ZED (Intrinsics.zed_left)."""
    check_cloud(points_cam)
    height, width = points_cam.shape[:2]
    if intrinsics is None:
        intrinsics = Intrinsics.zed_left(width, height)
    elif (intrinsics.width, intrinsics.height) != (width, height):
        raise ValueError(f"intrinsics are of a {intrinsics.width}x{intrinsics.height} image but the cloud "
                         f"is {width}x{height}")
    u0, v0, u1, v1 = table_region(intrinsics, config.object_z_max_m - world.TABLE_TOP_Z_M)
    if u1 - u0 < 2 or v1 - v0 < 2:
        raise ValueError(f"the table is not in this camera's view (table region {u0}..{u1} x {v0}..{v1} "
                         f"of a {width}x{height} image): are the intrinsics the camera's?")
    region = points_cam[v0:v1, u0:u1]
    table_noise = table_height_noise(region)
    seen = table_seen_share(region, (u0, v0, u1, v1), intrinsics)
    median_px = config.median_px
    if median_px < 0:
        median_px = 3 if table_noise < AUTO_MEDIAN_NOISE_M else 5
    region_scale = depth_scale(region, median_px)
    scale = region_scale.reshape(-1)
    pts, pix = band_points(region, scale, (u0, v0, u1, v1),
                           min(config.slice_z_lo_m, config.object_z_min_m),
                           max(config.slice_z_hi_m, config.object_z_max_m))
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    in_work = (x >= WORK_X_RANGE_M[0]) & (x <= WORK_X_RANGE_M[1]) & (y >= WORK_Y_MIN_M) & (y <= WORK_Y_MAX_M)
    pts, pix, z = pts[in_work], pix[in_work], z[in_work]
    in_slice = (z >= config.slice_z_lo_m) & (z <= config.slice_z_hi_m)
    is_object = (z >= config.object_z_min_m) & (z <= config.object_z_max_m)
    return PreparedCloud(pts, pix, in_slice, is_object, median_px, table_noise, seen,
                         (u0, v0, u1, v1), region_scale)


def band_points(region_cam: np.ndarray, scale: np.ndarray, region: tuple[int, int, int, int],
                z_lo_m: float, z_hi_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The de-noised world points (N, 3; metres) of a region of the camera-frame cloud whose world
    z lies in [z_lo_m, z_hi_m], and their full-image pixels (N, 2) (u, v). scale: (h * w,) the
    region's `depth_scale`, flattened; region: (u0, v0, u1, v1) of the region in the image."""
    flat = region_cam.reshape(-1, 3)
    # World z first (one row of R; a point moved along its ray scales its camera coordinates,
    # so z_world = scale * (R[2] . p) + t_z) and keep only what can belong to a block: the
    # surface's own points, most of the region, are never de-noised or transformed.
    r = frames.WORLD_R_CAMERA
    with np.errstate(invalid="ignore"):
        z_all = scale * (flat @ r[2].astype(np.float32)) + np.float32(frames.WORLD_P_CAMERA[2])
        keep = np.flatnonzero((z_all >= z_lo_m) & (z_all <= z_hi_m))
    denoised = flat[keep] * scale[keep, None].astype(flat.dtype)
    pts = frames.camera_to_world(denoised.astype(np.float64))
    u0, v0, u1, _ = region
    region_w = u1 - u0
    return pts, np.c_[keep % region_w + u0, keep // region_w + v0]


def table_seen_share(region_cam: np.ndarray, region: tuple[int, int, int, int], intrinsics: Intrinsics,
                     stride: int = 3, surface: Surface = TABLE_SURFACE) -> float:
    """Share of the pixels that look at the surface's top (by default the table's; SPEC.md's
    camera pose, these intrinsics, rays through the top's rectangle; every `stride`-th of
    `region` (u0, v0, u1, v1)) whose point stands on it or on something on it (world z from
    15 mm under the top to 0.3 m over it). A frame of the table shows it nearly everywhere; a
    cloud without depth, or of something else, does not, and an empty slice in it says nothing
    about the table."""
    looks = _pixels_on_surface(intrinsics, region, stride, surface)
    sub = region_cam[::stride, ::stride]
    if not looks.any():
        return 0.0
    pts = sub[looks]
    with np.errstate(invalid="ignore"):
        z = pts.astype(np.float64) @ frames.WORLD_R_CAMERA[2] + frames.WORLD_P_CAMERA[2] - surface.z_m
    return float(np.mean((z > -0.015) & (z < 0.3)))


@functools.lru_cache(maxsize=4)
def _pixels_on_surface(intrinsics: Intrinsics, region: tuple[int, int, int, int], stride: int,
                       surface: Surface) -> np.ndarray:
    """(h, w) bool over the region's every `stride`-th pixel: its ray meets the surface's top."""
    u0, v0, u1, v1 = region
    u = (np.arange(u0, u1, stride) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(v0, v1, stride) - intrinsics.cy) / intrinsics.fy
    uu, vv = np.meshgrid(u, v)
    rays = np.stack([uu, vv, np.ones_like(uu)], axis=-1) @ frames.WORLD_R_CAMERA.T
    origin = frames.WORLD_P_CAMERA
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (surface.z_m - origin[2]) / rays[..., 2]
    x, y = origin[0] + t * rays[..., 0], origin[1] + t * rays[..., 1]
    return (t > 0) & (x >= surface.x_range_m[0]) & (x <= surface.x_range_m[1]) \
        & (y >= surface.y_range_m[0]) & (y <= surface.y_range_m[1])


def table_height_noise(region_cam: np.ndarray, stride: int = 3) -> float:
    """Robust standard deviation (metres) of the world height of the table points of a region of
    the raw cloud (every `stride`-th pixel; points within 15 mm of the table top; 1.4826 MAD)."""
    sub = region_cam[::stride, ::stride].reshape(-1, 3)
    # world z alone: one row of R (the other two are not needed here)
    with np.errstate(invalid="ignore"):
        z = sub.astype(np.float64) @ frames.WORLD_R_CAMERA[2] + frames.WORLD_P_CAMERA[2] - world.TABLE_TOP_Z_M
    z = z[np.abs(z) < 0.015]   # NaN compares False: pixels without depth drop out here
    if len(z) < 50:
        return float("nan")
    return float(1.4826 * np.median(np.abs(z - np.median(z))))
