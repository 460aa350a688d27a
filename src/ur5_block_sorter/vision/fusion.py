"""Fusion of zed blocks (point-cloud clusters) with yolo blocks (detector boxes), report section 1.3.

1. Each box's four corner pixels are taken to 3D through the organised cloud: the cloud point
   at a pixel (camera frame) gives that pixel's ray; the ray meets the horizontal plane of the
   zed centres (the slice's mid-height) at the corner of a world quadrilateral. (Where the
   cloud has no point at a corner the pinhole ray of the intrinsics is used.) A block's centre
   at that height projects inside the block's silhouette, hence inside a tight box: the test
   "centre inside the quadrilateral" is the report's "centre contained in the bounding box".
2. A zed block links to a yolo block only when its centre lies inside exactly one box; inside
   two or more it is held back (it waits for a later round), inside none it has no class.
   (The footprint-fit pipeline resolves a centre inside several boxes when the boxes whose
   class fits the measured footprint all name one class; see pipeline.)
3. The well-detected list: linked, confidence > 0.65 and measured sides matching the class.
4. When that list is empty, the special cases, over the blocks nearest the camera (smallest
   vertex x) first: (1) one visible side whose length matches the class's length or width,
   (2) a linked block of too low confidence whose two sides match, and, for the footprint fit
   only, (3) a confident block whose points fit its class's rectangle well without showing all
   of it (added here: without it a block whose sloped top hides its far end from the camera
   would never be returned). The first that qualifies is returned alone. After these, the
   footprint-fit pipeline has one more: a block whose detected class contradicts its points
   while exactly one class fits them is returned with that class, and, last of all, a block
   in one box whose points fit two classes or more is returned, not sure (its possible
   classes hold them all: the client looks at it again; see pipeline). (Before all
   this, the footprint-fit pipeline renames a block whose box names a class of the right
   footprint and height but the wrong top, when one sibling's top fits: see pipeline.)
The z of every returned block comes from its class name (`rest_centre_z_m`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np

from ur5_block_sorter import frames
from ur5_block_sorter.camera_model import Intrinsics


class DetectionLike(Protocol):
    """What the detector returns per box: class name, confidence in [0, 1], full-image box."""

    class_name: str
    confidence: float
    box_xyxy: tuple[float, float, float, float]


@dataclass(frozen=True)
class FusionConfig:
    """Thresholds of the fusion (confidence as in the report; side tolerance in metres)."""

    confidence_threshold: float = 0.65
    side_tol_m: float = 0.012


@dataclass
class Link:
    """The outcome of matching one zed block: the index of its box (or None) and why."""

    box_index: int | None
    status: str  # "linked", "ambiguous" (centre in several boxes), "resolved" (several boxes,
    #              one class fits: footprint fit only, see pipeline) or "no_box"
    boxes_containing: list[int] = field(default_factory=list)


def box_quad_world(box_xyxy: Sequence[float], points_cam: np.ndarray, z_plane_m: float,
                   intrinsics: Intrinsics) -> np.ndarray | None:
    """(4, 2) world xy of the box's corners (u0v0, u1v0, u1v1, u0v1) on the plane z = z_plane_m
    (a corner without a cloud point: its ray through `intrinsics`, the image's camera);
    None when a corner's ray never comes down to that plane (a box reaching above the horizon
    holds no block of the table: no zed centre can link to it)."""
    height, width = points_cam.shape[:2]
    u0, v0, u1, v1 = (float(b) for b in box_xyxy)
    corners = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
    origin = frames.WORLD_P_CAMERA
    quad = np.empty((4, 2))
    for i, (u, v) in enumerate(corners):
        ui = int(np.clip(round(u), 0, width - 1))
        vi = int(np.clip(round(v), 0, height - 1))
        p = np.asarray(points_cam[vi, ui], dtype=float)
        if not (np.all(np.isfinite(p)) and p[2] > 0):
            p = np.array([(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, 1.0])
        direction = frames.WORLD_R_CAMERA @ p
        if direction[2] >= -1e-9:
            return None
        t = (z_plane_m - origin[2]) / direction[2]
        quad[i] = (origin + t * direction)[:2]
    return quad


def point_in_quad(point_xy: np.ndarray, quad: np.ndarray) -> bool:
    """True when the point is inside (or on) the convex quadrilateral (4, 2), either winding."""
    signs = []
    for i in range(4):
        a, b = quad[i], quad[(i + 1) % 4]
        cross = (b[0] - a[0]) * (point_xy[1] - a[1]) - (b[1] - a[1]) * (point_xy[0] - a[0])
        signs.append(cross)
    signs = np.array(signs)
    return bool(np.all(signs >= -1e-12) or np.all(signs <= 1e-12))


def link_blocks(centres_xy: Sequence[np.ndarray], quads: Sequence[np.ndarray | None]) -> list[Link]:
    """The report's matching rule for each zed centre against every box's world quadrilateral
    (None quads, boxes above the horizon, contain nothing)."""
    links = []
    for centre in centres_xy:
        inside = [j for j, quad in enumerate(quads)
                  if quad is not None and point_in_quad(np.asarray(centre), quad)]
        if len(inside) == 1:
            links.append(Link(inside[0], "linked", inside))
        elif len(inside) > 1:
            links.append(Link(None, "ambiguous", inside))
        else:
            links.append(Link(None, "no_box", inside))
    return links


@dataclass
class Candidate:
    """A zed block with its link, ready for the selection: what the estimator measured.

    centre_xy/yaw_rad: the pose estimate with the linked class (None if it could not be made);
    sides_ok: the measured sides match the class; one_side: only one side is visible and its
    length matched one of the class's sides (the pose then comes from the special case 1);
    vertex_x_m: world x of the vertex nearest the camera; plausible: (footprint fit only) the
    points sit well on the class's rectangle and nothing of them exceeds it, though they do not
    show all of it (a sloped top hides its far end at the far edge of the table);
    renamed_from: (footprint fit only) the detector's class when the shape of the top named
    another class of the same footprint and height (see pipeline)."""

    cluster_index: int
    link: Link
    class_name: str | None
    confidence: float
    centre_xy: np.ndarray | None
    yaw_rad: float | None
    sides_ok: bool
    one_side: bool
    vertex_x_m: float
    plausible: bool = False
    renamed_from: str | None = None  # the detector's class, when the top's shape named a sibling
    alternatives: tuple[str, ...] = ()  # classes a rule found the points to fit as well (the
    #                                     block is then not sure: pipeline's possible classes)


def select_blocks(candidates: Sequence[Candidate], config: FusionConfig = FusionConfig()
                  ) -> tuple[list[Candidate], str]:
    """The blocks to return and which rule chose them ("well_detected", "special_one_side",
    "special_low_confidence" or "none")."""
    usable = [c for c in candidates if c.link.status in ("linked", "resolved") and c.centre_xy is not None]
    well = [c for c in usable if c.confidence > config.confidence_threshold and c.sides_ok
            and not c.one_side]
    if well:
        return well, "well_detected"
    for cand in sorted(usable, key=lambda c: c.vertex_x_m):
        if cand.one_side:
            return [cand], "special_one_side"
        if cand.sides_ok and cand.confidence <= config.confidence_threshold:
            return [cand], "special_low_confidence"
        if cand.plausible and cand.confidence > config.confidence_threshold:
            return [cand], "special_plausible_fit"
    return [], "none"
