"""Labelled scenes from the simulation, for the data set, the benchmark and the tests.

A scene of seed s: numpy default_rng(s) draws the number of blocks (1..11 unless given) and,
with probability `slot_probability`, moves a few blocks into their slots on the strip (as
later in an episode); the world spawns the blocks from the same seed; the capture uses the
same generator for light and camera jitter. Labels come from the segmentation (sim_labels).

Data set scenes use randomised block models as well as the project's own (model_variant_of):
the detector must work on any mesh set of the course's blocks (the course's own files, a
user's), which differ from ours in stud size, unit size and edge chamfers.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ur5_block_sorter.block_classes import SLOT_YAW_RAD, block_class
from ur5_block_sorter.detector.crop import crop_table
from ur5_block_sorter.detector.sim_labels import SceneLabels, scene_labels

#: Data set scenes spread the blocks a little wider than the default spawner (the table edges,
#: nearer the base axis), so that blocks knocked away during an episode are covered too.
DATASET_SPAWN = dict(spawn_x_range_m=(0.04, 0.96), spawn_y_range_m=(0.18, 0.78), base_clearance_m=0.06)


@dataclass
class LabelledScene:
    """One rendered scene: the full image, its labels (full-image pixels), and the crop with
    the labels in crop (network input) pixels."""

    seed: int
    rgb: np.ndarray
    labels: SceneLabels
    crop: np.ndarray
    crop_boxes: np.ndarray
    crop_classes: np.ndarray


def render_scene(world, seed: int, n_blocks: int | None = None, slot_probability: float = 0.0,
                 min_crop_visible: float = 0.4) -> LabelledScene:
    """Reset `world` (a ur5_block_sorter.sim.SimWorld) to scene `seed`, capture and label it.
    Boxes are clipped to the crop; one with less than min_crop_visible of its area inside is
    dropped from the crop labels."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12)) if n_blocks is None else int(n_blocks)
    gt = world.reset(seed=seed, n_blocks=n)
    if slot_probability > 0 and n > 1 and rng.random() < slot_probability:
        k = int(rng.integers(1, min(4, n - 1) + 1))
        for i in rng.choice(n, size=k, replace=False):
            c = block_class(gt[int(i)].class_name)
            x, y, z = c.slot_position_m()
            world.place_block(int(i), x, y, SLOT_YAW_RAD + float(rng.normal(0, 0.05)), z_m=z + 1e-4)
        gt = world.ground_truth()
    frame = world.capture(rng=rng)
    labels = scene_labels(frame.segmentation, gt, frame.intrinsics)
    crop, tf = crop_table(frame.rgb)
    cb = tf.to_input(labels.boxes)
    h, w = crop.shape[:2]
    area = (cb[:, 2] - cb[:, 0]) * (cb[:, 3] - cb[:, 1])
    cc = cb.copy()
    cc[:, [0, 2]] = cc[:, [0, 2]].clip(0, w)
    cc[:, [1, 3]] = cc[:, [1, 3]].clip(0, h)
    inside = (cc[:, 2] - cc[:, 0]).clip(0) * (cc[:, 3] - cc[:, 1]).clip(0)
    keep = inside >= min_crop_visible * np.maximum(area, 1e-9)
    return LabelledScene(seed, frame.rgb, labels, crop, cc[keep], labels.classes[keep])


#: Share of data set scenes rendered with the project's own models; the others with one of
#: MODEL_VARIANTS randomised model sets (sim.block_models.random_params of seed 1000 + k).
NOMINAL_SHARE: float = 0.3
MODEL_VARIANTS: int = 24


def model_variant_of(seed: int) -> int | None:
    """The randomised model set (0 .. MODEL_VARIANTS - 1) of data set scene `seed`, or None for
    the project's own models. Drawn from its own generator: the scene itself is unchanged."""
    rng = np.random.default_rng([seed, 17])
    return None if rng.random() < NOMINAL_SHARE else int(rng.integers(MODEL_VARIANTS))


def variant_models_dir(root: str, k: int) -> str:
    """The folder of randomised model set k under root (written on first use)."""
    from ur5_block_sorter.sim import block_models

    folder = Path(root) / f"variant_{k:02d}"
    if not (folder / "X2-Y2-Z2-FILLET.urdf").is_file():
        block_models.generate(folder, block_models.random_params(np.random.default_rng(1000 + k)))
    return str(folder)


_WORKER_WORLD = None   # one SimWorld per data-making process, made on first use
_WORKER_VARIANTS = None  # that process's folder of randomised model sets


def split_of(i: int) -> str:
    """Split of data set scene i: i % 10 in 0..6 train, 7..8 val, 9 test (70/20/10)."""
    r = i % 10
    return "train" if r < 7 else ("val" if r < 9 else "test")


def write_dataset_chunk(root: str, indices: list[int], seed0: int, width: int,
                        slot_probability: float, block_meshes: str | None = None) -> list[tuple[int, int]]:
    """Render data set scenes `indices` (seeds seed0 + i) with this process's SimWorld (made once) and write
    images/<split>/<seed>.png (the crop) and labels/<split>/<seed>.txt under root.
    block_meshes: a user's mesh folder for every scene (sim.block_meshes) instead of the project's
    models and their randomised variants. Returns [(i, number of boxes)]."""
    import cv2

    from ur5_block_sorter.detector.dataset import format_labels
    from ur5_block_sorter import paths
    from ur5_block_sorter.sim import SimConfig, SimWorld

    global _WORKER_WORLD, _WORKER_VARIANTS
    out = []
    if _WORKER_WORLD is None or _WORKER_WORLD.cfg.image_width != width:
        _WORKER_WORLD = SimWorld(SimConfig(image_width=width, image_height=width * 9 // 16,
                                           block_meshes=block_meshes, **DATASET_SPAWN))
    if _WORKER_VARIANTS is None:
        _WORKER_VARIANTS = tempfile.mkdtemp(prefix="ur5bs_block_variants_")
    world = _WORKER_WORLD
    for i in indices:
        if not block_meshes:
            k = model_variant_of(seed0 + i)
            world.use_block_models(paths.models_dir() / "blocks" if k is None
                                   else variant_models_dir(_WORKER_VARIANTS, k))
        scene = render_scene(world, seed0 + i, slot_probability=slot_probability)
        split, name = split_of(i), f"{seed0 + i:08d}"
        cv2.imwrite(f"{root}/images/{split}/{name}.png", cv2.cvtColor(scene.crop, cv2.COLOR_RGB2BGR))
        h, w = scene.crop.shape[:2]
        with open(f"{root}/labels/{split}/{name}.txt", "w") as f:
            f.write(format_labels(scene.crop_boxes, scene.crop_classes, w, h))
        out.append((i, len(scene.crop_classes)))
    return out


def _chunk_job(args: tuple) -> list[tuple[int, int]]:
    return write_dataset_chunk(*args)
