"""The training loop on a tiny synthetic data set: it writes checkpoints, and a run resumed from
a checkpoint ends with the same weights as the uninterrupted run."""
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector.augment import AugmentConfig
from ur5_block_sorter.detector.dataset import BlockDataset, format_labels
from ur5_block_sorter.detector.inference import load_model
from ur5_block_sorter.detector.model import ModelConfig
from ur5_block_sorter.detector.train import TrainConfig, Trainer


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _write_dataset(root: Path) -> None:
    rng = np.random.default_rng(0)
    for split, n in (("train", 4), ("val", 2)):
        (root / "images" / split).mkdir(parents=True)
        (root / "labels" / split).mkdir(parents=True)
        for i in range(n):
            img = np.full((64, 96, 3), 140, np.uint8)
            boxes, classes = [], []
            for _ in range(2):
                c = int(rng.integers(3))
                x, y = int(rng.integers(0, 70)), int(rng.integers(0, 40))
                img[y:y + 20, x:x + 22] = [(230, 30, 30), (30, 200, 30), (30, 30, 230)][c]
                boxes.append([x, y, x + 22, y + 20])
                classes.append(c)
            cv2.imwrite(str(root / "images" / split / f"{i:04d}.png"), img)
            (root / "labels" / split / f"{i:04d}.txt").write_text(format_labels(np.array(boxes), np.array(classes), 96, 64))
    (root / "data.yaml").write_text(yaml.safe_dump({"names": list(CLASS_NAMES), "nc": len(CLASS_NAMES)}))


def _config(root: Path, out: Path) -> TrainConfig:
    return TrainConfig(data=str(root), out_dir=str(out), epochs=2, batch=2, warmup_iters=2, eval_every=1,
                       val_limit=None, seed=3, device="cpu", threads=1, log_every=0,
                       model=ModelConfig(width=0.125, head_channels=16), aug=AugmentConfig(mosaic=0.5))


def test_the_data_set_reads_back_the_boxes_it_was_written_with(tmp_path):
    _write_dataset(tmp_path / "ds")
    data = BlockDataset(tmp_path / "ds", "train")
    assert len(data) == 4 and data.images[0].shape == (64, 96, 3)
    b = data.boxes[0]
    assert np.allclose(b[:, 2] - b[:, 0], 22, atol=1e-3) and np.allclose(b[:, 3] - b[:, 1], 20, atol=1e-3)
    img, boxes, classes = data.sample(0, np.random.default_rng(0), AugmentConfig(mosaic=1.0))
    assert img.shape == (64, 96, 3) and len(boxes) == len(classes)


def test_resumed_run_ends_with_the_weights_of_the_uninterrupted_run(tmp_path):
    _write_dataset(tmp_path / "ds")
    full = Trainer(_config(tmp_path / "ds", tmp_path / "full"), log=lambda m: None)
    history = full.run()
    assert [h["epoch"] for h in history] == [1, 2] and "map50" in history[-1]
    assert (tmp_path / "full" / "last.pt").exists() and (tmp_path / "full" / "best_ema.pt").exists()

    part = Trainer(_config(tmp_path / "ds", tmp_path / "part"), log=lambda m: None)
    part.run(stop_at_s=0.0)                      # the time limit has passed: stop after epoch 1
    assert [h["epoch"] for h in part.history] == [1]
    resumed = Trainer.resume(tmp_path / "part" / "last.pt", log=lambda m: None)
    assert resumed.start_epoch == 1
    resumed.run()
    for (k, a), b in zip(full.model.state_dict().items(), resumed.model.state_dict().values()):
        assert torch.allclose(a.float(), b.float(), atol=1e-5), k
    model, _ = load_model(tmp_path / "part" / "best_ema.pt")
    assert model.cfg.width == 0.125


def test_a_run_initialised_from_weights_starts_from_them_with_a_fresh_schedule(tmp_path):
    _write_dataset(tmp_path / "ds")
    first = Trainer(_config(tmp_path / "ds", tmp_path / "first"), log=lambda m: None)
    first.run()
    tuned = Trainer(_config(tmp_path / "ds", tmp_path / "tuned"), log=lambda m: None)
    tuned.init_from(tmp_path / "first" / "best_ema.pt")
    trained, _ = load_model(tmp_path / "first" / "best_ema.pt")
    for (k, a), b in zip(trained.state_dict().items(), tuned.model.state_dict().values()):
        assert torch.equal(a.float(), b.float()), k
    for a, b in zip(tuned.model.state_dict().values(), tuned.ema.ema.state_dict().values()):
        assert torch.equal(a, b)                 # the EMA starts at the loaded weights
    assert tuned.start_epoch == 0 and tuned.history == [] and tuned.ema.updates == 0

    other = _config(tmp_path / "ds", tmp_path / "wide")
    other.model = ModelConfig(width=0.25, head_channels=16)
    with pytest.raises(ValueError, match="holds a network"):
        Trainer(other, log=lambda m: None).init_from(tmp_path / "first" / "best_ema.pt")
