"""The training loop as a library: seeded sampling and augmentation, AdamW with warm-up and
cosine decay, an exponential moving average (EMA) of the weights, validation mAP every few
epochs, a checkpoint every epoch and resume from it.

Reproducibility: epoch e draws its order and augmentations from numpy's default_rng((seed, e))
and torch is seeded with (seed, e) at its start, so a run resumed from an epoch checkpoint
continues exactly as the uninterrupted run would (on the same machine and thread count).
"""
from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch import nn

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector.augment import AugmentConfig
from ur5_block_sorter.detector.dataset import BlockDataset, collate
from ur5_block_sorter.detector.inference import load_model, postprocess, save_weights
from ur5_block_sorter.detector.loss import DetectionLoss
from ur5_block_sorter.detector.metrics import ClassAccuracy, DetectionEvaluator
from ur5_block_sorter.detector.model import ModelConfig, YoloDetector, count_parameters


@dataclass
class TrainConfig:
    """Everything that defines a training run (saved in every checkpoint)."""

    data: str = "datasets/blocks"
    out_dir: str = "models/detector/checkpoints"
    epochs: int = 30
    batch: int = 8
    lr: float = 2e-3                 # AdamW peak learning rate
    lr_final: float = 0.02           # final learning rate as a fraction of lr (cosine decay)
    weight_decay: float = 5e-4
    warmup_iters: int = 150
    close_mosaic: int = 3            # the last epochs train on whole images, without mosaic
    ema_decay: float = 0.998
    ema_tau: float = 200.0           # EMA warm-up (updates)
    eval_every: int = 3              # validation mAP every this many epochs (and at the end)
    val_limit: int | None = 150      # validate on the first images of the val split only
    train_limit: int | None = None   # train on the first images of the train split only
    seed: int = 0
    device: str = "auto"             # "auto": CUDA when available, else CPU
    threads: int = 2                 # torch CPU threads
    log_every: int = 25              # iterations between progress lines
    model: ModelConfig = field(default_factory=ModelConfig)
    aug: AugmentConfig = field(default_factory=AugmentConfig)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        d = dict(d)
        model = ModelConfig(**d.pop("model"))
        aug = d.pop("aug")
        aug = AugmentConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in aug.items()})
        return cls(model=model, aug=aug, **d)


class ModelEMA:
    """Exponential moving average of a model's parameters and buffers; the decay ramps up as
    decay * (1 - exp(-updates / tau)) so the early average follows the fast-changing model."""

    def __init__(self, model: nn.Module, decay: float, tau: float, updates: int = 0):
        self.ema = copy.deepcopy(model).eval()
        for p in self.ema.parameters():
            p.requires_grad_(False)
        self.decay, self.tau, self.updates = decay, tau, updates

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / self.tau))
        msd = model.state_dict()
        for k, v in self.ema.state_dict().items():
            if v.dtype.is_floating_point:
                v.mul_(d).add_(msd[k].detach(), alpha=1 - d)
            else:
                v.copy_(msd[k])


def pick_device(choice: str) -> torch.device:
    """"auto" -> cuda when available else cpu; otherwise the named device."""
    if choice == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(choice)


def lr_at(it: int, total_iters: int, cfg: TrainConfig) -> float:
    """Learning rate of iteration `it`: linear warm-up, then cosine from lr to lr * lr_final."""
    if it < cfg.warmup_iters:
        return cfg.lr * (it + 1) / cfg.warmup_iters
    t = min(1.0, (it - cfg.warmup_iters) / max(1, total_iters - cfg.warmup_iters))
    return cfg.lr * (cfg.lr_final + (1 - cfg.lr_final) * 0.5 * (1 + math.cos(math.pi * t)))


def make_optimizer(model: nn.Module, cfg: TrainConfig) -> torch.optim.Optimizer:
    """AdamW; weight decay on convolution weights only (not on biases and batch norms)."""
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        (decay if p.ndim > 1 else no_decay).append(p)
    return torch.optim.AdamW([{"params": decay, "weight_decay": cfg.weight_decay},
                              {"params": no_decay, "weight_decay": 0.0}], lr=cfg.lr, betas=(0.9, 0.999))


@torch.no_grad()
def evaluate(model: nn.Module, data: BlockDataset, device: torch.device, limit: int | None = None,
             conf_threshold: float = 0.001, iou_threshold: float = 0.6, batch: int = 8) -> dict:
    """mAP of `model` on a data set split (no augmentation): the summary of DetectionEvaluator,
    plus the report's class accuracy at confidence 0.65 ("class_accuracy", "recall_065")."""
    model.eval()
    ev = DetectionEvaluator(len(CLASS_NAMES))
    acc = ClassAccuracy()
    n = len(data) if limit is None else min(limit, len(data))
    for start in range(0, n, batch):
        idx = list(range(start, min(n, start + batch)))
        imgs, _ = collate([data.sample(i) for i in idx])
        boxes, probs = model.decode(*model(imgs.to(device)))
        for k, i in enumerate(idx):
            b, s, c = postprocess(boxes[k], probs[k], conf_threshold, iou_threshold, max_det=100)
            ev.add(b, s, c, data.boxes[i], data.classes[i])
            acc.add(b, s, c, data.boxes[i], data.classes[i])
    return {**ev.summary(), "class_accuracy": acc.accuracy, "recall_065": acc.recall}


class Trainer:
    """Holds model, EMA, optimiser and data; `run()` trains to cfg.epochs, checkpointing."""

    def __init__(self, cfg: TrainConfig, log: Callable[[str], None] = print):
        self.cfg, self.log = cfg, log
        self.device = pick_device(cfg.device)
        if self.device.type == "cpu":
            torch.set_num_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.model = YoloDetector(cfg.model).to(self.device).to(memory_format=torch.channels_last)
        self.loss = DetectionLoss(cfg.model.num_classes, cfg.model.reg_max).to(self.device)
        self.opt = make_optimizer(self.model, cfg)
        self.ema = ModelEMA(self.model, cfg.ema_decay, cfg.ema_tau)
        self.start_epoch = 0
        self.best_fitness = -1.0
        self.history: list[dict] = []
        self.out_dir = Path(cfg.out_dir)
        self.train_data: BlockDataset | None = None
        self.val_data: BlockDataset | None = None

    # --- checkpoints -------------------------------------------------------------------
    def checkpoint(self, epoch: int) -> dict:
        return {"format": "ur5_block_sorter.detector.checkpoint/1", "epoch": epoch,
                "train_config": self.cfg.to_dict(), "model_config": self.cfg.model.to_dict(),
                "class_names": list(CLASS_NAMES),
                "model": self.model.state_dict(), "ema": self.ema.ema.state_dict(),
                "ema_updates": self.ema.updates, "optimizer": self.opt.state_dict(),
                "best_fitness": self.best_fitness, "history": self.history}

    def save_checkpoint(self, epoch: int, best: bool) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        ckpt = self.checkpoint(epoch)
        tmp = self.out_dir / "last.pt.tmp"
        torch.save(ckpt, str(tmp))
        tmp.replace(self.out_dir / "last.pt")
        if best:
            save_weights(self.out_dir / "best_ema.pt", self.ema.ema,
                         extra={"epoch": epoch, "history": self.history[-1:]}, half=False)

    @classmethod
    def resume(cls, path: str | Path, log: Callable[[str], None] = print,
               epochs: int | None = None) -> "Trainer":
        """A Trainer continuing the run saved in checkpoint `path` (optionally to more epochs)."""
        blob = torch.load(str(path), map_location="cpu", weights_only=True)
        cfg = TrainConfig.from_dict(blob["train_config"])
        if epochs is not None:
            cfg.epochs = epochs
        t = cls(cfg, log)
        t.model.load_state_dict(blob["model"])
        t.ema.ema.load_state_dict(blob["ema"])
        t.ema.updates = int(blob["ema_updates"])
        t.opt.load_state_dict(blob["optimizer"])
        t.start_epoch = int(blob["epoch"]) + 1
        t.best_fitness = float(blob["best_fitness"])
        t.history = list(blob["history"])
        log(f"resumed from {path} after epoch {t.start_epoch}, continuing to epoch {cfg.epochs}")
        return t

    def init_from(self, path: str | Path) -> None:
        """Start this (new) run from the weights in `path`: a weights file or a checkpoint (its EMA).
        Only the weights come over; optimiser, schedule, EMA warm-up and history start afresh, as
        when fine-tuning on new data. The network's configuration must match this run's."""
        model, _ = load_model(path)
        if model.cfg.to_dict() != self.cfg.model.to_dict():
            raise ValueError(f"{path} holds a network {model.cfg.to_dict()}, this run builds "
                             f"{self.cfg.model.to_dict()}")
        self.model.load_state_dict(model.state_dict())
        self.ema = ModelEMA(self.model, self.cfg.ema_decay, self.cfg.ema_tau)
        self.log(f"initialised from the weights in {path}")

    # --- training ------------------------------------------------------------------------
    def load_data(self) -> None:
        if self.train_data is None:
            self.train_data = BlockDataset(self.cfg.data, "train", limit=self.cfg.train_limit)
            self.val_data = BlockDataset(self.cfg.data, "val", limit=self.cfg.val_limit)

    def run(self, stop_at_s: float | None = None) -> list[dict]:
        """Train from start_epoch to cfg.epochs. stop_at_s: a time.time() after which the run
        stops at the end of the epoch in progress (saving and validating first)."""
        cfg = self.cfg
        self.load_data()
        assert self.train_data is not None and self.val_data is not None
        n = len(self.train_data)
        iters_per_epoch = max(1, n // cfg.batch)
        total = iters_per_epoch * cfg.epochs
        self.log(f"train {n} images, val {len(self.val_data)}, {count_parameters(self.model)} parameters, "
                 f"device {self.device}, {iters_per_epoch} iterations/epoch, epochs {cfg.epochs}")
        for epoch in range(self.start_epoch, cfg.epochs):
            rng = np.random.default_rng((cfg.seed, epoch))
            torch.manual_seed(cfg.seed * 100003 + epoch)
            use_mosaic = epoch < cfg.epochs - cfg.close_mosaic
            order = rng.permutation(n)
            self.model.train()
            t0 = time.time()
            sums = torch.zeros(3)
            for k in range(iters_per_epoch):
                it = epoch * iters_per_epoch + k
                lr = lr_at(it, total, cfg)
                for g in self.opt.param_groups:
                    g["lr"] = lr
                batch = [self.train_data.sample(int(i), rng, cfg.aug, use_mosaic)
                         for i in order[k * cfg.batch:(k + 1) * cfg.batch]]
                imgs, targets = collate(batch)
                imgs, targets = imgs.to(self.device), targets.to(self.device)
                box, cls, shapes = self.model(imgs)
                loss, parts = self.loss(box, cls, shapes, targets)
                self.opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.model.parameters(), 10.0)
                self.opt.step()
                self.ema.update(self.model)
                sums += parts.cpu()
                if cfg.log_every and (k + 1) % cfg.log_every == 0:
                    m = sums / (k + 1)
                    self.log(f"  epoch {epoch + 1}/{cfg.epochs} it {k + 1}/{iters_per_epoch} box {m[0]:.3f} "
                             f"cls {m[1]:.3f} dfl {m[2]:.3f} lr {lr:.2e} {time.time() - t0:.0f}s")
            m = sums / iters_per_epoch
            rec = {"epoch": epoch + 1, "box": round(float(m[0]), 4), "cls": round(float(m[1]), 4),
                   "dfl": round(float(m[2]), 4), "seconds": round(time.time() - t0, 1), "mosaic": use_mosaic}
            last = epoch == cfg.epochs - 1
            stopping = stop_at_s is not None and time.time() >= stop_at_s
            best = False
            if (epoch + 1) % cfg.eval_every == 0 or last or stopping:
                s = evaluate(self.ema.ema, self.val_data, self.device)
                rec.update(map50=round(s["map50"], 4), map50_95=round(s["map50_95"], 4),
                           class_accuracy=round(s["class_accuracy"], 4))
                fitness = 0.1 * s["map50"] + 0.9 * s["map50_95"]
                best = fitness > self.best_fitness
                if best:
                    self.best_fitness = fitness
            self.history.append(rec)
            self.save_checkpoint(epoch, best)
            line = (f"epoch {epoch + 1}/{cfg.epochs} box {rec['box']:.3f} cls {rec['cls']:.3f} dfl {rec['dfl']:.3f} "
                    f"{rec['seconds']:.0f}s")
            if "map50" in rec:
                line += (f" | val mAP50 {rec['map50']:.3f} mAP50-95 {rec['map50_95']:.3f} "
                         f"class accuracy {rec['class_accuracy']:.3f}" + (" (best)" if best else ""))
            self.log(line)
            if stopping and not last:
                self.log(f"stopping early at the time limit after epoch {epoch + 1}; resume with --resume")
                break
        return self.history
