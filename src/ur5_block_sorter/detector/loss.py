"""The detection loss of YOLOv8: BCE on soft class targets, CIoU and distribution focal loss
(DFL) on the boxes of the positives, each normalised by the sum of the target scores."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn
import torch.nn.functional as F

from ur5_block_sorter.detector.assigner import TaskAlignedAssigner
from ur5_block_sorter.detector.boxes import bbox2dist, bbox_ciou, dist2bbox, make_anchors


@dataclass(frozen=True)
class LossWeights:
    """Gains of the three terms (YOLOv8's defaults)."""

    box: float = 7.5
    cls: float = 0.5
    dfl: float = 1.5


def distribution_focal_loss(pred_dist: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """DFL (Li et al., 2020). pred_dist (N, 4, R) logits, target (N, 4) continuous distances in
    [0, R-1) grid units -> (N,) loss: cross-entropy to the two neighbouring bins, weighted by
    their distance to the target, averaged over the 4 sides."""
    left = target.long()
    right = left + 1
    wl = right.float() - target
    wr = 1.0 - wl
    r = pred_dist.shape[-1]
    logp = F.log_softmax(pred_dist.view(-1, r), -1)                        # (N*4, R)
    loss = -(logp.gather(1, left.view(-1, 1)).squeeze(1) * wl.view(-1)
             + logp.gather(1, right.view(-1, 1)).squeeze(1) * wr.view(-1))
    return loss.view(-1, 4).mean(-1)


class DetectionLoss(nn.Module):
    """Loss of a YoloDetector's raw outputs against padded ground truth.

    Targets: a (N, 6) tensor of rows (image index in batch, class, x1, y1, x2, y2) in input pixels.
    Returns (total loss scaled by the batch size, detached (box, cls, dfl) components).
    """

    def __init__(self, num_classes: int, reg_max: int = 16, strides: tuple[int, ...] = (8, 16, 32),
                 weights: LossWeights = LossWeights(), topk: int = 10):
        super().__init__()
        self.nc, self.reg_max, self.strides, self.w = num_classes, reg_max, list(strides), weights
        self.assigner = TaskAlignedAssigner(num_classes, topk=topk)
        self.register_buffer("bins", torch.arange(reg_max, dtype=torch.float32), persistent=False)

    def forward(self, box_logits: torch.Tensor, cls_logits: torch.Tensor, shapes: list[tuple[int, int]],
                targets: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b, a, _ = box_logits.shape
        dev, dtype = box_logits.device, box_logits.dtype
        points, strides = make_anchors(shapes, self.strides, dev, dtype)            # (A, 2), (A, 1)

        gt_labels, gt_boxes, gt_mask = self._pad_targets(targets, b, dev)          # (B, M), (B, M, 4), (B, M)
        dist = box_logits.view(b, a, 4, self.reg_max)
        pred_boxes = dist2bbox(dist.softmax(-1) @ self.bins.to(dtype), points)     # (B, A, 4) grid units

        asg = self.assigner(cls_logits.detach().sigmoid(), (pred_boxes.detach() * strides).to(gt_boxes.dtype),
                            points * strides, gt_labels, gt_boxes, gt_mask)
        score_sum = max(asg.scores.sum().item(), 1.0)

        loss_cls = F.binary_cross_entropy_with_logits(cls_logits, asg.scores.to(dtype), reduction="sum") / score_sum
        loss_box = torch.zeros((), device=dev)
        loss_dfl = torch.zeros((), device=dev)
        fg = asg.fg_mask
        if fg.any():
            weight = asg.scores.sum(-1)[fg]                                        # (P,)
            tgt = asg.boxes / strides                                              # (B, A, 4) grid units
            ciou = bbox_ciou(pred_boxes[fg], tgt[fg]).squeeze(-1)
            loss_box = ((1.0 - ciou) * weight).sum() / score_sum
            tgt_dist = bbox2dist(points, tgt, self.reg_max - 1)                    # (B, A, 4)
            loss_dfl = (distribution_focal_loss(dist[fg], tgt_dist[fg]) * weight).sum() / score_sum
        parts = torch.stack((loss_box * self.w.box, loss_cls * self.w.cls, loss_dfl * self.w.dfl))
        return parts.sum() * b, parts.detach()

    @staticmethod
    def _pad_targets(targets: torch.Tensor, batch: int, dev: torch.device
                     ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(N, 6) rows -> labels (B, M), boxes (B, M, 4), mask (B, M) with M the most boxes in an image."""
        if targets.numel() == 0:
            return (torch.zeros(batch, 0, dtype=torch.long, device=dev), torch.zeros(batch, 0, 4, device=dev),
                    torch.zeros(batch, 0, dtype=torch.bool, device=dev))
        idx = targets[:, 0].long()
        counts = torch.bincount(idx, minlength=batch)
        m = int(counts.max())
        labels = torch.zeros(batch, m, dtype=torch.long, device=dev)
        boxes = torch.zeros(batch, m, 4, device=dev)
        mask = torch.zeros(batch, m, dtype=torch.bool, device=dev)
        order = torch.argsort(idx, stable=True)
        idx_sorted = idx[order]
        starts = torch.cumsum(counts, 0) - counts
        slot = torch.arange(len(idx), device=dev) - starts[idx_sorted]
        labels[idx_sorted, slot] = targets[order, 1].long()
        boxes[idx_sorted, slot] = targets[order, 2:6].float()
        mask[idx_sorted, slot] = True
        return labels, boxes, mask
