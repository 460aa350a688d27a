"""Training augmentations on (image (H, W, 3) uint8 RGB, boxes (N, 4) xyxy pixels, classes (N,)).

Every function takes an explicit numpy Generator, so a seed reproduces a whole training run.
Vertical flips are left out: the camera looks down at the table at an angle, and an upside-down
scene does not occur. A box cut by a tile border is kept (clipped) while at least
`min_visible` of its area remains, the same rule as the dataset's occlusion filter.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class AugmentConfig:
    """Probabilities and ranges of the augmentations."""

    mosaic: float = 0.8                         # probability of a 4-tile mosaic
    scale: tuple[float, float] = (0.75, 1.33)   # zoom of each mosaic tile
    object_centred: float = 0.8                 # probability that a tile is centred near an object
    fliplr: float = 0.5
    hsv_h: float = 0.015                        # fraction of the hue circle
    hsv_s: float = 0.6                          # relative saturation gain range
    hsv_v: float = 0.4                          # relative value gain range
    min_visible: float = 0.4
    # Tiles keep their place: each is cut from where it lands in the mosaic, so a block stays
    # where the camera saw it. The camera is fixed, so where a block lies in the image says how
    # large it looks; with a narrow `scale` this keeps the size cue that tells a 1x1 block from a
    # far 1x2 with a sloped end (object_centred does not apply then). Tried for the shipped
    # weights with scale 0.9-1.1: no gain over the default (models/detector/MODEL_CARD.md).
    mosaic_in_place: bool = False


def hsv_jitter(img: np.ndarray, rng: np.random.Generator, h: float, s: float, v: float) -> np.ndarray:
    """Random hue shift and saturation/value gains (look-up tables on OpenCV's 8-bit HSV)."""
    if h == 0 and s == 0 and v == 0:
        return img
    gh, gs, gv = rng.uniform(-1, 1, 3) * (h, s, v) + (0.0, 1.0, 1.0)
    hue, sat, val = cv2.split(cv2.cvtColor(img, cv2.COLOR_RGB2HSV))
    x = np.arange(256, dtype=np.float32)
    lut_h = ((x + gh * 180) % 180).astype(np.uint8)
    lut_s = np.clip(x * gs, 0, 255).astype(np.uint8)
    lut_v = np.clip(x * gv, 0, 255).astype(np.uint8)
    hsv = cv2.merge((cv2.LUT(hue, lut_h), cv2.LUT(sat, lut_s), cv2.LUT(val, lut_v)))
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)


def fliplr(img: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mirror the image left-right and the boxes with it."""
    w = img.shape[1]
    out = boxes.copy()
    out[:, 0], out[:, 2] = w - boxes[:, 2], w - boxes[:, 0]
    return np.ascontiguousarray(img[:, ::-1]), out


def clip_boxes(boxes: np.ndarray, classes: np.ndarray, w: int, h: int, min_visible: float,
               min_size: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Clip boxes to [0, w] x [0, h]; drop those with less than min_visible of their area left
    or a side under min_size pixels."""
    if len(boxes) == 0:
        return boxes.reshape(0, 4), classes.reshape(0)
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    c = boxes.copy()
    c[:, [0, 2]] = c[:, [0, 2]].clip(0, w)
    c[:, [1, 3]] = c[:, [1, 3]].clip(0, h)
    cw, ch = c[:, 2] - c[:, 0], c[:, 3] - c[:, 1]
    keep = (cw >= min_size) & (ch >= min_size) & (cw * ch >= min_visible * np.maximum(area, 1e-9))
    return c[keep], classes[keep]


def _tile(img: np.ndarray, boxes: np.ndarray, classes: np.ndarray, tw: int, th: int,
          rng: np.random.Generator, cfg: AugmentConfig, place: tuple[float, float] | None = None
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A tw x th tile cut from img at a random zoom, centred near a random object most times,
    or centred at `place` (source pixels) when given."""
    h, w = img.shape[:2]
    s = float(np.exp(rng.uniform(np.log(cfg.scale[0]), np.log(cfg.scale[1]))))
    sw, sh = min(w, tw / s), min(h, th / s)                 # source window size (pixels)
    if place is not None:
        cx, cy = place
    elif len(boxes) and rng.random() < cfg.object_centred:
        b = boxes[rng.integers(len(boxes))]
        cx = (b[0] + b[2]) / 2 + rng.uniform(-0.4, 0.4) * sw
        cy = (b[1] + b[3]) / 2 + rng.uniform(-0.4, 0.4) * sh
    else:
        cx, cy = rng.uniform(sw / 2, w - sw / 2), rng.uniform(sh / 2, h - sh / 2)
    x0 = float(np.clip(cx - sw / 2, 0, w - sw))
    y0 = float(np.clip(cy - sh / 2, 0, h - sh))
    kx, ky = tw / sw, th / sh
    m = np.array([[kx, 0, -x0 * kx], [0, ky, -y0 * ky]], dtype=np.float64)
    tile = cv2.warpAffine(img, m, (tw, th), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    nb = boxes.copy()
    nb[:, [0, 2]] = (nb[:, [0, 2]] - x0) * kx
    nb[:, [1, 3]] = (nb[:, [1, 3]] - y0) * ky
    nb, nc = clip_boxes(nb, classes, tw, th, cfg.min_visible)
    return tile, nb, nc


def mosaic(samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]], out_w: int, out_h: int,
           rng: np.random.Generator, cfg: AugmentConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Four samples in the four quadrants around a random centre, each a zoomed tile."""
    if len(samples) != 4:
        raise ValueError(f"mosaic needs 4 samples, got {len(samples)}")
    cx = int(rng.uniform(0.3, 0.7) * out_w)
    cy = int(rng.uniform(0.3, 0.7) * out_h)
    out = np.empty((out_h, out_w, 3), dtype=np.uint8)
    all_b, all_c = [], []
    for (img, boxes, classes), (x0, y0, x1, y1) in zip(
            samples, ((0, 0, cx, cy), (cx, 0, out_w, cy), (0, cy, cx, out_h), (cx, cy, out_w, out_h))):
        place = None
        if cfg.mosaic_in_place:   # the quadrant's centre, in the source image's pixels
            place = ((x0 + x1) / 2 * img.shape[1] / out_w, (y0 + y1) / 2 * img.shape[0] / out_h)
        tile, b, c = _tile(img, boxes, classes, x1 - x0, y1 - y0, rng, cfg, place)
        out[y0:y1, x0:x1] = tile
        b = b + np.array([x0, y0, x0, y0], dtype=b.dtype)
        all_b.append(b)
        all_c.append(c)
    return out, np.concatenate(all_b).reshape(-1, 4), np.concatenate(all_c).reshape(-1)


def photometric_and_flip(img: np.ndarray, boxes: np.ndarray, rng: np.random.Generator,
                         cfg: AugmentConfig) -> tuple[np.ndarray, np.ndarray]:
    """HSV jitter, then a left-right flip with probability cfg.fliplr."""
    img = hsv_jitter(img, rng, cfg.hsv_h, cfg.hsv_s, cfg.hsv_v)
    if rng.random() < cfg.fliplr:
        img, boxes = fliplr(img, boxes)
    return img, boxes
