"""A loaded Detector (one or two stages) measured on a split of the data set, image by image.

The images of the data set are already the network's input crops, so `predict_input` runs on
them directly. Same figures and protocol as train.evaluate (one class per place, confidence
>= 0.001, class-agnostic NMS at the detector's IoU), which measures a bare network.
"""
from __future__ import annotations

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector.dataset import BlockDataset
from ur5_block_sorter.detector.inference import Detector
from ur5_block_sorter.detector.metrics import ClassAccuracy, DetectionEvaluator


def evaluate_detector(detector: Detector, data: BlockDataset, refine_classes: bool = True,
                      conf_threshold: float = 0.001) -> dict:
    """mAP summary of DetectionEvaluator plus the report's class accuracy at confidence 0.65
    ("class_accuracy") and the recall there ("recall_065")."""
    ev = DetectionEvaluator(len(CLASS_NAMES))
    acc = ClassAccuracy()
    for img, gt_boxes, gt_classes in zip(data.images, data.boxes, data.classes):
        b, s, c = detector.predict_input(img, conf_threshold, refine_classes)
        ev.add(b, s, c, gt_boxes, gt_classes)
        acc.add(b, s, c, gt_boxes, gt_classes)
    return {**ev.summary(), "class_accuracy": acc.accuracy, "recall_065": acc.recall}
