"""Training of the box classifier (classifier.py) on the detector's data set.

Every labelled box of the training split is one example, drawn afresh each epoch with the
errors a detector's box has (centre shifted and sides scaled by a few per cent), a left-right
flip (p 0.5; the centre's x mirrors with it) and a change of brightness, contrast and
saturation of the patch. Reproducible from the seed: epoch e draws from seed + e, so a resumed
run ends with the same weights as an uninterrupted one. A checkpoint after every epoch.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch import nn

from ur5_block_sorter.detector.classifier import (BlockClassifier, ClassifierConfig, box_geometry,
                                                  box_patches, patches_to_tensor, save_classifier)
from ur5_block_sorter.detector.dataset import BlockDataset


@dataclass(frozen=True)
class PatchAugment:
    """Spread of the box errors (fractions of the box side) and of the colour changes."""

    centre_sigma: float = 0.04
    log_size_sigma: float = 0.05
    flip: float = 0.5
    brightness: tuple[float, float] = (0.6, 1.4)
    offset: float = 0.1
    saturation: tuple[float, float] = (0.4, 1.6)


@dataclass(frozen=True)
class ClassifierTrainConfig:
    data: str = "datasets/blocks"
    out_dir: str = "models/detector/checkpoints/classifier"
    epochs: int = 30
    batch: int = 64
    lr: float = 3e-3
    weight_decay: float = 5e-4
    label_smoothing: float = 0.05
    seed: int = 0
    threads: int = 2
    model: ClassifierConfig = field(default_factory=ClassifierConfig)
    aug: PatchAugment = field(default_factory=PatchAugment)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["model"] = self.model.to_dict()
        return d


def jitter_boxes(boxes: np.ndarray, rng: np.random.Generator, aug: PatchAugment) -> np.ndarray:
    """(N, 4) xyxy boxes with a detector's errors: centre moved by N(0, sigma) of each side,
    each side scaled by exp(N(0, log_size_sigma))."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    w, h = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
    cx = (b[:, 0] + b[:, 2]) / 2 + rng.normal(0, aug.centre_sigma, len(b)) * w
    cy = (b[:, 1] + b[:, 3]) / 2 + rng.normal(0, aug.centre_sigma, len(b)) * h
    w = w * np.exp(rng.normal(0, aug.log_size_sigma, len(b)))
    h = h * np.exp(rng.normal(0, aug.log_size_sigma, len(b)))
    return np.stack((cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2), 1)


def recolour(x: torch.Tensor, rng: np.random.Generator, aug: PatchAugment) -> torch.Tensor:
    """Patches (N, 3, P, P) in [0, 1]: per-patch gain, offset and saturation, clipped to [0, 1]."""
    n = len(x)
    gain = torch.from_numpy(rng.uniform(*aug.brightness, (n, 1, 1, 1)).astype(np.float32))
    off = torch.from_numpy(rng.uniform(-aug.offset, aug.offset, (n, 1, 1, 1)).astype(np.float32))
    sat = torch.from_numpy(rng.uniform(*aug.saturation, (n, 1, 1, 1)).astype(np.float32))
    x = x * gain + off
    grey = x.mean(1, keepdim=True)
    return (grey + (x - grey) * sat).clamp_(0.0, 1.0)


def dataset_examples(data: BlockDataset, patch_size: int, rng: np.random.Generator | None = None,
                     aug: PatchAugment | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """All labelled boxes of a split as (patches (N, 3, P, P), geometry (N, 4), classes (N,)):
    as labelled without rng, else augmented."""
    patches, geometry, classes = [], [], []
    for img, boxes, cls in zip(data.images, data.boxes, data.classes):
        if len(boxes) == 0:
            continue
        if rng is not None and aug is not None:
            boxes = jitter_boxes(boxes, rng, aug)
        p = box_patches(img, boxes, patch_size)
        g = box_geometry(boxes, (img.shape[1], img.shape[0]))
        if rng is not None and aug is not None:
            flip = rng.random(len(p)) < aug.flip
            p[flip] = p[flip, :, ::-1]
            g[flip, 0] = 1.0 - g[flip, 0]
        patches.append(p)
        geometry.append(g)
        classes.append(cls)
    if not classes:
        raise ValueError("the split has no labelled boxes")
    x = patches_to_tensor(np.concatenate(patches))
    if rng is not None and aug is not None:
        x = recolour(x, rng, aug)
    return x, torch.from_numpy(np.concatenate(geometry)), torch.from_numpy(np.concatenate(classes)).long()


@torch.no_grad()
def accuracy(model: BlockClassifier, x: torch.Tensor, g: torch.Tensor, c: torch.Tensor, chunk: int = 512) -> float:
    """Share of the examples whose argmax class is right."""
    model.eval()
    pred = torch.cat([model(x[i:i + chunk], g[i:i + chunk]).argmax(1) for i in range(0, len(c), chunk)])
    return float((pred == c).float().mean())


class ClassifierTrainer:
    """Runs (or resumes) a training: `run()` -> history; checkpoints in cfg.out_dir."""

    def __init__(self, cfg: ClassifierTrainConfig, log: Callable[[str], None] = print,
                 train: BlockDataset | None = None, val: BlockDataset | None = None):
        self.cfg, self.log = cfg, log
        torch.set_num_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.train = train if train is not None else BlockDataset(cfg.data, "train")
        self.val = val if val is not None else BlockDataset(cfg.data, "val")
        self.model = BlockClassifier(cfg.model)
        self.opt = torch.optim.AdamW(self.model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        self.n_train = sum(len(c) for c in self.train.classes)
        self.steps_per_epoch = max(1, self.n_train // cfg.batch)
        self.sched = torch.optim.lr_scheduler.OneCycleLR(
            self.opt, cfg.lr, total_steps=cfg.epochs * self.steps_per_epoch, pct_start=0.1)
        self.loss = nn.CrossEntropyLoss(label_smoothing=cfg.label_smoothing)
        self.epoch = 0
        self.history: list[dict] = []
        self.best_val = -1.0
        self.out = Path(cfg.out_dir)
        self._val = dataset_examples(self.val, cfg.model.patch_size)

    def resume(self, path: str | Path) -> None:
        """Continue from a checkpoint of the same configuration (the schedule spans its epochs)."""
        ck = torch.load(str(path), map_location="cpu", weights_only=True)
        saved, ours = ck["config"], self.cfg.to_dict()
        different = sorted(k for k in ("model", "epochs", "batch", "lr", "seed") if saved[k] != ours[k])
        if different:
            raise ValueError(f"{path} was saved by another configuration ({', '.join(different)} differ)")
        self.model.load_state_dict(ck["model"])
        self.opt.load_state_dict(ck["optimizer"])
        self.sched.load_state_dict(ck["scheduler"])
        self.epoch, self.history, self.best_val = ck["epoch"], ck["history"], ck["best_val"]

    def _checkpoint(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        torch.save({"config": self.cfg.to_dict(), "model": self.model.state_dict(),
                    "optimizer": self.opt.state_dict(), "scheduler": self.sched.state_dict(),
                    "epoch": self.epoch, "history": self.history, "best_val": self.best_val},
                   str(self.out / "last.pt"))

    def train_epoch(self) -> float:
        """One pass over freshly augmented examples; mean loss."""
        e = self.epoch
        rng = np.random.default_rng(self.cfg.seed * 1000 + e)
        torch.manual_seed(self.cfg.seed * 1000 + e)
        x, g, c = dataset_examples(self.train, self.cfg.model.patch_size, rng, self.cfg.aug)
        perm = torch.randperm(len(c))
        self.model.train()
        total = 0.0
        for k in range(self.steps_per_epoch):
            i = perm[k * self.cfg.batch:(k + 1) * self.cfg.batch]
            loss = self.loss(self.model(x[i], g[i]), c[i])
            if not math.isfinite(loss.item()):
                raise FloatingPointError(f"loss is {loss.item()} at epoch {e + 1}, step {k}")
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            self.opt.step()
            self.sched.step()
            total += loss.item()
        return total / self.steps_per_epoch

    def run(self, stop_after_s: float | None = None) -> list[dict]:
        t_start = time.monotonic()
        while self.epoch < self.cfg.epochs:
            t0 = time.monotonic()
            loss = self.train_epoch()
            self.epoch += 1
            val = accuracy(self.model, *self._val)
            row = {"epoch": self.epoch, "loss": round(loss, 4), "val_accuracy": round(val, 4),
                   "seconds": round(time.monotonic() - t0, 1)}
            self.history.append(row)
            if val > self.best_val:
                self.best_val = val
                self.out.mkdir(parents=True, exist_ok=True)
                save_classifier(self.out / "best.pt", self.model,
                                {"epoch": self.epoch, "val_accuracy": round(val, 4), "train": self.cfg.to_dict()})
            self._checkpoint()
            self.log(f"epoch {self.epoch}/{self.cfg.epochs}  loss {loss:.4f}  val accuracy {val:.4f}  "
                     f"({row['seconds']} s)")
            if stop_after_s is not None and time.monotonic() - t_start > stop_after_s:
                break
        return self.history
