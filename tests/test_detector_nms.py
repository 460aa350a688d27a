"""Post-processing: confidence filter and OpenCV non-maximum suppression."""
import numpy as np
import torch

from ur5_block_sorter.detector.inference import postprocess, postprocess_multi_label


def _probs(rows):
    return torch.tensor(rows, dtype=torch.float32)


def test_nms_keeps_the_best_of_overlapping_boxes_and_the_separate_ones():
    boxes = torch.tensor([[10, 10, 50, 50], [12, 11, 51, 52], [100, 100, 130, 140], [11, 10, 49, 50],
                          [200, 10, 220, 30]], dtype=torch.float32)
    probs = _probs([[0.9, 0.0], [0.8, 0.1], [0.0, 0.7], [0.3, 0.95], [0.1, 0.1]])
    b, s, c = postprocess(boxes, probs, conf_threshold=0.25, iou_threshold=0.5)
    # box 3 (0.95) beats boxes 0 and 1 at the same place whatever their class; box 4 is too weak
    assert np.allclose(s, [0.95, 0.7]) and c.tolist() == [1, 1]
    assert np.allclose(b, [[11, 10, 49, 50], [100, 100, 130, 140]])


def test_class_aware_nms_keeps_one_box_per_class_and_place():
    boxes = torch.tensor([[10, 10, 50, 50], [12, 11, 51, 52], [11, 10, 49, 50]], dtype=torch.float32)
    probs = _probs([[0.9, 0.0], [0.8, 0.1], [0.3, 0.95]])
    b, s, c = postprocess(boxes, probs, conf_threshold=0.25, iou_threshold=0.5, agnostic=False)
    assert np.allclose(s, [0.95, 0.9]) and c.tolist() == [1, 0]


def test_nothing_above_the_threshold_gives_empty_arrays():
    b, s, c = postprocess(torch.zeros(5, 4), torch.full((5, 3), 0.01), 0.25, 0.5)
    assert b.shape == (0, 4) and s.shape == (0,) and c.shape == (0,)


def test_multi_label_keeps_a_box_for_each_class_scoring_at_one_place():
    # One place where the network hesitates between two classes, and a weak third class:
    # the validation protocol keeps the place once per class above the threshold.
    boxes = torch.tensor([[10, 10, 50, 50], [12, 11, 51, 52], [100, 100, 130, 140]], dtype=torch.float32)
    probs = _probs([[0.6, 0.3, 0.0005], [0.5, 0.35, 0.0], [0.0, 0.0, 0.8]])
    b, s, c = postprocess_multi_label(boxes, probs, conf_threshold=0.001, iou_threshold=0.7)
    assert np.allclose(s, [0.8, 0.6, 0.35]) and c.tolist() == [2, 0, 1]
    assert np.allclose(b, [[100, 100, 130, 140], [10, 10, 50, 50], [12, 11, 51, 52]])
    # predict()'s rule for the same outputs: one class per place
    _, s1, c1 = postprocess(boxes, probs, conf_threshold=0.001, iou_threshold=0.6)
    assert np.allclose(s1, [0.8, 0.6]) and c1.tolist() == [2, 0]


def test_multi_label_respects_max_det():
    boxes = torch.tensor([[10 * i, 0, 10 * i + 8, 8] for i in range(20)], dtype=torch.float32)
    probs = torch.full((20, 3), 0.5)
    b, s, c = postprocess_multi_label(boxes, probs, max_det=7)
    assert b.shape == (7, 4) and s.shape == (7,) and c.shape == (7,)
