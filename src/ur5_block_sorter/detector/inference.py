"""Inference: load the weights once, crop the table region, run the network, decode and
suppress duplicates with OpenCV's NMS, then let the box classifier re-read each box's class
(classifier.py). No ROS here.

    det = Detector()                  # the shipped weights, CPU
    dets = det.predict(image_rgb)     # list[Detection], boxes in full-image pixels, best first
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from ur5_block_sorter import paths
from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector.classifier import (DEFAULT_CLASSIFIER_WEIGHTS, BoxClassifier,
                                                  fuse_class_probs)
from ur5_block_sorter.detector.crop import CROP_NORM, INPUT_SIZE, CropTransform, crop_table
from ur5_block_sorter.detector.model import ModelConfig, YoloDetector, fuse_conv_bn

#: The shipped weights (fp16 state dict with its configuration).
DEFAULT_WEIGHTS: Path = paths.models_dir() / "detector" / "detector.pt"


@dataclass(frozen=True)
class Detection:
    """One detected block: class, confidence in [0, 1], box (x1, y1, x2, y2) in full-image pixels."""

    class_name: str
    confidence: float
    box_xyxy: tuple[float, float, float, float]


def save_weights(path: str | Path, model: YoloDetector, extra: dict | None = None, half: bool = True) -> None:
    """Write a weights file: the model configuration, the state dict (fp16 by default), the crop,
    the input size and the class names, plus `extra` (training facts)."""
    state = {k: (v.half() if half and v.is_floating_point() else v).detach().cpu()
             for k, v in model.state_dict().items()}
    torch.save({"format": "ur5_block_sorter.detector/1", "model_config": model.cfg.to_dict(),
                "state_dict": state, "input_size": list(INPUT_SIZE), "crop_norm": list(CROP_NORM),
                "class_names": list(CLASS_NAMES), "extra": extra or {}}, str(path))


def load_model(path: str | Path, device: str | torch.device = "cpu") -> tuple[YoloDetector, dict]:
    """A YoloDetector (float32, eval mode) from a weights file or a training checkpoint."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"detector weights not found: {path}")
    blob = torch.load(str(path), map_location="cpu", weights_only=True)
    if "model_config" not in blob:
        raise ValueError(f"{path} is not a detector weights file (no model_config)")
    state = blob.get("state_dict") or blob.get("ema") or blob.get("model")
    names = blob.get("class_names", list(CLASS_NAMES))
    if list(names) != list(CLASS_NAMES):
        raise ValueError(f"{path} was trained for classes {names}, expected {list(CLASS_NAMES)}")
    model = YoloDetector(ModelConfig(**blob["model_config"]))
    model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in state.items()})
    return model.to(device).eval(), blob


def select_boxes(boxes: torch.Tensor, probs: torch.Tensor, conf_threshold: float, iou_threshold: float,
                 max_det: int = 100, pre_nms: int = 1000, agnostic: bool = True) -> np.ndarray:
    """One image's decoded outputs boxes (A, 4) xyxy px, probs (A, C) -> the indices (K,) of the
    kept anchors, best score first, after the confidence filter and NMS (OpenCV; one box per
    place whatever its class when agnostic, else per class)."""
    scores, classes = probs.max(-1)
    cand = torch.nonzero(scores >= conf_threshold).reshape(-1).cpu().numpy()
    s = scores[cand].float().cpu().numpy()
    if len(s) > pre_nms:
        top = np.argpartition(-s, pre_nms)[:pre_nms]
        cand, s = cand[top], s[top]
    if len(s) == 0:
        return np.zeros(0, np.int64)
    b = boxes[cand].float().cpu().numpy()
    xywh = np.concatenate((b[:, :2], b[:, 2:] - b[:, :2]), 1).astype(np.float32)
    if agnostic:
        idx = cv2.dnn.NMSBoxes(xywh.tolist(), s.tolist(), conf_threshold, iou_threshold)
    else:
        c = classes[cand].cpu().numpy()
        idx = cv2.dnn.NMSBoxesBatched(xywh.tolist(), s.tolist(), c.astype(np.int32).tolist(),
                                      conf_threshold, iou_threshold)
    idx = np.asarray(idx, dtype=np.int64).reshape(-1)
    idx = idx[np.argsort(-s[idx], kind="stable")][:max_det]
    return cand[idx].astype(np.int64)


def postprocess(boxes: torch.Tensor, probs: torch.Tensor, conf_threshold: float, iou_threshold: float,
                max_det: int = 100, pre_nms: int = 1000, agnostic: bool = True
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One image's decoded outputs boxes (A, 4) xyxy px, probs (A, C) -> kept (boxes (K, 4),
    scores (K,), classes (K,)) sorted by score (the anchors of `select_boxes`)."""
    keep = select_boxes(boxes, probs, conf_threshold, iou_threshold, max_det, pre_nms, agnostic)
    scores, classes = probs[keep].max(-1)
    return (boxes[keep].float().cpu().numpy().reshape(-1, 4), scores.float().cpu().numpy(),
            classes.cpu().numpy().astype(np.int64))


def postprocess_multi_label(boxes: torch.Tensor, probs: torch.Tensor, conf_threshold: float = 0.001,
                            iou_threshold: float = 0.7, max_det: int = 300, pre_nms: int = 3000
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The validation protocol of YOLOv8's own tooling (the one behind the report's mAP): every
    (place, class) pair scoring >= conf_threshold is a candidate, so one place may keep a box
    for each of several classes; class-aware NMS at iou_threshold; at most max_det boxes.

    For measuring mAP only: the system uses `postprocess` (one class per place)."""
    anchor, cls = torch.nonzero(probs >= conf_threshold, as_tuple=True)
    scores = probs[anchor, cls]
    if len(scores) > pre_nms:
        top = torch.topk(scores, pre_nms).indices
        anchor, cls, scores = anchor[top], cls[top], scores[top]
    if len(scores) == 0:
        return np.zeros((0, 4), np.float32), np.zeros(0, np.float32), np.zeros(0, np.int64)
    b = boxes[anchor].float().cpu().numpy()
    s, c = scores.float().cpu().numpy(), cls.cpu().numpy().astype(np.int64)
    xywh = np.concatenate((b[:, :2], b[:, 2:] - b[:, :2]), 1).astype(np.float32)
    idx = cv2.dnn.NMSBoxesBatched(xywh.tolist(), s.tolist(), c.astype(np.int32).tolist(),
                                  conf_threshold, iou_threshold)
    idx = np.asarray(idx, dtype=np.int64).reshape(-1)
    idx = idx[np.argsort(-s[idx], kind="stable")][:max_det]
    return b[idx], s[idx], c[idx]


def image_boxes(tf: CropTransform, input_boxes: np.ndarray, image_shape: tuple[int, ...]) -> np.ndarray:
    """Boxes (K, 4) xyxy in network-input pixels -> full-image pixels, clipped to the image."""
    full = tf.to_full(input_boxes)
    h, w = image_shape[:2]
    full[:, [0, 2]] = full[:, [0, 2]].clip(0, w)
    full[:, [1, 3]] = full[:, [1, 3]].clip(0, h)
    return full


class Detector:
    """The block detector. Loads its weights once; `predict` takes a full camera image.

    Two stages by default: the YOLO network finds the boxes, and the box classifier
    (classifier.py) re-reads each kept box's class with it (the class is the vote of the two,
    the confidence stays the network's). `classifier_path=None` runs the network alone."""

    def __init__(self, weights_path: str | Path | None = None, conf_threshold: float = 0.25,
                 iou_threshold: float = 0.6, device: str = "cpu", num_threads: int | None = None,
                 classifier_path: str | Path | None = DEFAULT_CLASSIFIER_WEIGHTS):
        if not 0.0 <= conf_threshold <= 1.0 or not 0.0 < iou_threshold <= 1.0:
            raise ValueError(f"thresholds out of range: conf {conf_threshold}, iou {iou_threshold}")
        if num_threads is not None:
            torch.set_num_threads(int(num_threads))
        self.weights_path = Path(weights_path) if weights_path is not None else DEFAULT_WEIGHTS
        model, blob = load_model(self.weights_path, device)
        self.model = fuse_conv_bn(model).to(memory_format=torch.channels_last)
        self.input_size: tuple[int, int] = tuple(blob.get("input_size", INPUT_SIZE))
        self.info: dict = blob.get("extra", {})
        self.device = torch.device(device)
        self.conf_threshold, self.iou_threshold = conf_threshold, iou_threshold
        self.classifier = BoxClassifier(classifier_path, device) if classifier_path is not None else None

    @torch.inference_mode()
    def _decode(self, input_rgb: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """Network-input crop (h, w, 3) uint8 -> decoded boxes (A, 4) xyxy input px, probs (A, C)."""
        x = torch.from_numpy(np.ascontiguousarray(input_rgb)).to(self.device)
        x = x.permute(2, 0, 1)[None].float().div_(255.0).contiguous(memory_format=torch.channels_last)
        boxes, probs = self.model.decode(*self.model(x))
        return boxes[0], probs[0]

    def first_stage(self, input_rgb: np.ndarray, conf_threshold: float | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The network on a network-input crop (h, w, 3) uint8 -> the kept boxes (K, 4) input px,
        their scores (K,) and class probabilities (K, C), best first."""
        boxes, probs = self._decode(input_rgb)
        conf = self.conf_threshold if conf_threshold is None else conf_threshold
        keep = select_boxes(boxes, probs, conf, self.iou_threshold)
        kept_probs = probs[keep].float().cpu().numpy().reshape(-1, probs.shape[-1])
        kept_boxes = boxes[keep].float().cpu().numpy().reshape(-1, 4)
        scores = kept_probs.max(1) if len(keep) else np.zeros(0, np.float32)
        return kept_boxes, scores.astype(np.float32), kept_probs

    def second_stage(self, input_rgb: np.ndarray, boxes: np.ndarray, probs: np.ndarray) -> np.ndarray:
        """The classes (K,) of the first stage's boxes (K, 4) and probabilities (K, C): the two
        stages' vote, or the network's own classes when no classifier is loaded."""
        if self.classifier is None or len(boxes) == 0:
            return probs.argmax(1).astype(np.int64)
        return fuse_class_probs(self.classifier.probs(input_rgb, boxes), probs).astype(np.int64)

    def predict_input(self, input_rgb: np.ndarray, conf_threshold: float | None = None,
                      refine_classes: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Run on a network-input crop (h, w, 3) uint8 -> (boxes (K, 4) input px, scores, classes).
        With refine_classes (and a classifier loaded) the classes are the two stages' vote."""
        boxes, scores, probs = self.first_stage(input_rgb, conf_threshold)
        classes = self.second_stage(input_rgb, boxes, probs) if refine_classes else probs.argmax(1).astype(np.int64)
        return boxes, scores, classes

    def raw_outputs(self, image_rgb: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, CropTransform]:
        """The network's decoded outputs for a full camera image before any filtering: boxes
        (A, 4) xyxy in input pixels, class probabilities (A, C), and the crop's transform
        (`to_full` maps input-pixel boxes to the image). For evaluation protocols; the first
        stage only (no classifier)."""
        crop, tf = crop_table(image_rgb, self.input_size)
        boxes, probs = self._decode(crop)
        return boxes, probs, tf

    def predict(self, image_rgb: np.ndarray, conf_threshold: float | None = None,
                refine_classes: bool = True) -> list[Detection]:
        """Detect the blocks of a full camera image (H, W, 3) uint8 RGB with the default field of
        view, any size. Returns detections sorted by confidence, descending, boxes in its pixels.
        refine_classes=False gives the first stage's classes (for comparison)."""
        crop, tf = crop_table(image_rgb, self.input_size)
        boxes, scores, classes = self.predict_input(crop, conf_threshold, refine_classes)
        full = image_boxes(tf, boxes, np.asarray(image_rgb).shape)
        return [Detection(CLASS_NAMES[int(c)], float(s), tuple(float(v) for v in b))
                for b, s, c in zip(full, scores, classes)]
