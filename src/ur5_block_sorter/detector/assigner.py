"""Task-aligned assignment (TOOD, Feng et al. 2021, as YOLOv8 uses it).

For every ground-truth box the anchors whose centres lie inside it are ranked by the alignment
metric t = s^alpha * u^beta (s: predicted probability of the box's class, u: CIoU of the predicted
box with the ground truth); the top k become its positives. An anchor claimed by several boxes
keeps the one it overlaps most. Soft targets: the one-hot class scaled by the normalised metric,
so that each box's best anchor gets that box's best IoU.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from ur5_block_sorter.detector.boxes import bbox_ciou


@dataclass
class Assignment:
    """Targets per anchor. Shapes with B images, A anchors, C classes."""

    labels: torch.Tensor    # (B, A) long, class index (0 where negative)
    boxes: torch.Tensor     # (B, A, 4) xyxy in input pixels (of the assigned ground truth)
    scores: torch.Tensor    # (B, A, C) soft class targets (all 0 for negatives)
    fg_mask: torch.Tensor   # (B, A) bool, positives
    gt_index: torch.Tensor  # (B, A) long, index of the assigned ground truth (0 where negative)


class TaskAlignedAssigner:
    """Hyperparameters as in YOLOv8: top k = 10, alpha = 0.5, beta = 6."""

    def __init__(self, num_classes: int, topk: int = 10, alpha: float = 0.5, beta: float = 6.0,
                 eps: float = 1e-9):
        self.nc, self.topk, self.alpha, self.beta, self.eps = num_classes, topk, alpha, beta, eps

    @torch.no_grad()
    def __call__(self, pd_scores: torch.Tensor, pd_boxes: torch.Tensor, anchor_points: torch.Tensor,
                 gt_labels: torch.Tensor, gt_boxes: torch.Tensor, gt_mask: torch.Tensor) -> Assignment:
        """pd_scores (B, A, C) probabilities, pd_boxes (B, A, 4) xyxy px, anchor_points (A, 2) px,
        gt_labels (B, M) long, gt_boxes (B, M, 4) xyxy px, gt_mask (B, M) bool (padding False)."""
        b, a, c = pd_scores.shape
        m = gt_boxes.shape[1]
        dev = pd_scores.device
        if m == 0:
            return Assignment(torch.zeros(b, a, dtype=torch.long, device=dev),
                              torch.zeros(b, a, 4, device=dev), torch.zeros(b, a, c, device=dev),
                              torch.zeros(b, a, dtype=torch.bool, device=dev),
                              torch.zeros(b, a, dtype=torch.long, device=dev))

        in_gts = self._anchors_inside(anchor_points, gt_boxes) & gt_mask[..., None]    # (B, M, A)
        # metric only where the anchor is inside the box
        overlaps = torch.zeros(b, m, a, dtype=pd_boxes.dtype, device=dev)
        cls_scores = torch.zeros(b, m, a, dtype=pd_scores.dtype, device=dev)
        bi, mi, ai = in_gts.nonzero(as_tuple=True)
        if bi.numel():
            cls_scores[bi, mi, ai] = pd_scores[bi, ai, gt_labels[bi, mi]]
            overlaps[bi, mi, ai] = bbox_ciou(gt_boxes[bi, mi], pd_boxes[bi, ai]).squeeze(-1).clamp_(0)
        align = cls_scores.pow(self.alpha) * overlaps.pow(self.beta)                  # (B, M, A)

        k = min(self.topk, a)
        top_idx = torch.topk(align, k, dim=-1).indices                                 # (B, M, k)
        is_top = torch.zeros_like(in_gts).scatter_(-1, top_idx, True)
        pos = is_top & in_gts                                                          # (B, M, A)

        # an anchor claimed by several boxes keeps the box of largest overlap
        multi = pos.sum(1) > 1                                                         # (B, A)
        if multi.any():
            best = overlaps.argmax(1)                                                  # (B, A)
            best_onehot = torch.zeros_like(pos).scatter_(1, best[:, None], True)
            pos = torch.where(multi[:, None], best_onehot & in_gts, pos)
        fg = pos.any(1)                                                                # (B, A)
        gt_index = pos.float().argmax(1)                                               # (B, A)

        batch = torch.arange(b, device=dev)[:, None]
        labels = gt_labels[batch, gt_index].clamp_(0, c - 1)                           # (B, A)
        boxes = gt_boxes[batch, gt_index]                                              # (B, A, 4)
        scores = torch.zeros(b, a, c, dtype=pd_scores.dtype, device=dev)
        scores.scatter_(2, labels[..., None], 1.0)
        scores *= fg[..., None]

        align = align * pos
        max_align = align.amax(-1, keepdim=True)                                       # (B, M, 1)
        max_iou = (overlaps * pos).amax(-1, keepdim=True)                              # (B, M, 1)
        norm = (align * max_iou / (max_align + self.eps)).amax(1)                      # (B, A)
        scores = scores * norm[..., None]
        return Assignment(labels * fg, boxes, scores, fg, gt_index * fg)

    def _anchors_inside(self, points: torch.Tensor, gt_boxes: torch.Tensor) -> torch.Tensor:
        """(B, M, A) True where anchor point lies strictly inside the box (margin eps)."""
        lt = points[None, None] - gt_boxes[..., None, :2]                              # (B, M, A, 2)
        rb = gt_boxes[..., None, 2:] - points[None, None]
        return torch.cat((lt, rb), -1).amin(-1) > 1e-9
