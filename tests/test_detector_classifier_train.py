"""Training of the box classifier on a tiny synthetic data set: it learns, checkpoints, and a
resumed run ends with the weights of the uninterrupted one."""
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector.classifier import ClassifierConfig, load_classifier
from ur5_block_sorter.detector.classifier_train import (ClassifierTrainConfig, ClassifierTrainer, PatchAugment,
                                                        dataset_examples, jitter_boxes)
from ur5_block_sorter.detector.dataset import BlockDataset, format_labels

COLOURS = [(230, 30, 30), (30, 200, 30), (30, 30, 230)]   # class k is drawn in colour k


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _write_dataset(root: Path, n_train: int = 12, n_val: int = 4) -> None:
    rng = np.random.default_rng(0)
    for split, n in (("train", n_train), ("val", n_val)):
        (root / "images" / split).mkdir(parents=True)
        (root / "labels" / split).mkdir(parents=True)
        for i in range(n):
            img = np.full((64, 96, 3), 140, np.uint8)
            boxes, classes = [], []
            for x in (4, 36, 68):
                c = int(rng.integers(3))
                y = int(rng.integers(0, 40))
                img[y:y + 20, x:x + 22] = COLOURS[c]
                boxes.append([x, y, x + 22, y + 20])
                classes.append(c)
            cv2.imwrite(str(root / "images" / split / f"{i:04d}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            (root / "labels" / split / f"{i:04d}.txt").write_text(
                format_labels(np.array(boxes), np.array(classes), 96, 64))
    (root / "data.yaml").write_text(yaml.safe_dump({"names": list(CLASS_NAMES), "nc": len(CLASS_NAMES)}))


def _config(root: Path, out: Path, epochs: int) -> ClassifierTrainConfig:
    return ClassifierTrainConfig(data=str(root), out_dir=str(out), epochs=epochs, batch=8, lr=1e-2, seed=2,
                                 threads=1, model=ClassifierConfig(patch_size=24, widths=(8, 8, 16, 16), hidden=16))


def test_jittered_boxes_stay_near_the_labelled_box():
    rng = np.random.default_rng(0)
    boxes = np.tile([[100.0, 100.0, 140.0, 120.0]], (2000, 1))
    j = jitter_boxes(boxes, rng, PatchAugment())
    centre_shift = (j[:, :2] + j[:, 2:]) / 2 - [120.0, 110.0]
    assert np.all(j[:, 2] > j[:, 0]) and np.all(j[:, 3] > j[:, 1])
    assert np.allclose(centre_shift.mean(0), 0, atol=0.1)
    assert abs(np.std(centre_shift[:, 0]) - 0.04 * 40) < 0.2
    assert not np.allclose(j, boxes)


def test_every_labelled_box_is_an_example(tmp_path):
    _write_dataset(tmp_path / "ds")
    data = BlockDataset(tmp_path / "ds", "val")
    x, g, c = dataset_examples(data, 24)
    assert x.shape == (12, 3, 24, 24) and g.shape == (12, 4)
    assert c.tolist() == np.concatenate(data.classes).tolist()


def test_the_classifier_learns_the_classes_of_a_small_data_set(tmp_path):
    _write_dataset(tmp_path / "ds")
    trainer = ClassifierTrainer(_config(tmp_path / "ds", tmp_path / "run", epochs=12), log=lambda _: None)
    history = trainer.run()
    assert history[-1]["loss"] < 0.7 * history[0]["loss"]
    assert history[-1]["val_accuracy"] >= 0.9
    assert (tmp_path / "run" / "last.pt").exists()
    model, blob = load_classifier(tmp_path / "run" / "best.pt")
    assert blob["extra"]["val_accuracy"] == max(h["val_accuracy"] for h in history)


def test_a_resumed_run_ends_with_the_weights_of_an_uninterrupted_one(tmp_path):
    _write_dataset(tmp_path / "ds", n_train=4, n_val=2)
    whole = ClassifierTrainer(_config(tmp_path / "ds", tmp_path / "whole", epochs=2), log=lambda _: None)
    whole.run()
    first = ClassifierTrainer(_config(tmp_path / "ds", tmp_path / "parts", epochs=2), log=lambda _: None)
    first.run(stop_after_s=0.0)                           # stops after its first epoch
    assert first.epoch == 1
    second = ClassifierTrainer(_config(tmp_path / "ds", tmp_path / "parts", epochs=2), log=lambda _: None)
    second.resume(tmp_path / "parts" / "last.pt")
    second.run()
    for (name, a), b in zip(whole.model.state_dict().items(), second.model.state_dict().values()):
        assert torch.equal(a, b), name


def test_resuming_with_other_settings_is_refused(tmp_path):
    _write_dataset(tmp_path / "ds", n_train=4, n_val=2)
    ClassifierTrainer(_config(tmp_path / "ds", tmp_path / "run", epochs=1), log=lambda _: None).run()
    other = ClassifierTrainer(_config(tmp_path / "ds", tmp_path / "run", epochs=3), log=lambda _: None)
    with pytest.raises(ValueError, match="epochs"):
        other.resume(tmp_path / "run" / "last.pt")
