"""The debug pictures of a vision request: the annotated camera image and the slice plot.

- `annotate`: the camera image with every detector box (class, confidence), each zed block's
  centre (grey: not returned, green: returned) and, for the returned blocks, the yaw drawn as
  the long axis of the class's footprint at the block's height (report figures "BBoxes in 2D").
- `save_slice_plot`: the slice seen from above, world xy, one colour per cluster, the vertices
  M, A, B of the report's method, the returned footprints and the boxes taken to 3D (report
  figures "Blocks scanned by Point Cloud" and "BBoxes in 3D"). Matplotlib with the Agg backend.
"""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from ur5_block_sorter import block_classes, frames, world
from ur5_block_sorter.camera_model import Intrinsics
from ur5_block_sorter.vision.pipeline import VisionResult


def _project(points_world: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    return intrinsics.project(frames.world_to_camera(np.asarray(points_world, dtype=float).reshape(-1, 3)))


def _footprint(centre_xy: np.ndarray, yaw: float, length: float, width: float) -> np.ndarray:
    cs, sn = math.cos(yaw), math.sin(yaw)
    local = np.array([[length / 2, width / 2], [-length / 2, width / 2],
                      [-length / 2, -width / 2], [length / 2, -width / 2]])
    return local @ np.array([[cs, -sn], [sn, cs]]).T + centre_xy


def annotate(image_rgb: np.ndarray, result: VisionResult, intrinsics: Intrinsics) -> np.ndarray:
    """A copy of the image (uint8 H x W x 3 RGB) with boxes, classes, centres and yaws drawn
    (world points projected with `intrinsics`, the image's camera)."""
    img = np.ascontiguousarray(image_rgb.copy())
    for det in result.detections:
        u0, v0, u1, v1 = (int(round(b)) for b in det.box_xyxy)
        cv2.rectangle(img, (u0, v0), (u1, v1), (255, 200, 0), 1)
        cv2.putText(img, f"{det.class_name} {det.confidence:.2f}", (u0, max(10, v0 - 3)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 200, 0), 1, cv2.LINE_AA)
    for info in result.clusters:
        uv = _project(np.r_[info.reference_xy, world.TABLE_TOP_Z_M], intrinsics)[0]
        cv2.circle(img, (int(uv[0]), int(uv[1])), 3, (160, 160, 160), -1)
    for block in result.blocks:
        cls = block_classes.block_class(block.class_name)
        corners = _footprint(np.array(block.position_m[:2]), block.yaw_rad, cls.length_m, cls.width_m)
        z_top = block.position_m[2] + cls.height_m / 2
        uv = _project(np.c_[corners, np.full(4, z_top)], intrinsics).astype(np.int32)
        cv2.polylines(img, [uv.reshape(-1, 1, 2)], True, (0, 255, 0), 1, cv2.LINE_AA)
        ends = np.array([[math.cos(block.yaw_rad), math.sin(block.yaw_rad)]]) * cls.length_m / 2
        axis = np.r_[np.array(block.position_m[:2]) - ends, np.array(block.position_m[:2]) + ends]
        uva = _project(np.c_[axis, np.full(2, z_top)], intrinsics).astype(np.int32)
        cv2.line(img, tuple(uva[0]), tuple(uva[1]), (0, 255, 0), 1, cv2.LINE_AA)
        c = _project(np.array([*block.position_m[:2], z_top]), intrinsics)[0].astype(int)
        cv2.circle(img, (int(c[0]), int(c[1])), 3, (0, 255, 0), -1)
        cv2.putText(img, f"{block.class_name} {math.degrees(block.yaw_rad):.0f}deg",
                    (int(c[0]) + 4, int(c[1]) + 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 255, 0), 1,
                    cv2.LINE_AA)
    return img


def save_png(image_rgb: np.ndarray, path: str | Path) -> None:
    """Write an RGB uint8 image as PNG."""
    if not cv2.imwrite(str(path), cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}")


def save_slice_plot(result: VisionResult, path: str | Path) -> None:
    """The slice from above (world x right, y up), clusters, vertices, boxes in 3D, poses."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 6), dpi=100)
    colours = plt.cm.tab10(np.linspace(0, 1, 10))
    if result.prepared is not None and len(result.prepared.slice_points):
        s = result.prepared.slice_points
        ax.scatter(s[:, 0], s[:, 1], s=0.3, c="0.75", label="slice")
    for k, info in enumerate(result.clusters):
        sp = info.slice_points if len(info.slice_points) else info.points
        ax.scatter(sp[:, 0], sp[:, 1], s=0.8, color=colours[k % 10])
        v = info.vertex
        if v is not None:
            pts = np.array([v.ends[0], v.middle, v.ends[1]])
            ax.plot(pts[:, 0], pts[:, 1], "k-", lw=0.8)
            ax.plot(*v.middle, "ko", ms=3)
    for quad in result.quads:
        if quad is None:
            continue
        q = np.vstack([quad, quad[:1]])
        ax.plot(q[:, 0], q[:, 1], "-", color="orange", lw=0.6)
    for block in result.blocks:
        cls = block_classes.block_class(block.class_name)
        fp = _footprint(np.array(block.position_m[:2]), block.yaw_rad, cls.length_m, cls.width_m)
        fp = np.vstack([fp, fp[:1]])
        ax.plot(fp[:, 0], fp[:, 1], "g-", lw=1.0)
        ax.plot(block.position_m[0], block.position_m[1], "g+", ms=6)
        ax.annotate(block.class_name, block.position_m[:2], fontsize=6, color="g")
    ax.set_aspect("equal")
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.set_title(f"slice and zed blocks ({result.rule}, {len(result.blocks)} returned)")
    fig.tight_layout()
    fig.savefig(str(path))
    plt.close(fig)
