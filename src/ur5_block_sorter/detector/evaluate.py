"""A loaded Detector (one or two stages) measured on a split of the data set, image by image.

The images of the data set are already the network's input crops, so the stages run on them
directly. Same figures and protocol as train.evaluate (one class per place, confidence
>= 0.001, class-agnostic NMS at the detector's IoU), which measures a bare network in batches
during training.
"""
from __future__ import annotations

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector.dataset import BlockDataset
from ur5_block_sorter.detector.inference import Detector
from ur5_block_sorter.detector.metrics import ClassAccuracy, DetectionEvaluator


class _Figures:
    """mAP (DetectionEvaluator) and the report's class accuracy at 0.65 of one set of classes."""

    def __init__(self) -> None:
        self.ev = DetectionEvaluator(len(CLASS_NAMES))
        self.acc = ClassAccuracy()

    def add(self, boxes, scores, classes, gt_boxes, gt_classes) -> None:
        self.ev.add(boxes, scores, classes, gt_boxes, gt_classes)
        self.acc.add(boxes, scores, classes, gt_boxes, gt_classes)

    def summary(self) -> dict:
        return {**self.ev.summary(), "class_accuracy": self.acc.accuracy, "recall_065": self.acc.recall}


def evaluate_detector(detector: Detector, data: BlockDataset, conf_threshold: float = 0.001) -> dict[str, dict]:
    """{"first_stage": figures of the network's classes, "two_stages": figures of the classes
    after the classifier (only with a classifier loaded)}; each the mAP summary of
    DetectionEvaluator plus "class_accuracy" and "recall_065". One network run per image."""
    first, both = _Figures(), _Figures()
    for img, gt_boxes, gt_classes in zip(data.images, data.boxes, data.classes):
        boxes, scores, probs = detector.first_stage(img, conf_threshold)
        first.add(boxes, scores, probs.argmax(1), gt_boxes, gt_classes)
        if detector.classifier is not None:
            both.add(boxes, scores, detector.second_stage(img, boxes, probs), gt_boxes, gt_classes)
    out = {"first_stage": first.summary()}
    if detector.classifier is not None:
        out["two_stages"] = both.summary()
    return out
