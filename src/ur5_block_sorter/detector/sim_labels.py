"""Labels of a rendered scene: one box per block from the segmentation mask.

The box is that of the block's visible pixels (full-image pixels, edges: a pixel (u, v) covers
[u, u+1) x [v, v+1)). A block is left out when it is mostly hidden: fewer than
`min_pixels` visible pixels, or fewer than `min_visible` of the pixels it would cover
unoccluded. That unoccluded count is estimated as the area of the convex hull of the
block's projected bounding cuboid (body plus studs) with the nominal camera; its
accuracy is a few per cent (the camera jitter moves it by a few pixels, and chamfered or
filleted tops cover slightly less than their cuboid).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ur5_block_sorter import frames
from ur5_block_sorter.block_classes import CLASS_NAMES, STUD_HEIGHT_M, block_class
from ur5_block_sorter.camera_model import Intrinsics

MIN_VISIBLE_FRACTION: float = 0.4
MIN_VISIBLE_PIXELS: int = 30


@dataclass(frozen=True)
class SceneLabels:
    """Boxes (N, 4) xyxy full-image pixels, classes (N,) indices into CLASS_NAMES, and for
    every ground-truth block its visible pixels, estimated unoccluded pixels and kept flag."""

    boxes: np.ndarray
    classes: np.ndarray
    visible_px: np.ndarray
    expected_px: np.ndarray
    kept: np.ndarray


def expected_pixels(class_name: str, position_m: np.ndarray, orientation_xyzw: np.ndarray,
                    intrinsics: Intrinsics) -> float:
    """Pixels the block would cover if nothing hid it: area of the convex hull of its projected
    cuboid (world pose -> nominal camera -> pinhole)."""
    c = block_class(class_name)
    hx, hy, hz = c.length_m / 2, c.width_m / 2, c.height_m / 2
    corners = np.array([[sx * hx, sy * hy, z] for sx in (-1, 1) for sy in (-1, 1)
                        for z in (-hz, hz + STUD_HEIGHT_M)])
    pw = corners @ frames.rotation_from_quaternion(*(float(v) for v in orientation_xyzw)).T + np.asarray(position_m, float)
    pc = frames.world_to_camera(pw)
    if np.any(pc[:, 2] <= 1e-3):
        return 0.0
    uv = intrinsics.project(pc).astype(np.float32)
    return float(cv2.contourArea(cv2.convexHull(uv)))


def scene_labels(segmentation: np.ndarray, ground_truth: list, intrinsics: Intrinsics,
                 min_visible: float = MIN_VISIBLE_FRACTION, min_pixels: int = MIN_VISIBLE_PIXELS) -> SceneLabels:
    """Labels of one capture. segmentation (H, W) int32 indexes ground_truth (objects with
    class_name, position_m, orientation_xyzw), -1 = no block."""
    seg = np.asarray(segmentation)
    n = len(ground_truth)
    valid = (seg >= 0) & (seg < n)
    counts = np.bincount(seg[valid].ravel(), minlength=n) if n else np.zeros(0, np.int64)
    boxes, classes, expected, kept = [], [], np.zeros(n), np.zeros(n, bool)
    vs, us = np.nonzero(valid)
    ids = seg[vs, us]
    for i, b in enumerate(ground_truth):
        expected[i] = expected_pixels(b.class_name, b.position_m, b.orientation_xyzw, intrinsics)
        if counts[i] < min_pixels or counts[i] < min_visible * expected[i]:
            continue
        sel = ids == i
        u, v = us[sel], vs[sel]
        boxes.append([u.min(), v.min(), u.max() + 1, v.max() + 1])
        classes.append(CLASS_NAMES.index(b.class_name))
        kept[i] = True
    return SceneLabels(np.array(boxes, np.float64).reshape(-1, 4), np.array(classes, np.int64),
                       counts.astype(np.int64), expected, kept)
