"""The shipped detector weights (network and box classifier): they load, find the blocks of
freshly rendered scenes, and the second stage changes classes only, never boxes or confidences."""
import cv2
import numpy as np
import pytest
import torch

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector import DEFAULT_WEIGHTS, Detection, Detector
from ur5_block_sorter.detector.classifier import DEFAULT_CLASSIFIER_WEIGHTS, BoxClassifier
from ur5_block_sorter.detector.crop import crop_table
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
    assert DEFAULT_CLASSIFIER_WEIGHTS.stat().st_size < 5e6


def test_the_detector_runs_both_stages_by_default(detector):
    assert detector.classifier is not None
    assert detector.classifier.weights_path == DEFAULT_CLASSIFIER_WEIGHTS
    assert Detector(classifier_path=None).classifier is None


def test_the_second_stage_changes_classes_only(detector, scenes):
    for scene in scenes:
        two = detector.predict(scene.rgb, conf_threshold=0.05)
        one = detector.predict(scene.rgb, conf_threshold=0.05, refine_classes=False)
        assert [d.box_xyxy for d in two] == [d.box_xyxy for d in one]
        assert [d.confidence for d in two] == [d.confidence for d in one]


def test_the_shipped_classifier_names_the_labelled_boxes_of_fresh_scenes():
    from ur5_block_sorter.detector.scenes import render_scene
    from ur5_block_sorter.sim import SimConfig, SimWorld

    classifier = BoxClassifier()
    right = total = 0
    world = SimWorld(SimConfig(image_width=1280, image_height=720))
    try:
        for seed in (990_011, 990_012, 990_013, 990_014):
            scene = render_scene(world, seed, n_blocks=10)
            crop, tf = crop_table(scene.rgb)
            boxes = tf.to_input(scene.labels.boxes)
            pred = classifier.probs(crop, boxes).argmax(1)
            right += int((pred == scene.labels.classes).sum())
            total += len(boxes)
    finally:
        world.close()
    assert total >= 25
    assert right / total >= 0.9, f"{right}/{total} right"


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
