"""Box geometry for the detector: anchor grids, distance encode/decode, IoU and CIoU.

Boxes are (x1, y1, x2, y2) in pixels of the network input unless a docstring says grid units
(pixels / stride). An anchor point is the centre of a feature-map cell; a box is encoded at an
anchor as its distances (left, top, right, bottom) from that point.
"""
from __future__ import annotations

import math

import torch


def make_anchors(shapes: list[tuple[int, int]], strides: list[int], device: torch.device | str = "cpu",
                 dtype: torch.dtype = torch.float32, offset: float = 0.5
                 ) -> tuple[torch.Tensor, torch.Tensor]:
    """Anchor points of feature maps of sizes `shapes` [(h, w), ...] at `strides`.

    Returns (points (A, 2) as (x, y) in grid units of their level, strides (A, 1)), with the
    levels concatenated in order and each level in row-major order (as the head flattens them).
    """
    points, stride_rows = [], []
    for (h, w), s in zip(shapes, strides):
        sy = torch.arange(h, device=device, dtype=dtype) + offset
        sx = torch.arange(w, device=device, dtype=dtype) + offset
        gy, gx = torch.meshgrid(sy, sx, indexing="ij")
        points.append(torch.stack((gx, gy), -1).view(-1, 2))
        stride_rows.append(torch.full((h * w, 1), float(s), device=device, dtype=dtype))
    return torch.cat(points), torch.cat(stride_rows)


def dist2bbox(distance: torch.Tensor, anchor_points: torch.Tensor) -> torch.Tensor:
    """Decode (..., A, 4) distances (l, t, r, b) at anchor points (A, 2) into xyxy boxes (..., A, 4)."""
    lt, rb = distance.chunk(2, -1)
    return torch.cat((anchor_points - lt, anchor_points + rb), -1)


def bbox2dist(anchor_points: torch.Tensor, bbox: torch.Tensor, max_dist: float) -> torch.Tensor:
    """Encode xyxy boxes (..., A, 4) as distances (l, t, r, b) from anchor points (A, 2),
    clamped to [0, max_dist - 0.01] so that the DFL target stays inside the bins."""
    x1y1, x2y2 = bbox.chunk(2, -1)
    return torch.cat((anchor_points - x1y1, x2y2 - anchor_points), -1).clamp_(0, max_dist - 0.01)


def box_iou(box1: torch.Tensor, box2: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """Pairwise IoU of xyxy boxes (N, 4) and (M, 4) -> (N, M)."""
    (a1, a2), (b1, b2) = box1[:, None].chunk(2, -1), box2[None].chunk(2, -1)
    inter = (torch.min(a2, b2) - torch.max(a1, b1)).clamp_(0).prod(-1)
    area1 = (a2 - a1).prod(-1)
    area2 = (b2 - b1).prod(-1)
    return inter / (area1 + area2 - inter + eps)


def bbox_ciou(box1: torch.Tensor, box2: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """Element-wise Complete IoU of xyxy boxes (..., 4) and (..., 4) -> (..., 1).

    CIoU = IoU - centre distance^2 / enclosing diagonal^2 - alpha * v, where v measures the
    difference of aspect ratios (Zheng et al., 2020). Differentiable; 1 for identical boxes.
    """
    b1_x1, b1_y1, b1_x2, b1_y2 = box1.chunk(4, -1)
    b2_x1, b2_y1, b2_x2, b2_y2 = box2.chunk(4, -1)
    w1, h1 = b1_x2 - b1_x1, (b1_y2 - b1_y1).clamp(min=eps)
    w2, h2 = b2_x2 - b2_x1, (b2_y2 - b2_y1).clamp(min=eps)
    inter = ((torch.min(b1_x2, b2_x2) - torch.max(b1_x1, b2_x1)).clamp(0)
             * (torch.min(b1_y2, b2_y2) - torch.max(b1_y1, b2_y1)).clamp(0))
    union = w1 * h1 + w2 * h2 - inter + eps
    iou = inter / union
    cw = torch.max(b1_x2, b2_x2) - torch.min(b1_x1, b2_x1)      # enclosing box width
    ch = torch.max(b1_y2, b2_y2) - torch.min(b1_y1, b2_y1)      # enclosing box height
    c2 = cw.pow(2) + ch.pow(2) + eps                             # enclosing diagonal squared
    rho2 = ((b2_x1 + b2_x2 - b1_x1 - b1_x2).pow(2) + (b2_y1 + b2_y2 - b1_y1 - b1_y2).pow(2)) / 4
    v = (4 / math.pi ** 2) * (torch.atan(w2 / h2) - torch.atan(w1 / h1)).pow(2)
    with torch.no_grad():
        alpha = v / (v - iou + (1 + eps))
    return iou - (rho2 / c2 + v * alpha)

