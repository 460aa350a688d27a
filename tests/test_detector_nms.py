"""Post-processing: confidence filter and OpenCV non-maximum suppression."""
import numpy as np
import torch

from ur5_block_sorter.detector.inference import postprocess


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
