"""A YOLO-layout data set of table crops, held in memory, with seeded augmented sampling.

Layout (what scripts/make_dataset writes): <root>/data.yaml, <root>/images/<split>/<name>.png,
<root>/labels/<split>/<name>.txt with one line per block: `class cx cy w h`, normalised to the
image. The images are the network input crops (crop.py), so no resizing happens at load.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch
import yaml

from ur5_block_sorter.detector.augment import AugmentConfig, mosaic, photometric_and_flip

SPLITS: tuple[str, ...] = ("train", "val", "test")


def read_labels(path: Path, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """YOLO label file -> (boxes (N, 4) xyxy pixels float32, classes (N,) int64)."""
    rows = []
    if path.exists():
        for line_no, line in enumerate(path.read_text().splitlines(), 1):
            if not line.strip():
                continue
            parts = line.split()
            if len(parts) != 5:
                raise ValueError(f"{path}:{line_no}: expected 'class cx cy w h', got {line!r}")
            rows.append([float(p) for p in parts])
    if not rows:
        return np.zeros((0, 4), np.float32), np.zeros(0, np.int64)
    a = np.array(rows, dtype=np.float64)
    cx, cy, bw, bh = a[:, 1] * w, a[:, 2] * h, a[:, 3] * w, a[:, 4] * h
    boxes = np.stack((cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2), 1).astype(np.float32)
    return boxes, a[:, 0].astype(np.int64)


def format_labels(boxes: np.ndarray, classes: np.ndarray, w: int, h: int) -> str:
    """(N, 4) xyxy pixel boxes and classes -> the text of a YOLO label file."""
    lines = []
    for (x1, y1, x2, y2), c in zip(np.asarray(boxes, float), np.asarray(classes, int)):
        lines.append(f"{c} {(x1 + x2) / 2 / w:.6f} {(y1 + y2) / 2 / h:.6f} {(x2 - x1) / w:.6f} {(y2 - y1) / h:.6f}")
    return "\n".join(lines) + ("\n" if lines else "")


def load_data_yaml(root: Path) -> dict:
    """The data set's description (names, nc, crop, seeds); FileNotFoundError if absent."""
    path = Path(root) / "data.yaml"
    if not path.exists():
        raise FileNotFoundError(f"no data set at {root} (missing data.yaml); run scripts/make_dataset first")
    return yaml.safe_load(path.read_text())


class BlockDataset:
    """One split of the data set, images decoded once into memory (about 0.85 MB each)."""

    def __init__(self, root: str | Path, split: str, limit: int | None = None):
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        self.root = Path(root)
        self.meta = load_data_yaml(self.root)
        files = sorted((self.root / "images" / split).glob("*.png"))
        if limit is not None:
            files = files[:limit]
        if not files:
            raise FileNotFoundError(f"no images in {self.root / 'images' / split}")
        self.names = [f.stem for f in files]
        self.images: list[np.ndarray] = []
        self.boxes: list[np.ndarray] = []
        self.classes: list[np.ndarray] = []
        for f in files:
            img = cv2.imread(str(f), cv2.IMREAD_COLOR)
            if img is None:
                raise ValueError(f"cannot read image {f}")
            img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
            b, c = read_labels(self.root / "labels" / split / f"{f.stem}.txt", img.shape[1], img.shape[0])
            self.images.append(img)
            self.boxes.append(b)
            self.classes.append(c)

    def __len__(self) -> int:
        return len(self.images)

    def sample(self, i: int, rng: np.random.Generator | None = None, cfg: AugmentConfig | None = None,
               use_mosaic: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Image i as (image, boxes xyxy px, classes); augmented when rng and cfg are given."""
        img, boxes, classes = self.images[i], self.boxes[i], self.classes[i]
        if rng is None or cfg is None:
            return img, boxes, classes
        h, w = img.shape[:2]
        if use_mosaic and rng.random() < cfg.mosaic:
            others = rng.integers(0, len(self), 3)
            picks = [(img, boxes, classes)] + [(self.images[j], self.boxes[j], self.classes[j]) for j in others]
            img, boxes, classes = mosaic(picks, w, h, rng, cfg)
        img, boxes = photometric_and_flip(img, boxes, rng, cfg)
        return img, boxes, classes


def collate(samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> tuple[torch.Tensor, torch.Tensor]:
    """Samples of one size -> images (B, 3, H, W) float in [0, 1], targets (N, 6) rows
    (image index, class, x1, y1, x2, y2) in pixels."""
    imgs = torch.from_numpy(np.stack([s[0] for s in samples])).permute(0, 3, 1, 2).float().div_(255.0)
    rows = [np.concatenate((np.full((len(b), 1), i), c.reshape(-1, 1), b), 1)
            for i, (_, b, c) in enumerate(samples)]
    targets = torch.from_numpy(np.concatenate(rows).astype(np.float32)) if rows else torch.zeros(0, 6)
    return imgs.contiguous(memory_format=torch.channels_last), targets.reshape(-1, 6)
