"""COCO-style detection metrics: AP at IoU 0.5 and averaged over 0.5:0.95, with 101-point
interpolated precision, per class and averaged over the classes present in the ground truth."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

IOU_THRESHOLDS: np.ndarray = np.linspace(0.5, 0.95, 10)
RECALL_POINTS: np.ndarray = np.linspace(0.0, 1.0, 101)


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of xyxy boxes (N, 4) and (M, 4) -> (N, M)."""
    a = np.asarray(a, float).reshape(-1, 4)
    b = np.asarray(b, float).reshape(-1, 4)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.clip(rb - lt, 0, None).prod(-1)
    area_a = (a[:, 2:] - a[:, :2]).clip(0).prod(-1)
    area_b = (b[:, 2:] - b[:, :2]).clip(0).prod(-1)
    return inter / np.maximum(area_a[:, None] + area_b[None] - inter, 1e-12)


def match_agnostic(pred_boxes: np.ndarray, gt_boxes: np.ndarray, iou_thr: float = 0.5) -> list[tuple[int, int]]:
    """Greedy one-to-one matching of predictions (sorted by confidence) to ground truth, any
    class: [(prediction index, ground-truth index)] with IoU >= iou_thr."""
    if len(pred_boxes) == 0 or len(gt_boxes) == 0:
        return []
    ious = iou_matrix(pred_boxes, gt_boxes)
    taken = np.zeros(len(gt_boxes), bool)
    pairs = []
    for i in range(len(pred_boxes)):
        cand = np.where(taken, -1.0, ious[i])
        j = int(cand.argmax())
        if cand[j] >= iou_thr:
            taken[j] = True
            pairs.append((i, j))
    return pairs


#: The report's confidence threshold of a "well detected" block.
REPORT_CONFIDENCE: float = 0.65


@dataclass
class ClassAccuracy:
    """The report's class accuracy: of the detections with confidence >= conf_threshold matched
    to a ground-truth box (IoU >= 0.5, any class), the fraction with the right class; and the
    recall at that threshold. Feed it one image at a time, predictions sorted by confidence."""

    conf_threshold: float = REPORT_CONFIDENCE
    matched: int = 0
    correct: int = 0
    ground_truth: int = 0

    def add(self, boxes: np.ndarray, scores: np.ndarray, classes: np.ndarray,
            gt_boxes: np.ndarray, gt_classes: np.ndarray) -> list[tuple[int, int]]:
        """Count one image; returns the matched pairs (index among the confident predictions,
        ground-truth index)."""
        hi = np.asarray(scores) >= self.conf_threshold
        pairs = match_agnostic(np.asarray(boxes).reshape(-1, 4)[hi], gt_boxes)
        confident = np.asarray(classes)[hi]
        self.ground_truth += len(gt_boxes)
        self.matched += len(pairs)
        self.correct += sum(int(confident[i] == gt_classes[j]) for i, j in pairs)
        return pairs

    @property
    def accuracy(self) -> float:
        return self.correct / max(self.matched, 1)

    @property
    def recall(self) -> float:
        return self.matched / max(self.ground_truth, 1)


def interpolated_ap(tp: np.ndarray, scores: np.ndarray, n_gt: int) -> float:
    """AP of detections (tp flags, scores) against n_gt boxes: precision made monotone, then
    averaged at 101 recall points (COCO)."""
    if n_gt == 0:
        return float("nan")
    if len(tp) == 0:
        return 0.0
    order = np.argsort(-scores, kind="stable")
    tps = np.cumsum(tp[order])
    fps = np.cumsum(~tp[order])
    recall = tps / n_gt
    precision = tps / np.maximum(tps + fps, 1e-12)
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    idx = np.searchsorted(recall, RECALL_POINTS, side="left")
    sampled = np.where(idx < len(precision), precision[np.minimum(idx, len(precision) - 1)], 0.0)
    return float(sampled.mean())


@dataclass
class DetectionEvaluator:
    """Accumulates images, then computes AP. Boxes xyxy in any one pixel frame per image."""

    num_classes: int
    _scores: list = field(default_factory=list)    # per class: list of arrays
    _tp: list = field(default_factory=list)        # per class: list of (D, T) bool arrays
    _n_gt: np.ndarray | None = None

    def __post_init__(self) -> None:
        self._scores = [[] for _ in range(self.num_classes)]
        self._tp = [[] for _ in range(self.num_classes)]
        self._n_gt = np.zeros(self.num_classes, dtype=np.int64)

    def add(self, pred_boxes: np.ndarray, pred_scores: np.ndarray, pred_classes: np.ndarray,
            gt_boxes: np.ndarray, gt_classes: np.ndarray) -> None:
        """One image: predictions (D, 4), (D,), (D,) and ground truth (G, 4), (G,)."""
        pred_boxes = np.asarray(pred_boxes, float).reshape(-1, 4)
        pred_scores = np.asarray(pred_scores, float).reshape(-1)
        pred_classes = np.asarray(pred_classes, int).reshape(-1)
        gt_boxes = np.asarray(gt_boxes, float).reshape(-1, 4)
        gt_classes = np.asarray(gt_classes, int).reshape(-1)
        for c in range(self.num_classes):
            d = pred_classes == c
            g = gt_classes == c
            self._n_gt[c] += int(g.sum())
            if not d.any():
                continue
            boxes, scores = pred_boxes[d], pred_scores[d]
            order = np.argsort(-scores, kind="stable")
            boxes, scores = boxes[order], scores[order]
            tp = np.zeros((len(boxes), len(IOU_THRESHOLDS)), dtype=bool)
            if g.any():
                ious = iou_matrix(boxes, gt_boxes[g])
                for t, thr in enumerate(IOU_THRESHOLDS):
                    taken = np.zeros(ious.shape[1], dtype=bool)
                    for i in range(len(boxes)):
                        cand = np.where(~taken & (ious[i] >= thr), ious[i], -1.0)
                        j = int(cand.argmax())
                        if cand[j] >= 0:
                            taken[j] = True
                            tp[i, t] = True
            self._scores[c].append(scores)
            self._tp[c].append(tp)

    def ap_table(self) -> np.ndarray:
        """(num_classes, 10) AP per class and IoU threshold; NaN for classes with no ground truth."""
        table = np.full((self.num_classes, len(IOU_THRESHOLDS)), np.nan)
        for c in range(self.num_classes):
            if self._n_gt[c] == 0:
                continue
            scores = np.concatenate(self._scores[c]) if self._scores[c] else np.zeros(0)
            tp = np.concatenate(self._tp[c]) if self._tp[c] else np.zeros((0, len(IOU_THRESHOLDS)), bool)
            for t in range(len(IOU_THRESHOLDS)):
                table[c, t] = interpolated_ap(tp[:, t], scores, int(self._n_gt[c]))
        return table

    def summary(self) -> dict:
        """map50, map50_95 (means over classes with ground truth), ap50 and ap50_95 per class."""
        table = self.ap_table()
        present = ~np.isnan(table[:, 0])
        return {
            "map50": float(np.mean(table[present, 0])) if present.any() else 0.0,
            "map50_95": float(np.mean(table[present].mean(1))) if present.any() else 0.0,
            "ap50_per_class": [None if np.isnan(v) else float(v) for v in table[:, 0]],
            "ap50_95_per_class": [None if np.isnan(r[0]) else float(r.mean()) for r in table],
            "n_gt_per_class": [int(n) for n in self._n_gt],
        }

    def precision_confidence(self, thresholds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Precision at IoU 0.5 of the detections with confidence >= each threshold:
        per class (num_classes, T) (NaN where a class has no detection left) and over all
        classes (T,)."""
        thresholds = np.asarray(thresholds, float)
        per_class = np.full((self.num_classes, len(thresholds)), np.nan)
        all_tp = np.zeros(len(thresholds))
        all_n = np.zeros(len(thresholds))
        for c in range(self.num_classes):
            if not self._scores[c]:
                continue
            s = np.concatenate(self._scores[c])
            tp = np.concatenate(self._tp[c])[:, 0]
            for k, t in enumerate(thresholds):
                sel = s >= t
                n = int(sel.sum())
                if n:
                    per_class[c, k] = tp[sel].mean()
                    all_tp[k] += tp[sel].sum()
                    all_n[k] += n
        return per_class, np.where(all_n > 0, all_tp / np.maximum(all_n, 1), np.nan)
