"""The second stage of the detector: a small CNN that re-reads the class of each detected box.

Why: the detector's 760k-parameter network finds the blocks well (mAP50 ~0.98) but confuses
classes that differ only in a detail of the top (X2-Y2-Z2 vs X2-Y2-Z2-FILLET, X1-Y3-Z2 vs
X1-Y3-Z2-FILLET) or in size at the far edge of the table. A network that looks at one block at
a time, at its own resolution, with the box's place and size in the image (the perspective of a
fixed camera) as extra inputs, separates them much better, for a few milliseconds a frame.
(YOLOv5's tooling has the same option: a classifier applied to the detector's boxes.)

The class of a box is then the argmax of p_classifier * p_detector ** DETECTOR_PROB_POWER: the
two networks vote, the classifier with more weight (the power was chosen on the data set's
val split, see the model card). The confidence of a box stays the detector's.

Patches: a square window around the box (side 1.25 x its long side + 4 px, so the block keeps
its aspect ratio and a little surround), resampled to PATCH_SIZE pixels, cut from the
detector's input image (the table crop, crop.py). No ROS, no I/O here but the weights file.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn

from ur5_block_sorter import paths
from ur5_block_sorter.block_classes import CLASS_NAMES

#: The shipped classifier weights (fp16 state dict with its configuration).
DEFAULT_CLASSIFIER_WEIGHTS: Path = paths.models_dir() / "detector" / "classifier.pt"
#: Weight of the detector's class probabilities in the vote (p_cls * p_det ** power).
DETECTOR_PROB_POWER: float = 0.25
#: Window side = WINDOW_GAIN * long side of the box + WINDOW_MARGIN_PX.
WINDOW_GAIN: float = 1.25
WINDOW_MARGIN_PX: float = 4.0
#: Scale of the box sizes fed to the network (pixels of the input image / this).
SIZE_SCALE_PX: float = 64.0
N_GEOMETRY: int = 4
FORMAT = "ur5_block_sorter.classifier/1"


@dataclass(frozen=True)
class ClassifierConfig:
    """Network shape: patch side in pixels, channels of the four stages, hidden units."""

    patch_size: int = 48
    widths: tuple[int, int, int, int] = (24, 32, 64, 128)
    hidden: int = 96
    dropout: float = 0.1
    num_classes: int = len(CLASS_NAMES)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["widths"] = list(self.widths)
        return d

    @staticmethod
    def from_dict(d: dict) -> "ClassifierConfig":
        d = dict(d)
        d["widths"] = tuple(d["widths"])
        return ClassifierConfig(**d)


def box_geometry(boxes_xyxy: np.ndarray, image_wh: tuple[int, int]) -> np.ndarray:
    """(N, 4) boxes in input-image pixels -> (N, 4) float32 features: centre x / image width,
    centre y / image height, box width and height in SIZE_SCALE_PX units."""
    b = np.asarray(boxes_xyxy, np.float64).reshape(-1, 4)
    w, h = image_wh
    return np.stack(((b[:, 0] + b[:, 2]) / 2 / w, (b[:, 1] + b[:, 3]) / 2 / h,
                     (b[:, 2] - b[:, 0]) / SIZE_SCALE_PX, (b[:, 3] - b[:, 1]) / SIZE_SCALE_PX), 1).astype(np.float32)


def box_patches(image_rgb: np.ndarray, boxes_xyxy: np.ndarray, patch_size: int) -> np.ndarray:
    """The square windows of the boxes (N, 4) xyxy pixels of `image_rgb` (H, W, 3) uint8,
    resampled to (N, patch_size, patch_size, 3) uint8; beyond the image the edge is repeated."""
    b = np.asarray(boxes_xyxy, np.float64).reshape(-1, 4)
    out = np.empty((len(b), patch_size, patch_size, 3), np.uint8)
    for k, (x1, y1, x2, y2) in enumerate(b):
        side = WINDOW_GAIN * max(x2 - x1, y2 - y1, 1.0) + WINDOW_MARGIN_PX
        s = patch_size / side
        cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
        # Pixel centres: output pixel i samples input x = cx + (i + 0.5 - P/2) / s - 0.5.
        m = np.array([[s, 0, patch_size / 2 - s * (cx - 0.5) - 0.5],
                      [0, s, patch_size / 2 - s * (cy - 0.5) - 0.5]], np.float32)
        out[k] = cv2.warpAffine(image_rgb, m, (patch_size, patch_size), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_REPLICATE)
    return out


def patches_to_tensor(patches: np.ndarray) -> torch.Tensor:
    """(N, P, P, 3) uint8 -> (N, 3, P, P) float in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(patches)).permute(0, 3, 1, 2).float().div_(255.0)


def _conv(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm2d(c_out), nn.SiLU())


class BlockClassifier(nn.Module):
    """Patch (N, 3, P, P) in [0, 1] and geometry (N, 4) -> class logits (N, C).

    Four stages of two 3x3 convolutions (the last three start with stride 2), global average
    pooling, then a two-layer head that also sees the box's place and size."""

    def __init__(self, cfg: ClassifierConfig = ClassifierConfig()):
        super().__init__()
        self.cfg = cfg
        w = cfg.widths
        self.features = nn.Sequential(
            _conv(3, w[0], 1),
            _conv(w[0], w[1], 2), _conv(w[1], w[1], 1),
            _conv(w[1], w[2], 2), _conv(w[2], w[2], 1),
            _conv(w[2], w[3], 2), _conv(w[3], w[3], 1),
            nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.head = nn.Sequential(nn.Linear(w[3] + N_GEOMETRY, cfg.hidden), nn.SiLU(),
                                  nn.Dropout(cfg.dropout), nn.Linear(cfg.hidden, cfg.num_classes))

    def forward(self, patches: torch.Tensor, geometry: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat((self.features(patches), geometry), 1))


def fuse_class_probs(classifier_probs: np.ndarray, detector_probs: np.ndarray,
                     power: float = DETECTOR_PROB_POWER) -> np.ndarray:
    """The vote of the two stages: (N, C) probabilities each -> (N,) class indices."""
    d = np.clip(np.asarray(detector_probs, np.float64), 1e-9, 1.0)
    return np.argmax(np.log(np.clip(classifier_probs, 1e-12, 1.0)) + power * np.log(d), axis=1)


def save_classifier(path: str | Path, model: BlockClassifier, extra: dict | None = None) -> None:
    """Write the fp16 weights with the configuration and the class names."""
    state = {k: (v.half() if v.is_floating_point() else v).detach().cpu() for k, v in model.state_dict().items()}
    torch.save({"format": FORMAT, "config": model.cfg.to_dict(), "state_dict": state,
                "class_names": list(CLASS_NAMES), "extra": extra or {}}, str(path))


def load_classifier(path: str | Path, device: str | torch.device = "cpu") -> tuple[BlockClassifier, dict]:
    """A BlockClassifier (float32, eval mode) from a weights file or a training checkpoint."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"classifier weights not found: {path}")
    blob = torch.load(str(path), map_location="cpu", weights_only=True)
    if blob.get("format") != FORMAT:
        raise ValueError(f"{path} is not a block classifier file (format {blob.get('format')!r})")
    if list(blob.get("class_names", [])) != list(CLASS_NAMES):
        raise ValueError(f"{path} was trained for classes {blob.get('class_names')}, expected {list(CLASS_NAMES)}")
    model = BlockClassifier(ClassifierConfig.from_dict(blob["config"]))
    model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in blob["state_dict"].items()})
    return model.to(device).eval(), blob


class BoxClassifier:
    """The loaded classifier: class probabilities of boxes of a detector input image."""

    def __init__(self, weights_path: str | Path = DEFAULT_CLASSIFIER_WEIGHTS, device: str = "cpu"):
        self.weights_path = Path(weights_path)
        self.model, blob = load_classifier(self.weights_path, device)
        self.info: dict = blob.get("extra", {})
        self.device = torch.device(device)

    @torch.inference_mode()
    def probs(self, input_rgb: np.ndarray, boxes_xyxy: np.ndarray) -> np.ndarray:
        """(N, 4) boxes in pixels of `input_rgb` (the detector's input crop) -> (N, C) probabilities."""
        boxes = np.asarray(boxes_xyxy, np.float32).reshape(-1, 4)
        if len(boxes) == 0:
            return np.zeros((0, self.model.cfg.num_classes), np.float32)
        h, w = input_rgb.shape[:2]
        x = patches_to_tensor(box_patches(input_rgb, boxes, self.model.cfg.patch_size)).to(self.device)
        g = torch.from_numpy(box_geometry(boxes, (w, h))).to(self.device)
        return torch.softmax(self.model(x, g), 1).float().cpu().numpy()
