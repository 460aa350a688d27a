"""The shipped detector weights: they load, and find the blocks of freshly rendered scenes."""
import cv2
import numpy as np
import pytest
import torch

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector import DEFAULT_WEIGHTS, Detection, Detector
from ur5_block_sorter.detector.metrics import iou_matrix

pytestmark = pytest.mark.skipif(not DEFAULT_WEIGHTS.exists(),
                                reason=f"no shipped detector weights at {DEFAULT_WEIGHTS} yet")

# Scenes neither in the data set (seeds >= 1,000,000) nor in a default benchmark run (seed 1).
SEEDS = (990_001, 990_002, 990_003)


@pytest.fixture(scope="module")
def detector():
    saved = torch.get_num_threads()
    torch.set_num_threads(1)
    yield Detector()
    torch.set_num_threads(saved)


@pytest.fixture(scope="module")
def scenes():
    from ur5_block_sorter.detector.scenes import render_scene
    from ur5_block_sorter.sim import SimConfig, SimWorld

    world = SimWorld(SimConfig(image_width=1280, image_height=720))
    try:
        yield [render_scene(world, s, n_blocks=8) for s in SEEDS]
    finally:
        world.close()


def _recall(dets: list[Detection], gt_boxes: np.ndarray, scale: float = 1.0) -> tuple[int, int]:
    pred = np.array([d.box_xyxy for d in dets]).reshape(-1, 4) * scale
    if len(gt_boxes) == 0:
        return 0, 0
    if len(pred) == 0:
        return 0, len(gt_boxes)
    iou = iou_matrix(gt_boxes, pred)
    return int((iou.max(1) >= 0.5).sum()), len(gt_boxes)


def test_shipped_weights_are_small_and_load():
    assert DEFAULT_WEIGHTS.stat().st_size < 20e6


def test_shipped_weights_find_the_blocks_of_fresh_scenes(detector, scenes):
    found = total = 0
    for scene in scenes:
        dets = detector.predict(scene.rgb)
        assert all(a.confidence >= b.confidence for a, b in zip(dets, dets[1:]))
        assert all(d.class_name in CLASS_NAMES for d in dets)
        f, n = _recall(dets, scene.labels.boxes)
        found, total = found + f, total + n
    assert total >= 20
    assert found / total >= 0.9, f"recall {found}/{total}"


def test_a_smaller_image_of_the_same_view_gives_boxes_in_its_own_pixels(detector, scenes):
    found = total = 0
    for scene in scenes:
        small = cv2.resize(scene.rgb, (960, 540), interpolation=cv2.INTER_AREA)
        f, n = _recall(detector.predict(small), scene.labels.boxes, scale=1280 / 960)
        found, total = found + f, total + n
    assert found / total >= 0.8, f"recall {found}/{total} at 960 x 540"


def test_bad_images_are_refused_with_a_clear_message(detector):
    with pytest.raises(ValueError, match="uint8"):
        detector.predict(np.zeros((720, 1280, 3), np.float32))
    with pytest.raises(ValueError, match="RGB"):
        detector.predict(np.zeros((720, 1280), np.uint8))
