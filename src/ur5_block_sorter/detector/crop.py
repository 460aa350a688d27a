"""The table's region of the camera image: what the network sees.

The crop covers the free table top (world x 0..1, y 0.155..0.8, beside the elevated strip) with
blocks standing on it: projected with the nominal camera at 1280 x 720 that region spans
u 452-1028, v 259-583 (block tops included). A margin of 16 px at the sides, 19 px above and
9 px below (the near edge's blocks end at the table) gives u 436-1044, v 240-592, exactly
608 x 352 pixels: at 1280 x 720 the network input is the crop itself, unscaled. There the
smallest block's box (X1-Y1-Z2 at the far edge, long side pointing away) is about 12 px on
its short side. The crop is fixed in normalised image coordinates, so an image of another size
with the same field of view gets the same region, resized to the network input.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: Network input size (width, height) in pixels; both multiples of 32.
INPUT_SIZE: tuple[int, int] = (608, 352)
#: The crop in normalised image coordinates (u0, v0, u1, v1): pixels 436-1044 x 240-592 at 1280x720.
CROP_NORM: tuple[float, float, float, float] = (436 / 1280, 240 / 720, 1044 / 1280, 592 / 720)


@dataclass(frozen=True)
class CropTransform:
    """Maps between full-image pixels and network-input pixels: input = (full - offset) * scale."""

    offset_x: float   # full-image pixel of the crop's left edge
    offset_y: float   # full-image pixel of the crop's top edge
    scale_x: float    # input pixels per full-image pixel
    scale_y: float

    def to_full(self, boxes_xyxy: np.ndarray) -> np.ndarray:
        """(N, 4) boxes in input pixels -> full-image pixels."""
        b = np.asarray(boxes_xyxy, dtype=np.float64).reshape(-1, 4).copy()
        b[:, [0, 2]] = b[:, [0, 2]] / self.scale_x + self.offset_x
        b[:, [1, 3]] = b[:, [1, 3]] / self.scale_y + self.offset_y
        return b

    def to_input(self, boxes_xyxy: np.ndarray) -> np.ndarray:
        """(N, 4) boxes in full-image pixels -> input pixels."""
        b = np.asarray(boxes_xyxy, dtype=np.float64).reshape(-1, 4).copy()
        b[:, [0, 2]] = (b[:, [0, 2]] - self.offset_x) * self.scale_x
        b[:, [1, 3]] = (b[:, [1, 3]] - self.offset_y) * self.scale_y
        return b


def crop_pixels(width: int, height: int) -> tuple[int, int, int, int]:
    """The crop (x0, y0, x1, y1) in pixels of a width x height image."""
    u0, v0, u1, v1 = CROP_NORM
    return (int(round(u0 * width)), int(round(v0 * height)), int(round(u1 * width)), int(round(v1 * height)))


def crop_table(image_rgb: np.ndarray, input_size: tuple[int, int] = INPUT_SIZE
               ) -> tuple[np.ndarray, CropTransform]:
    """Cut the table region out of a full camera image (H, W, 3) uint8 and resize it to
    input_size (width, height). Returns (input image (h, w, 3) uint8, the transform)."""
    img = np.asarray(image_rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"expected an RGB image of shape (H, W, 3) and dtype uint8, got {img.shape} {img.dtype}")
    h, w = img.shape[:2]
    if w < 64 or h < 36:
        raise ValueError(f"image {w}x{h} is too small for the detector")
    x0, y0, x1, y1 = crop_pixels(w, h)
    region = img[y0:y1, x0:x1]
    iw, ih = input_size
    if region.shape[1] != iw or region.shape[0] != ih:
        interp = cv2.INTER_AREA if region.shape[1] > iw else cv2.INTER_LINEAR
        region = cv2.resize(region, (iw, ih), interpolation=interp)
    return np.ascontiguousarray(region), CropTransform(x0, y0, iw / (x1 - x0), ih / (y1 - y0))
