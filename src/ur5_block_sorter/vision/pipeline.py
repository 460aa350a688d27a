"""One vision request: image + organised cloud -> the well-detected blocks (report section 1).

The detector runs in its own thread while the cloud is processed (the report threaded it: the
cloud takes about twice the detector's time). Two estimators, same clustering/fusion rules:
- "report": DBSCAN of the slice, the vertex method of `vertices` (centre = midpoint of AB, yaw
  of the longest side), the special case of a single visible side;
- "fit" (default): DBSCAN of all the points above the table (side faces, tops, studs), the
  class's footprint fitted to all of them (`footprint_fit`); its pose needs no special case for a
  single visible side (the top face shows the other dimension), so a well-fitted block whose
  points span its class's size is well detected whichever sides the camera sees. Its class
  must match the cluster's height and, where classes share footprint and height, the shape
  of its top (`top_shape`); a box whose class fails only there names the block by the one
  sibling class (same footprint and height) whose top the points show.
No rospy here: `scripts/vision_node` wires it.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import math
import time
from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np

from ur5_block_sorter import block_classes, frames, world
from ur5_block_sorter.camera_model import Intrinsics
from ur5_block_sorter.vision import cloud as cloud_mod
from ur5_block_sorter.vision import clustering, footprint_fit, fusion, held_back, possible_classes, top_shape, vertices

METHODS: tuple[str, ...] = ("fit", "report")
#: The 95th percentile of a cluster's z minus (table + the class's top of studs) must lie in this
#: range (metres). A block's highest points are its stud tops (every class has studs), so a Z1
#: block's (38 mm) stand at a Z2 body's height and 19 mm below a Z2 block's (57 mm); the body's
#: own top is what the grasp and the placement use (the class's body height).
HEIGHT_TOL_M: tuple[float, float] = (-0.008, 0.008)
#: A plausible fit (special case 3) shows at least this share of its class's length.
PLAUSIBLE_MIN_LENGTH_SHARE: float = 0.6
#: Footprint fit, low depth noise (the table's measured height noise below
#: cloud.AUTO_MEDIAN_NOISE_M): the inliers may exceed the class's length or width by at most
#: this (metres); a shorter extent keeps the general tolerance (a far end can be hidden). On 25
#: rendered scenes at depth noise 2 mm no rightly classified block exceeded its class by more
#: than 3.6 mm, while four of six blocks the detector called by a smaller class (a hidden
#: sloped part: an X2-Y2-Z2-FILLET called X1-Y2-Z2) exceeded it by 5.3-8.2 mm. At 7 mm of noise
#: both reach 8 mm, and the general tolerance applies.
OVER_TOL_LOW_NOISE_M: float = 0.005
#: ... and at most this many of its points (or this share of them) may lie more than
#: footprint_fit.FAR_OUTSIDE_M outside the class's rectangle: the visible side faces of a part
#: hidden from above (the low end of a FILLET) are not noise. On the same scenes no rightly
#: classified block had any such point at 2 mm of noise (up to 3 % at 7 mm).
FAR_OUTSIDE_MIN_POINTS: int = 4
FAR_OUTSIDE_MAX_SHARE: float = 0.01
#: An empty table is said only of a cloud that shows the table: at least this share of the pixels
#: that look at the table top with a point on it or on something on it (cloud.table_seen_share;
#: 0.998 in rendered frames, empty or full, at 7 mm of noise); and only of an image that is not
#: one flat colour.
MIN_TABLE_SEEN_SHARE: float = 0.5


class UntrustedFrame(ValueError):
    """The frame cannot say the table is empty (a cloud without the table, a blank image)."""


def check_empty_table_frame(image_rgb: np.ndarray, prepared: cloud_mod.PreparedCloud) -> None:
    """UntrustedFrame, with the reason, unless the frame may say that the table is empty."""
    if not prepared.table_seen_share >= MIN_TABLE_SEEN_SHARE:
        raise UntrustedFrame(
            f"the cloud shows no block and too little of the table ({prepared.table_seen_share:.0%} of "
            f"the pixels that look at the table top, at least {MIN_TABLE_SEEN_SHARE:.0%} expected): "
            "not saying the table is empty on such a cloud")
    if int(image_rgb.max()) == int(image_rgb.min()):
        raise UntrustedFrame(f"the image is one flat colour ({int(image_rgb.min())}): not saying the "
                             "table is empty on such an image")


class DetectorLike(Protocol):
    def predict(self, image_rgb: np.ndarray) -> list: ...


@dataclass(frozen=True)
class PipelineConfig:
    """The estimator ("fit" or "report") and the parameters of every stage."""

    method: str = "fit"
    cloud: cloud_mod.CloudConfig = cloud_mod.CloudConfig()
    clusters: clustering.ClusterConfig = clustering.ClusterConfig()
    #: the footprint fit clusters all object points: a block has hundreds, so small clusters
    #: (edge artefacts of the depth median at 7 mm noise) are dropped from 40 points down.
    object_clusters: clustering.ClusterConfig = clustering.ClusterConfig(min_points=40)
    fusion: fusion.FusionConfig = fusion.FusionConfig()
    line_tol_m: float = 0.006
    min_accuracy: float = 0.8  # report method: least vertex "accuracy" of a well-detected block
    #: footprint fit: the top's shape (which ends are low, `top_shape`) is a dimension of the
    #: class too, for the classes that share footprint and height with another class
    top_shape_check: bool = True
    #: footprint fit: a box under the report's threshold, down to this confidence, is returned
    #: beside the well-detected blocks when the cloud confirms its class alone (see
    #: `_cloud_confirmed`); None turns the rule off (the report's method never uses it).
    cloud_confirm_min_confidence: float | None = 0.25
    #: each returned block's possible classes (`possible_classes`: the classes its cloud cannot
    #: rule out); None: not computed (BlockEstimate.possible_classes holds the class alone)
    possible: possible_classes.PossibleConfig | None = possible_classes.PossibleConfig()
    #: footprint fit: each returned block's pose refined along the camera's rays
    #: (`footprint_fit.refine_along_rays`; the camera at SPEC's pose, frames.WORLD_P_CAMERA)
    ray_refine: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; choose one of {', '.join(METHODS)}")
        c = self.cloud_confirm_min_confidence
        if c is not None and not 0.0 <= c <= self.fusion.confidence_threshold:
            raise ValueError(f"cloud_confirm_min_confidence = {c!r:.40} is out of range; allowed 0 .. "
                             f"{self.fusion.confidence_threshold} (the report's threshold) or None")


@dataclass(frozen=True)
class BlockEstimate:
    """A block returned to the manipulator: world frame, metres, radians (yaw of the long side
    about world z, in [-pi/2, pi/2)); position = body centre, z from the class name."""

    class_name: str
    position_m: tuple[float, float, float]
    yaw_rad: float
    confidence: float
    rule: str
    #: the classes the block's cloud cannot rule out (`possible_classes`), class_name first: a
    #: block of more than one may be of any of them (a far block whose sloped end faces away)
    possible_classes: tuple[str, ...] = ()


@dataclass
class ClusterInfo:
    """What was measured on one cluster (for the debug image and the tests)."""

    points: np.ndarray                         # (N, 3) world points of the cluster
    slice_points: np.ndarray                   # (M, 3) its slice points
    vertex: vertices.VertexEstimate | None
    reference_xy: np.ndarray                   # the zed centre used for the box test
    candidate: fusion.Candidate | None = None
    over_tol_m: float | None = None            # footprint fit: the most the inliers may exceed
    #                                            the class's sides (None: the side tolerance)

    @functools.cached_property
    def top_z_m(self) -> float:
        """The cluster's top: the 95th percentile of its world z (metres; the stud tops)."""
        return float(np.percentile(self.points[:, 2], 95))

    def stands_at_height_of(self, cls: block_classes.BlockClass) -> bool:
        """Whether the cluster's top stands at the class's top of studs (within HEIGHT_TOL_M)."""
        top = self.top_z_m - world.TABLE_TOP_Z_M - cls.top_of_studs_m
        return HEIGHT_TOL_M[0] <= top <= HEIGHT_TOL_M[1]


@dataclass
class VisionResult:
    """Blocks returned, finished flag (no block in the slice), and what led to them."""

    blocks: list[BlockEstimate]
    finished: bool
    rule: str
    detections: list
    clusters: list[ClusterInfo] = field(default_factory=list)
    quads: list[np.ndarray | None] = field(default_factory=list)  # None: box above the horizon
    timings_ms: dict[str, float] = field(default_factory=dict)
    prepared: cloud_mod.PreparedCloud | None = None
    notes: list[str] = field(default_factory=list)   # per cluster: why it was not returned
    #                                                  ("" when it was; vision.held_back)

    def objects(self) -> list[TableObject]:
        """Everything the cloud shows on the table, returned or not: one per cluster."""
        out = []
        for k, info in enumerate(self.clusters):
            pts = info.points if len(info.points) else info.slice_points
            if not len(pts):
                continue
            centre = pts[:, :2].mean(axis=0)
            radius = float(np.max(np.linalg.norm(pts[:, :2] - centre, axis=1)))
            note = self.notes[k] if k < len(self.notes) else ""
            out.append(TableObject((float(centre[0]), float(centre[1]), float(pts[:, 2].max())), radius, note))
        return out


@dataclass(frozen=True)
class TableObject:
    """Something on the table: the centre of its points (world x, y; z = its highest point) and
    the radius around it (xy) that holds them, metres, and why vision did not return it. A
    client keeps clear of it."""

    centre_m: tuple[float, float, float]
    radius_m: float
    note: str = ""        # why vision did not return it ("" when it did; vision.held_back)


def _merged(possible: Sequence[str], alternatives: Sequence[str]) -> tuple[str, ...]:
    """The possible classes (the returned one first) with the alternatives a rule found, in
    class order after the first."""
    rest = set(possible[1:]) | (set(alternatives) - {possible[0]})
    return (possible[0],) + tuple(n for n in block_classes.CLASS_NAMES if n in rest)


def _with_possible(block: BlockEstimate, alternatives: Sequence[str],
                   poses: Sequence[tuple[str, "possible_classes.Pose | None"]]) -> BlockEstimate:
    """`block` with its possible classes (`possible_classes.possible_poses` merged with the
    rule's alternatives). A square block (yaw known modulo a quarter turn) that may be a
    longer block of its width and height (block_classes.longest_alike) gets, of its equal yaws,
    the one along that block's length: grasped there, the pads close across its width
    whichever it is."""
    names = _merged([name for name, _ in poses], alternatives)
    yaw = block.yaw_rad
    cls = block_classes.block_class(block.class_name)
    longest = block_classes.longest_alike(block.class_name, names)
    pose = dict(poses).get(longest)
    if cls.nx == cls.ny and longest != block.class_name and pose is not None:
        quarter = math.pi / 2
        # of yaw + k quarter turns, the one nearest the long block's yaw (modulo a half turn)
        k = round(((pose.yaw_rad - yaw + quarter) % math.pi - quarter) / quarter)
        yaw = math.remainder(yaw + k * quarter, 2 * math.pi)
    return dataclasses.replace(block, yaw_rad=float(yaw), possible_classes=names)


@dataclass(frozen=True)
class DetectionJob:
    """The detector running on `image_rgb` in the pipeline's detector thread."""

    image_rgb: np.ndarray
    future: concurrent.futures.Future


def _check_image(image_rgb: np.ndarray) -> None:
    if not isinstance(image_rgb, np.ndarray) or image_rgb.ndim != 3 or image_rgb.shape[2] != 3:
        raise ValueError(f"the image must be H x W x 3 RGB, got shape {getattr(image_rgb, 'shape', None)}")


def _check_intrinsics(intrinsics: Intrinsics, width: int, height: int) -> None:
    if not isinstance(intrinsics, Intrinsics):
        raise ValueError(f"the intrinsics must be a camera_model.Intrinsics, got {type(intrinsics).__name__}")
    if (intrinsics.width, intrinsics.height) != (width, height):
        raise ValueError(f"the intrinsics are of a {intrinsics.width} x {intrinsics.height} image, "
                         f"the image is {width} x {height}")
    problem = intrinsics.problem()
    if problem is not None:
        raise ValueError(f"intrinsics: {problem}")


def vertex_estimate(slice_points: np.ndarray, line_tol_m: float) -> vertices.VertexEstimate | None:
    """The report's vertex estimate of a cluster's slice points (world, metres); None when they
    are fewer than 3 or show no side."""
    if len(slice_points) < 3:
        return None
    try:
        return vertices.estimate_vertices(slice_points, line_tol_m)
    except ValueError:
        return None


def check_frame(image_rgb: np.ndarray, points_cam: np.ndarray, intrinsics: Intrinsics,
                detection: DetectionJob | None = None) -> None:
    """ValueError, saying what is wrong, unless the image, the organised cloud (of the image's
    size), the intrinsics (of that size, usable) and the detection job (None, or started on
    this very image) can be served together."""
    _check_image(image_rgb)
    cloud_mod.check_cloud(points_cam, image_rgb.shape[1], image_rgb.shape[0])
    _check_intrinsics(intrinsics, image_rgb.shape[1], image_rgb.shape[0])
    if detection is not None and detection.image_rgb is not image_rgb:
        raise ValueError("the detection job was started on another image")


class VisionPipeline:
    """Holds the detector and the configuration; `process` serves one request."""

    def __init__(self, detector: DetectorLike, config: PipelineConfig = PipelineConfig()) -> None:
        self.detector = detector
        self.config = config
        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=1,
                                                               thread_name_prefix="detector")

    def close(self) -> None:
        self._executor.shutdown(wait=False)

    def start_detection(self, image_rgb: np.ndarray) -> DetectionJob:
        """Start the detector on an image in its thread: a caller that has the image before
        the cloud (a camera sends the smaller message first) hands the job to `process`."""
        _check_image(image_rgb)
        return DetectionJob(image_rgb, self._executor.submit(self.detector.predict, image_rgb))

    def process(self, image_rgb: np.ndarray, points_cam: np.ndarray, intrinsics: Intrinsics,
                detection: DetectionJob | None = None) -> VisionResult:
        """Serve one request. image_rgb: uint8 (H, W, 3); points_cam: (H, W, 3) camera optical
        frame, metres, NaN where nothing; intrinsics: the image's camera (camera_model; of the
        image's size, usable, else ValueError); detection: the detector already started on this
        very image (`start_detection`), or None to start it here."""
        check_frame(image_rgb, points_cam, intrinsics, detection)
        t0 = time.perf_counter()
        cpu0 = time.thread_time()
        future = (detection or self.start_detection(image_rgb)).future
        cfg = self.config
        timings: dict[str, float] = {}

        prepared = cloud_mod.prepare(points_cam, cfg.cloud, intrinsics)
        t1 = time.perf_counter()
        timings["cloud_ms"] = 1e3 * (t1 - t0)
        if cfg.method == "report":
            base = prepared.slice_points
            base_in_slice = np.ones(len(base), dtype=bool)
        else:
            base = prepared.object_points
            base_in_slice = prepared.in_slice[prepared.is_object]
        cluster_cfg = cfg.clusters if cfg.method == "report" else cfg.object_clusters
        cluster_idx = clustering.cluster_xy(base, cluster_cfg)
        if not cluster_idx:
            check_empty_table_frame(image_rgb, prepared)
        over_tol = (OVER_TOL_LOW_NOISE_M if prepared.table_noise_m < cloud_mod.AUTO_MEDIAN_NOISE_M
                    else None)
        infos: list[ClusterInfo] = []
        for idx in cluster_idx:
            pts = base[idx]
            spts = pts[base_in_slice[idx]]
            vertex = vertex_estimate(spts, cfg.line_tol_m)
            if cfg.method == "report":
                if vertex is None:
                    continue
                ref = vertex.reference_xy
            else:
                ref = pts[:, :2].mean(axis=0)
            infos.append(ClusterInfo(pts, spts, vertex, np.asarray(ref), over_tol_m=over_tol))
        t2 = time.perf_counter()
        timings["clusters_ms"] = 1e3 * (t2 - t1)

        detections = list(future.result())
        t3 = time.perf_counter()
        timings["detector_wait_ms"] = 1e3 * (t3 - t2)
        z_plane = (cfg.cloud.slice_z_lo_m + cfg.cloud.slice_z_hi_m) / 2
        quads = [fusion.box_quad_world(d.box_xyxy, points_cam, z_plane, intrinsics)
                 for d in detections]
        links = fusion.link_blocks([info.reference_xy for info in infos], quads)
        candidates = []
        for k, (info, link) in enumerate(zip(infos, links)):
            cand = self._candidate(k, info, link, detections)
            info.candidate = cand
            candidates.append(cand)
        chosen, rule = fusion.select_blocks(candidates, cfg.fusion)
        if rule == "well_detected" and cfg.method == "fit" and cfg.cloud_confirm_min_confidence is not None:
            chosen = chosen + self._cloud_confirmed(candidates, infos, chosen)
        if not chosen and cfg.method == "fit":
            chosen, rule = self._named_by_geometry(candidates, infos)
        if not chosen and cfg.method == "fit" and cfg.possible is not None:
            chosen, rule = self._unsure(candidates, infos)
        blocks = []
        for cand in chosen:
            cls = block_classes.block_class(cand.class_name)
            centre, yaw = cand.centre_xy, cand.yaw_rad
            if cfg.method == "fit" and cfg.ray_refine:
                centre, yaw = self._refined(infos[cand.cluster_index], cls, centre, yaw)
            blocks.append(BlockEstimate(cand.class_name,
                                        (float(centre[0]), float(centre[1]), cls.rest_centre_z_m),
                                        float(yaw), float(cand.confidence), rule,
                                        (cand.class_name,)))
        t4 = time.perf_counter()
        timings["fusion_ms"] = 1e3 * (t4 - t3)
        if cfg.possible is not None and blocks:
            rays, noise = possible_classes.rays_of_prepared(prepared, points_cam, intrinsics)
            blocks = [_with_possible(b, cand.alternatives, possible_classes.possible_poses(
                          infos[cand.cluster_index].points, b.class_name, b.yaw_rad, rays, noise, cfg.possible))
                      for b, cand in zip(blocks, chosen)]
        t4b = time.perf_counter()
        timings["possible_ms"] = 1e3 * (t4b - t4)
        t4 = t4b
        timings["total_ms"] = 1e3 * (t4 - t0)
        # CPU time of this thread alone (the cloud and the fusion, not the detector): far below
        # total_ms when other processes or the detector's thread hold the cores.
        timings["cloud_cpu_ms"] = 1e3 * (time.thread_time() - cpu0)
        returned = {cand.cluster_index for cand in chosen}
        notes = [held_back.reason(info, k in returned, cfg.fusion.confidence_threshold)
                 for k, info in enumerate(infos)]
        return VisionResult(blocks, finished=not cluster_idx, rule=rule, detections=detections,
                            clusters=infos, quads=quads, timings_ms=timings, prepared=prepared, notes=notes)

    def measure_cluster(self, k: int, info: ClusterInfo, link: fusion.Link, detections: Sequence
                        ) -> fusion.Candidate:
        """Cluster k measured with the class of its box by this pipeline's rules (`_candidate`:
        a sibling renamed by the top's shape included), for a caller that clusters points of
        its own (vision.strip)."""
        return self._candidate(k, info, link, detections)

    def classes_fitting(self, cand: fusion.Candidate, info: ClusterInfo) -> list[fusion.Candidate]:
        """The candidate's cluster measured as each of the 11 classes, those that fit it (in
        full, or plausibly with a part hidden; `_fitting`), for the same callers."""
        return self._fitting(cand, info)

    @staticmethod
    def _refined(info: ClusterInfo, cls: block_classes.BlockClass, centre_xy: np.ndarray, yaw_rad: float
                 ) -> tuple[np.ndarray, float]:
        """A returned block's fitted pose refined along the camera's rays (the class checks were
        made with the plain fit). The yaw stays in [-pi/2, pi/2), on the branch of `yaw_rad` (for
        a square with a sloped top, the slope's: the rectangle's residuals repeat every quarter
        turn, so the refinement moves it only a little)."""
        centre, yaw = footprint_fit.refine_along_rays(info.points, cls.length_m, cls.width_m,
                                                      footprint_fit.side_band_height_m(cls),
                                                      centre_xy, yaw_rad, frames.WORLD_P_CAMERA)
        return centre, vertices.wrap_half_pi(yaw)

    def _candidate(self, k: int, info: ClusterInfo, link: fusion.Link, detections: Sequence) -> fusion.Candidate:
        """The cluster measured with the class of its box. For the footprint fit, a centre inside
        several boxes is resolved when exactly the boxes whose class fits the cluster's points
        all name the same class (the pose comes from the cloud, so only the class must be sure);
        otherwise, and always for the report's method, it is held back."""
        if link.status == "ambiguous" and self.config.method == "fit":
            fitting = []
            for j in link.boxes_containing:
                trial = self._candidate(k, info, fusion.Link(j, "linked", [j]), detections)
                if trial.sides_ok:
                    fitting.append(trial)
            if fitting and len({c.class_name for c in fitting}) == 1:
                best = max(fitting, key=lambda c: c.confidence)
                best.link = fusion.Link(best.link.box_index, "linked", list(link.boxes_containing))
                best.link.status = "resolved"
                return best
        vertex_x = info.vertex.vertex_x_m if info.vertex is not None else float(info.points[:, 0].min())
        if link.box_index is None:
            return fusion.Candidate(k, link, None, 0.0, None, None, False, False, vertex_x)
        det = detections[link.box_index]
        try:
            cls = block_classes.block_class(det.class_name)
        except ValueError:
            return fusion.Candidate(k, link, None, 0.0, None, None, False, False, vertex_x)
        cand = self._measure(k, info, link, cls, float(det.confidence), vertex_x)
        if (cand.sides_ok or cand.plausible or self.config.method != "fit" or not self.config.top_shape_check
                or cand.confidence <= self.config.fusion.confidence_threshold):
            return cand
        return self._sibling_by_top(k, info, link, cls, float(det.confidence), vertex_x) or cand

    def _sibling_by_top(self, k: int, info: ClusterInfo, link: fusion.Link, cls: block_classes.BlockClass,
                        confidence: float, vertex_x: float) -> fusion.Candidate | None:
        """The detector's worst confusions are among classes of one footprint and height that
        differ by their top (plain, CHAMFER, FILLET, TWINFILLET). When the class of a confident
        box (above the report's threshold) fails its measurement, the one sibling (same footprint
        and height, another top) that passes it names the block: the box vouches for the
        footprint, the cloud for the top. None when no sibling or more than one passes. (An
        unsure box does not vouch: a block whose far part is hidden looks like a shorter one.)"""
        passing = []
        for other in top_shape.siblings(cls):
            trial = self._measure(k, info, link, other, confidence, vertex_x)
            if trial.sides_ok or trial.plausible:
                passing.append(trial)
        if len(passing) != 1:
            return None
        passing[0].renamed_from = cls.name
        return passing[0]

    def _measure(self, k: int, info: ClusterInfo, link: fusion.Link, cls: block_classes.BlockClass,
                 confidence: float, vertex_x: float) -> fusion.Candidate:
        """The cluster measured as a block of class `cls` (pose, sides, height)."""
        tol = self.config.fusion.side_tol_m
        centre = yaw = None
        sides_ok = one_side = plausible = False
        if self.config.method == "report":
            v = info.vertex
            if v.n_sides == 2:
                centre, yaw = v.centre_xy, v.yaw_rad
                # The report computes the "accuracy" (how square the corner is) without saying
                # how it is used: here a corner more than 18 degrees off square is not trusted.
                sides_ok = (vertices.sides_match(v, cls.length_m, cls.width_m, tol)
                            and v.accuracy >= self.config.min_accuracy)
            else:
                pose = vertices.one_side_pose(v, cls.length_m, cls.width_m, tol)
                if pose is not None:
                    centre, yaw = pose
                    one_side = True
        else:
            if len(info.points) >= 5:
                fit = footprint_fit.fit_footprint(info.points, cls.length_m, cls.width_m,
                                                  footprint_fit.side_band_height_m(cls))
                centre, yaw = fit.centre_xy, fit.yaw_rad
                # The points span the class's size, or the slice's two sides measure it (a
                # sloped top hides its far end from the camera, its sides still show it).
                v = info.vertex
                over = tol if info.over_tol_m is None else info.over_tol_m
                within = (fit.extents_m[0] <= cls.length_m + over and fit.extents_m[1] <= cls.width_m + over)
                if info.over_tol_m is not None:  # low noise: no part of the block beyond the class
                    within = within and fit.far_outside <= max(FAR_OUTSIDE_MIN_POINTS,
                                                               FAR_OUTSIDE_MAX_SHARE * len(info.points))
                sides_ok = within and (fit.sides_match(cls.length_m, cls.width_m, tol) or (
                    v is not None and vertices.sides_match(v, cls.length_m, cls.width_m, tol)))
                # Plausible: the points sit on the class's rectangle, span its width and most
                # of its length (a sloped top hides only the far end); a small block inside a
                # long class's rectangle is not plausible. A square's slope runs along either
                # of the fitted axes: its points span one side and most of the other.
                long_ext, short_ext = fit.extents_m
                if cls.nx == cls.ny:
                    long_ext, short_ext = min(fit.extents_m), max(fit.extents_m)
                plausible = (within and short_ext >= cls.width_m - tol
                             and long_ext >= PLAUSIBLE_MIN_LENGTH_SHARE * cls.length_m
                             and fit.rms_m <= 0.0025 and fit.inside_share >= 0.8)
                # The height is a dimension of the class too: the cluster's top (95th percentile
                # of z: the stud tops) must stand at the class's top of studs. This rejects a
                # patch of table points lifted by noise near a block's edge, and a Z1 block
                # called Z2 (or the reverse) by the detector.
                tall = info.stands_at_height_of(cls)
                # The shape of the top: a CHAMFER called X1-Y2-Z2 (or the reverse) by the
                # detector has the right footprint and height, but not its studs where they are.
                shape_ok = (not self.config.top_shape_check
                            or top_shape.top_matches(info.points, fit.centre_xy, fit.yaw_rad, cls))
                sides_ok, plausible = sides_ok and tall and shape_ok, plausible and tall and shape_ok
                if cls.nx == cls.ny and cls.top != "STUDS":
                    yaw = top_shape.slope_yaw_rad(info.points, fit.centre_xy, fit.yaw_rad, cls)
        return fusion.Candidate(k, link, cls.name, confidence,
                                None if centre is None else np.asarray(centre), yaw, sides_ok,
                                one_side, vertex_x, plausible)

    def _cloud_confirmed(self, candidates: Sequence[fusion.Candidate], infos: Sequence[ClusterInfo],
                         chosen: Sequence[fusion.Candidate]) -> list[fusion.Candidate]:
        """A rule added here, for the footprint fit, beside the report's well-detected blocks:
        a block in one box whose confidence lies under the report's 0.65 (down to
        cloud_confirm_min_confidence) is returned too when its points match the box's class in
        full (footprint, height, top; not merely plausibly) and match no other of the 11
        classes. Two independent readings then name the block alike; on the course's blocks the
        detector is less sure of far and sloped blocks than of the others, and the report's
        threshold alone left one block in eight for a later round."""
        taken = {c.cluster_index for c in chosen}
        out = []
        for cand in candidates:
            if (cand.cluster_index in taken or cand.link.status not in ("linked", "resolved")
                    or cand.centre_xy is None or not cand.sides_ok or cand.one_side
                    or not self.config.cloud_confirm_min_confidence <= cand.confidence
                    <= self.config.fusion.confidence_threshold):
                continue
            info = infos[cand.cluster_index]
            # All 11 classes, not only the box's footprint: a far block whose end is hidden can
            # pass as a class one unit shorter too (an X1-Y2-Z2 as an X1-Y1-Z2, whose footprint
            # no other class shares), and such a block must not be confirmed. (Its own class
            # passed already: cand.sides_ok.)
            if not any(self._fits_in_full(cand, info, cls) for cls in block_classes.BLOCK_CLASSES
                       if cls.name != cand.class_name):
                out.append(cand)
        return out

    def _fits_in_full(self, cand: fusion.Candidate, info: ClusterInfo, cls: block_classes.BlockClass) -> bool:
        """Whether the cluster's points match class `cls` in full (footprint, height, top). A
        class the cluster's height rules out is not fitted (it fails sides_ok anyway)."""
        return info.stands_at_height_of(cls) and self._measure(
            cand.cluster_index, info, cand.link, cls, cand.confidence, cand.vertex_x_m).sides_ok

    def _fitting(self, cand: fusion.Candidate, info: ClusterInfo) -> list[fusion.Candidate]:
        """The cluster measured as each of the 11 classes, those that fit it (in full, or
        plausibly with a part hidden) and give a pose."""
        trials = (self._measure(cand.cluster_index, info, cand.link, cls, cand.confidence, cand.vertex_x_m)
                  for cls in block_classes.BLOCK_CLASSES if info.stands_at_height_of(cls))
        return [t for t in trials if (t.sides_ok or t.plausible) and t.centre_xy is not None]

    def _unsure(self, candidates: Sequence[fusion.Candidate], infos: Sequence[ClusterInfo]
                ) -> tuple[list[fusion.Candidate], str]:
        """The last special cases, added here with the possible classes, when no rule returns a
        block, nearest the camera first: a block in exactly one box whose points fit two
        classes or more (in full, or plausibly with a part hidden) is returned, not sure
        ("special_unsure": its possible classes hold every class that fits, so the client looks
        at it again from nearer), named by the detector's class where that fits, else by the
        first that fits; a cluster in no box at all (the detector saw too little of it) whose
        points fit one class or more is returned named by the first ("special_no_box"), with
        the others possible. A block vision would otherwise hold back in every round is then
        not left on the table unsaid."""
        for cand in sorted(candidates, key=lambda c: c.vertex_x_m):
            boxed = cand.link.status in ("linked", "resolved")
            if not boxed and cand.link.status != "no_box":
                continue
            fitting = self._fitting(cand, infos[cand.cluster_index])
            if len(fitting) >= (2 if boxed else 1):
                named = next((t for t in fitting if t.class_name == cand.class_name), fitting[0])
                named.alternatives = tuple(t.class_name for t in fitting)
                return [named], "special_unsure" if boxed else "special_no_box"
        return [], "none"

    def _named_by_geometry(self, candidates: Sequence[fusion.Candidate],
                           infos: Sequence[ClusterInfo]) -> tuple[list[fusion.Candidate], str]:
        """A special case added here, for the footprint fit only, after the report's: a block in
        exactly one box whose detected class contradicts its points, while exactly one of the 11
        classes fits them (footprint and height; in full, or plausibly with a far part hidden
        behind a sloped top), is returned with that class, nearest the
        camera first. The cloud then names the block where the detector is wrong: its footprint,
        height and the shape of its top (`top_shape`) single out one class; with the top check
        off, classes that share a footprint and height are never named this way."""
        for cand in sorted(candidates, key=lambda c: c.vertex_x_m):
            if cand.link.status != "linked" or cand.sides_ok:
                continue
            fitting = self._fitting(cand, infos[cand.cluster_index])
            if len(fitting) == 1:
                return fitting, "special_geometry_class"
        return [], "none"
