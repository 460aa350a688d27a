"""Vision of the elevated strip: which block stands in each class's slot, its class and pose.

The strip (SPEC.md: 1 x 0.15 x 0.15 m centred at (0.5, 0.08, 0.95), top at z = 1.025) holds
class k's slot at world (x = (k + 0.5)/11, y = 0.075), yaw pi/2 (long side along world y). One
frame (image + organised cloud) is read the way the table pipeline reads the table:
1. The strip region of the image: the pixels that see the strip's top or up to
   `object_z_max_m - table top` above it (cloud.box_region), de-noised as the table's are
   (cloud.depth_scale; the median window chosen, as cloud.prepare does, from the height noise
   of the table's own points, so that both requests de-noise one frame alike).
2. The object points: world z in the table pipeline's band (CloudConfig), lifted by the
   strip's height above the table (STRIP_LIFT_M), inside the strip's top widened by
   STRIP_MARGIN_M (a block may overhang an edge); on the back wall's side only up to
   BACK_MARGIN_M, so that the wall (its face at y = -0.02) stays out.
3. Every point is lowered by STRIP_LIFT_M: a block on the strip then stands as one on the
   table, and every height the table's functions measure from the table top (footprint_fit's
   side band, top_shape's stud level, pipeline.ClusterInfo's height check) reads it unchanged.
   The camera is lowered alike where the pose is refined along its rays.
4. DBSCAN (the pipeline's object_clusters), the pieces of one block on a slot joined
   (merge_slot_fragments); each cluster measured by the pipeline
   (VisionPipeline.measure_cluster): the class of the detector's box whose quadrilateral, on the
   strip's slice plane, holds the cluster's centre, checked against the points (footprint,
   height, top), else every class whose footprint, height and top fit the points.
5. Each block goes to the slot nearest its centre when within SLOT_CAPTURE_M of it (a block
   between two slots is on neither), the nearer block first; the others are `off_slot`, never
   dropped. Offsets are from the nearest slot: metres (xy) and radians (yaw, modulo the class's
   symmetry).
No rospy here: ros.vision_server serves it as vision/strip.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Sequence

import cv2
import numpy as np

from ur5_block_sorter import block_classes, frames, world
from ur5_block_sorter.camera_model import Intrinsics
from ur5_block_sorter.vision import cloud as cloud_mod
from ur5_block_sorter.vision import clustering, footprint_fit, fusion, pipeline, top_shape, vertices

#: The strip top's height above the table top (m): the points are lowered by it (step 3).
STRIP_LIFT_M: float = world.STRIP_TOP_Z_M - world.TABLE_TOP_Z_M
_HALF_X_M, _HALF_Y_M = world.STRIP_SIZE_M[0] / 2, world.STRIP_SIZE_M[1] / 2
#: The strip's top as a surface (world x 0 .. 1, y 0.005 .. 0.155 at z = 1.025).
STRIP_SURFACE = cloud_mod.Surface(world.STRIP_TOP_Z_M,
                                  (world.STRIP_CENTRE_M[0] - _HALF_X_M, world.STRIP_CENTRE_M[0] + _HALF_X_M),
                                  (world.STRIP_CENTRE_M[1] - _HALF_Y_M, world.STRIP_CENTRE_M[1] + _HALF_Y_M))
#: Points up to this far outside the strip's top (xy, m) are kept: a knocked block may overhang.
STRIP_MARGIN_M: float = 0.02
#: ... but on the back wall's side only this far: the wall's face (y = -0.02) is 25 mm behind
#: the strip's back edge and stands above it; its points must not make a cluster.
BACK_MARGIN_M: float = 0.01
#: A block is on a slot when its centre lies within this of the slot's centre (xy, m): three
#: times the placement tolerance a client checks (1 cm), under half the slots' pitch (45 mm),
#: so that a block half-way between two slots is on neither and is reported off the slots.
SLOT_CAPTURE_M: float = 0.03
#: fits_slot: the share of a block's points that must lie within its footprint at the slot's
#: pose grown by FITS_SLOT_GROWTH_M (m; under the 1 cm placement tolerance, for the cloud's noise).
FITS_SLOT_SHARE: float = 0.98
FITS_SLOT_GROWTH_M: float = 0.009
#: Pieces of one block on a slot join when together they span at most this times the slot's
#: class's length (a whole block's cloud, its lower sides and the noise, spans up to 1.3 times).
FRAGMENT_SPAN: float = 1.4
#: A strip is read only from a cloud that shows it: at least this share of the pixels that look
#: at the strip's top must see it or something on it (cloud.table_seen_share of the strip).
MIN_STRIP_SEEN_SHARE: float = 0.5
#: The slot's yaw (rad): long side along world y.
SLOT_YAW_RAD: float = math.pi / 2
#: The slot's own class explains a cluster (`_slot_class_fits`) when at least this share of its
#: points lie within footprint_fit.INLIER_M of the class's rectangle and their RMS residual is
#: at most SLOT_FIT_MAX_RMS_M (metres; the table's plausible fit asks for the same RMS).
SLOT_FIT_MIN_INSIDE: float = 0.95
SLOT_FIT_MAX_RMS_M: float = 0.0025


@dataclass(frozen=True)
class StripBlock:
    """A block seen on the strip. World frame, metres, radians.

    class_name: the class read ("" when no class fits the points: a tilted block, two touching);
    possible_classes: class_name first, then every other class the points fit (more than one:
    the class is not sure); position_m: the footprint's centre, z at its resting height above
    the strip's top (class_name's body centre; half the cluster's height without a class);
    yaw_rad: of the long side about world z, in [-pi/2, pi/2); fit_rms_m: RMS residual of the
    footprint fit (NaN without a class); confidence: the detector's in class_name (0 when the
    cloud alone named it); rule: "box" (the detector's class, checked against the points),
    "geometry" (the only class that fits), "slot_class" (the slot's own class explains the
    points: see strip._class_of), "unsure" (several fit), "unknown" (none);
    nearest_slot: the slot (class index) nearest the centre; offset_m / offset_rad: from that
    slot's centre (xy) and yaw (modulo the class's symmetry; pi without a class); fits_slot:
    the slot's class is among the possible ones and the points lie within its footprint at the
    slot's pose (fits_slot()): the camera sees nothing that puts the block off its slot."""

    class_name: str
    possible_classes: tuple[str, ...]
    position_m: tuple[float, float, float]
    yaw_rad: float
    fit_rms_m: float
    confidence: float
    rule: str
    nearest_slot: int
    offset_m: float
    offset_rad: float
    fits_slot: bool = False


@dataclass
class StripResult:
    """slots: per slot (class order) the block on it, or None for an empty slot; off_slot: the
    blocks on the strip on no slot; strip_seen_share: see MIN_STRIP_SEEN_SHARE."""

    slots: list[StripBlock | None]
    off_slot: list[StripBlock]
    strip_seen_share: float
    timings_ms: dict[str, float] = field(default_factory=dict)


@dataclass
class StripPoints:
    """The strip's object points, lowered by STRIP_LIFT_M (world x, y; z as on the table), which
    of them lie in the slice band, the strip region of the image and how much of the strip the
    cloud shows."""

    points: np.ndarray
    in_slice: np.ndarray
    region: tuple[int, int, int, int]
    seen_share: float
    table_noise_m: float


def slot_centre_xy(k: int) -> np.ndarray:
    """World (x, y) of slot k's centre (metres)."""
    x, y, _ = block_classes.BLOCK_CLASSES[k].slot_position_m()
    return np.array([x, y])


def strip_region(intrinsics: Intrinsics, config: cloud_mod.CloudConfig) -> tuple[int, int, int, int]:
    """(u0, v0, u1, v1) of the pixels that can see the strip's top, widened by the margins, or
    what stands on it up to the object band's top."""
    s = STRIP_SURFACE
    top = config.object_z_max_m + STRIP_LIFT_M
    return cloud_mod.box_region(intrinsics, (s.x_range_m[0] - STRIP_MARGIN_M, s.x_range_m[1] + STRIP_MARGIN_M),
                                (s.y_range_m[0] - BACK_MARGIN_M, s.y_range_m[1] + STRIP_MARGIN_M),
                                (s.z_m, top))


def _median_px(points_cam: np.ndarray, intrinsics: Intrinsics, config: cloud_mod.CloudConfig
               ) -> tuple[int, float]:
    """(median window, the table points' height noise in m): the window cloud.prepare would
    choose for this frame."""
    u0, v0, u1, v1 = cloud_mod.table_region(intrinsics, config.object_z_max_m - world.TABLE_TOP_Z_M)
    noise = cloud_mod.table_height_noise(points_cam[v0:v1, u0:u1])
    if config.median_px >= 0:
        return config.median_px, noise
    return (3 if noise < cloud_mod.AUTO_MEDIAN_NOISE_M else 5), noise


def strip_points(points_cam: np.ndarray, intrinsics: Intrinsics,
                 config: cloud_mod.CloudConfig = cloud_mod.CloudConfig()) -> StripPoints:
    """Steps 1-3 of the module doc on an organised camera-frame cloud (H, W, 3; metres)."""
    u0, v0, u1, v1 = region = strip_region(intrinsics, config)
    if u1 - u0 < 2 or v1 - v0 < 2:
        raise ValueError(f"the strip is not in this camera's view (strip region {u0}..{u1} x {v0}..{v1})")
    cam = points_cam[v0:v1, u0:u1]
    seen = cloud_mod.table_seen_share(cam, region, intrinsics, surface=STRIP_SURFACE)
    median_px, noise = _median_px(points_cam, intrinsics, config)
    scale = cloud_mod.depth_scale(cam, median_px).reshape(-1)
    lo = min(config.slice_z_lo_m, config.object_z_min_m) + STRIP_LIFT_M
    hi = max(config.slice_z_hi_m, config.object_z_max_m) + STRIP_LIFT_M
    pts, _ = cloud_mod.band_points(cam, scale, region, lo, hi)
    s = STRIP_SURFACE
    x, y = pts[:, 0], pts[:, 1]
    keep = ((x >= s.x_range_m[0] - STRIP_MARGIN_M) & (x <= s.x_range_m[1] + STRIP_MARGIN_M)
            & (y >= s.y_range_m[0] - BACK_MARGIN_M) & (y <= s.y_range_m[1] + STRIP_MARGIN_M))
    pts = pts[keep]
    pts[:, 2] -= STRIP_LIFT_M
    z = pts[:, 2]
    is_object = (z >= config.object_z_min_m) & (z <= config.object_z_max_m)
    in_slice = (z >= config.slice_z_lo_m) & (z <= config.slice_z_hi_m)
    return StripPoints(pts[is_object], in_slice[is_object], region, seen, noise)


def check_strip_seen(share: float) -> None:
    """ValueError unless the cloud shows enough of the strip to say what stands on it."""
    if not share >= MIN_STRIP_SEEN_SHARE:
        raise ValueError(f"the cloud shows too little of the strip ({share:.0%} of the pixels that look at "
                         f"the strip's top, at least {MIN_STRIP_SEEN_SHARE:.0%} expected): not saying what "
                         "stands on it from such a cloud")


def cluster_infos(strip: StripPoints, cfg: pipeline.PipelineConfig) -> list[pipeline.ClusterInfo]:
    """The strip's clusters (the pipeline's object clustering), measured as the pipeline's are."""
    over_tol = (pipeline.OVER_TOL_LOW_NOISE_M if strip.table_noise_m < cloud_mod.AUTO_MEDIAN_NOISE_M
                else None)
    infos = []
    for idx in merge_slot_fragments(strip.points, clustering.cluster_xy(strip.points, cfg.object_clusters)):
        pts = strip.points[idx]
        spts = pts[strip.in_slice[idx]]
        infos.append(pipeline.ClusterInfo(pts, spts, pipeline.vertex_estimate(spts, cfg.line_tol_m),
                                          pts[:, :2].mean(axis=0), over_tol_m=over_tol))
    return infos


def merge_slot_fragments(points: np.ndarray, clusters: list[np.ndarray]) -> list[np.ndarray]:
    """Clusters (index arrays into points) with the pieces of one block joined: clusters whose
    centres lie within half the slots' pitch of the same slot's centre and whose points
    together span at most FRAGMENT_SPAN times that slot's class's length. A block's own studs
    can hide the middle of its top from the camera (an X2-Y2-Z2-FILLET turned with its slope
    away splits in two, their centres 25-30 mm from the slot's); two blocks cannot both stand
    within half a pitch of one slot."""
    half_pitch = 0.5 / len(block_classes.CLASS_NAMES)
    by_slot: dict[int, list[int]] = {}
    for i, idx in enumerate(clusters):
        centre = points[idx, :2].mean(axis=0)
        d = [float(np.hypot(*(centre - slot_centre_xy(k)))) for k in range(len(block_classes.CLASS_NAMES))]
        k = int(np.argmin(d))
        if d[k] <= half_pitch:
            by_slot.setdefault(k, []).append(i)
    merged, dropped = [], set()
    for slot, members in by_slot.items():
        if len(members) < 2:
            continue
        idx = np.concatenate([clusters[i] for i in members])
        (_, _), (w, h), _ = cv2.minAreaRect(points[idx, :2].astype(np.float32))
        if max(w, h) <= FRAGMENT_SPAN * block_classes.BLOCK_CLASSES[slot].length_m:
            merged.append(idx)
            dropped.update(members)
    out = [c for i, c in enumerate(clusters) if i not in dropped] + merged
    out.sort(key=lambda c: -c.size)
    return out


def _links(infos: Sequence[pipeline.ClusterInfo], detections: Sequence, points_cam: np.ndarray,
           intrinsics: Intrinsics, cfg: pipeline.PipelineConfig) -> list[fusion.Link]:
    """Each cluster's box (fusion.link_blocks), the boxes taken to the strip's slice plane."""
    z_plane = (cfg.cloud.slice_z_lo_m + cfg.cloud.slice_z_hi_m) / 2 + STRIP_LIFT_M
    quads = [fusion.box_quad_world(d.box_xyxy, points_cam, z_plane, intrinsics) for d in detections]
    return fusion.link_blocks([info.reference_xy for info in infos], quads)


def _slot_class_fits(info: pipeline.ClusterInfo, slot: int) -> fusion.Candidate | None:
    """The candidate of slot `slot`'s own class fitted from the slot's pose, when the points lie
    inside its rectangle (SLOT_FIT_MIN_INSIDE, at most FAR_OUTSIDE_MIN_POINTS far outside, RMS
    under SLOT_FIT_MAX_RMS_M) at its height and with its top; else None. On the strip a
    neighbour hides a block's lower sides and a block's own studs its far half (the last slot's
    X2-Y2-Z2-FILLET beside an X2-Y2-Z2 shows 27 of its 63 mm), which the table's rules read as
    a smaller class; extents are not asked for here."""
    cls = block_classes.BLOCK_CLASSES[slot]
    if not info.stands_at_height_of(cls):
        return None
    centre = slot_centre_xy(slot)
    fit = footprint_fit.fit_footprint(info.points, cls.length_m, cls.width_m, footprint_fit.side_band_height_m(cls),
                                      extra_inits=[(float(centre[0]), float(centre[1]), SLOT_YAW_RAD)])
    if (fit.inside_share < SLOT_FIT_MIN_INSIDE or fit.far_outside > pipeline.FAR_OUTSIDE_MIN_POINTS
            or fit.rms_m > SLOT_FIT_MAX_RMS_M
            or not top_shape.top_matches(info.points, fit.centre_xy, fit.yaw_rad, cls)):
        return None
    yaw = fit.yaw_rad
    if cls.nx == cls.ny and cls.top != "STUDS":   # as the table's measure: the slope's axis
        yaw = top_shape.slope_yaw_rad(info.points, fit.centre_xy, fit.yaw_rad, cls)
    return fusion.Candidate(-1, fusion.Link(None, "no_box"), cls.name, 0.0, fit.centre_xy, yaw,
                            False, False, float(info.points[:, 0].min()))


def _nearest_slot(centre_xy: np.ndarray) -> int | None:
    """The slot whose centre lies within SLOT_CAPTURE_M of the point, else None."""
    d = [float(np.hypot(*(centre_xy - slot_centre_xy(k)))) for k in range(len(block_classes.CLASS_NAMES))]
    k = int(np.argmin(d))
    return k if d[k] <= SLOT_CAPTURE_M else None


def _class_of(pipe: pipeline.VisionPipeline, k: int, info: pipeline.ClusterInfo, link: fusion.Link,
              detections: Sequence) -> tuple[fusion.Candidate | None, tuple[str, ...], str]:
    """(the candidate of the class read, or None; possible classes; rule), in this order: on a
    slot, where the box says another class than the slot's, the slot's own class when its
    rectangle explains the points ("slot_class", the box's class second among the possible);
    the box's class when the points match it in full, or plausibly among the classes that fit
    ("box"); the only class that fits ("geometry"); the slot's own class when its rectangle
    explains the points (`_slot_class_fits`; "slot_class"); of several classes that fit, those
    that fit in full first, in class order ("unsure"); none ("unknown"). The possible classes
    hold the read class first, then every other class that fits."""
    cand = pipe.measure_cluster(k, info, link, detections)
    slot = _nearest_slot(info.reference_xy)
    if (slot is not None and cand.class_name is not None and cand.class_name != block_classes.CLASS_NAMES[slot]):
        # A box of another class than the slot's: on the strip a larger rectangle holds the
        # points of a smaller block whose far sides the camera does not see (an
        # X1-Y2-Z2-CHAMFER turned with its slope away read as an X1-Y3-Z2-FILLET, its centre
        # 16 mm off). Where the slot's own class explains the points in full, it is that class.
        own = _slot_class_fits(info, slot)
        if own is not None:
            return own, (own.class_name, cand.class_name), "slot_class"
    if cand.class_name is not None and cand.centre_xy is not None and cand.sides_ok:
        return cand, (cand.class_name,), "box"
    fitting = pipe.classes_fitting(cand, info)
    boxed = [t for t in fitting if t.class_name == cand.class_name]
    ranked = boxed + [t for t in fitting if t.sides_ok and t not in boxed] \
        + [t for t in fitting if not t.sides_ok and t not in boxed]
    names = tuple(t.class_name for t in ranked)
    if boxed or len(ranked) == 1:
        return ranked[0], names, "box" if boxed else "geometry"
    own = None if slot is None else _slot_class_fits(info, slot)
    if own is not None:
        return own, (own.class_name,) + tuple(n for n in names if n != own.class_name), "slot_class"
    if ranked:
        return ranked[0], names, "unsure"
    return None, (), "unknown"


def _pose(pipe: pipeline.VisionPipeline, info: pipeline.ClusterInfo, cls: block_classes.BlockClass,
          cand: fusion.Candidate) -> tuple[np.ndarray, float, float]:
    """(centre xy, yaw in [-pi/2, pi/2), fit RMS m) of a measured cluster: the candidate's plain
    fit, refined along the camera's rays (the camera lowered with the points, step 3) when the
    pipeline refines the table's poses; the RMS of the class's plain footprint fit."""
    band = footprint_fit.side_band_height_m(cls)
    centre, yaw = np.asarray(cand.centre_xy, float), float(cand.yaw_rad)
    if pipe.config.ray_refine:
        camera = frames.WORLD_P_CAMERA - np.array([0.0, 0.0, STRIP_LIFT_M])
        centre, yaw = footprint_fit.refine_along_rays(info.points, cls.length_m, cls.width_m, band,
                                                      centre, yaw, camera)
    rms = footprint_fit.fit_footprint(info.points, cls.length_m, cls.width_m, band).rms_m
    return centre, vertices.wrap_half_pi(yaw), rms


def _unknown_pose(info: pipeline.ClusterInfo) -> tuple[np.ndarray, float]:
    """(centre xy, yaw) of a cluster no class fits: its minimum-area rectangle's centre and the
    direction of the rectangle's longer side."""
    (cx, cy), (w, h), angle = cv2.minAreaRect(info.points[:, :2].astype(np.float32))
    yaw = math.radians(angle) + (math.pi / 2 if h > w else 0.0)
    return np.array([cx, cy]), vertices.wrap_half_pi(yaw)


def _offsets(centre_xy: np.ndarray, yaw_rad: float, symmetry_rad: float) -> tuple[int, float, float]:
    """(nearest slot, distance from its centre m, yaw from the slot's modulo the symmetry rad)."""
    d = [float(np.hypot(*(centre_xy - slot_centre_xy(k)))) for k in range(len(block_classes.CLASS_NAMES))]
    k = int(np.argmin(d))
    return k, d[k], block_classes.yaw_error_rad(yaw_rad, SLOT_YAW_RAD, symmetry_rad)


def fits_slot(points: np.ndarray, slot: int) -> bool:
    """True when the points (N, 3: world x, y first) could all belong to slot `slot`'s class
    standing in the slot within the placement tolerance: FITS_SLOT_SHARE of them inside its
    footprint at the slot's centre and yaw grown by FITS_SLOT_GROWTH_M, and spanning at least
    half its length and width (a fragment says nothing). A footprint fit of a block whose far
    end the camera does not see (the rounded end of an X1-Y3-Z2-FILLET facing it, the slice
    cutting under the slope) slides its rectangle into the unseen part and reads 16 mm off;
    its points alone put it in its slot."""
    cls = block_classes.BLOCK_CLASSES[slot]
    d = np.asarray(points, float)[:, :2] - slot_centre_xy(slot)
    if len(d) == 0:
        return False
    along = d @ np.array([math.cos(SLOT_YAW_RAD), math.sin(SLOT_YAW_RAD)])
    across = d @ np.array([-math.sin(SLOT_YAW_RAD), math.cos(SLOT_YAW_RAD)])
    inside = ((np.abs(along) <= cls.length_m / 2 + FITS_SLOT_GROWTH_M)
              & (np.abs(across) <= cls.width_m / 2 + FITS_SLOT_GROWTH_M))
    spans = (np.ptp(along) >= 0.5 * cls.length_m) and (np.ptp(across) >= 0.5 * cls.width_m)
    return bool(spans and inside.mean() >= FITS_SLOT_SHARE)


def read_block(pipe: pipeline.VisionPipeline, k: int, info: pipeline.ClusterInfo, link: fusion.Link,
               detections: Sequence) -> StripBlock:
    """One cluster of the strip as a StripBlock (its class, pose and offsets)."""
    cand, names, rule = _class_of(pipe, k, info, link, detections)
    if cand is None:
        centre, yaw = _unknown_pose(info)
        z = world.STRIP_TOP_Z_M + 0.5 * (info.top_z_m - world.TABLE_TOP_Z_M)
        slot, off_m, off_rad = _offsets(centre, yaw, math.pi)
        return StripBlock("", (), (float(centre[0]), float(centre[1]), float(z)), yaw, math.nan, 0.0,
                          rule, slot, off_m, off_rad)
    cls = block_classes.block_class(cand.class_name)
    centre, yaw, rms = _pose(pipe, info, cls, cand)
    slot, off_m, off_rad = _offsets(centre, yaw, cls.yaw_symmetry_rad)
    confidence = float(cand.confidence) if rule == "box" else 0.0   # else named by the cloud alone
    fits = block_classes.CLASS_NAMES[slot] in names and fits_slot(info.points, slot)
    # z: the class's body centre resting on the strip's top
    return StripBlock(cls.name, names, (float(centre[0]), float(centre[1]), world.STRIP_TOP_Z_M + cls.height_m / 2),
                      yaw, rms, confidence, rule, slot, off_m, off_rad, fits)


def assign_slots(blocks: Sequence[StripBlock]) -> tuple[list[StripBlock | None], list[StripBlock]]:
    """(per slot the block on it or None, the blocks on no slot): each block to its nearest slot
    when within SLOT_CAPTURE_M of its centre, nearer blocks first; the rest off the slots."""
    slots: list[StripBlock | None] = [None] * len(block_classes.CLASS_NAMES)
    off = []
    for block in sorted(blocks, key=lambda b: b.offset_m):
        if block.offset_m <= SLOT_CAPTURE_M and slots[block.nearest_slot] is None:
            slots[block.nearest_slot] = block
        else:
            off.append(block)
    off.sort(key=lambda b: b.position_m[0])
    return slots, off


def read_strip(pipe: pipeline.VisionPipeline, image_rgb: np.ndarray, points_cam: np.ndarray,
               intrinsics: Intrinsics, detection: pipeline.DetectionJob | None = None) -> StripResult:
    """What stands on the strip in one frame. image_rgb: uint8 (H, W, 3); points_cam: (H, W, 3)
    camera optical frame, metres, NaN where nothing; intrinsics: the image's camera; detection:
    the pipeline's detector already started on this very image, or None to start it here.
    ValueError on a bad frame or one that shows too little of the strip."""
    pipeline.check_frame(image_rgb, points_cam, intrinsics, detection)
    t0 = time.perf_counter()
    future = (detection or pipe.start_detection(image_rgb)).future
    strip = strip_points(points_cam, intrinsics, pipe.config.cloud)
    check_strip_seen(strip.seen_share)
    infos = cluster_infos(strip, pipe.config)
    t1 = time.perf_counter()
    detections = list(future.result())
    t2 = time.perf_counter()
    links = _links(infos, detections, points_cam, intrinsics, pipe.config)
    blocks = [read_block(pipe, k, info, link, detections) for k, (info, link) in enumerate(zip(infos, links))]
    slots, off = assign_slots(blocks)
    t3 = time.perf_counter()
    return StripResult(slots, off, strip.seen_share,
                       {"cloud_ms": 1e3 * (t1 - t0), "detector_wait_ms": 1e3 * (t2 - t1),
                        "blocks_ms": 1e3 * (t3 - t2), "total_ms": 1e3 * (t3 - t0)})
