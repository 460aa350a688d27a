"""Detection metrics: greedy matching, the report's class accuracy, COCO-style AP."""
import numpy as np

from ur5_block_sorter.detector.metrics import ClassAccuracy, DetectionEvaluator, match_agnostic

GT = np.array([[0, 0, 10, 10], [20, 0, 30, 10], [40, 0, 50, 10]], float)


def test_matching_gives_each_ground_truth_box_to_the_most_confident_prediction_only():
    preds = np.array([[0, 0, 10, 10], [1, 0, 11, 10], [20, 0, 30, 10], [70, 0, 80, 10]], float)
    assert match_agnostic(preds, GT) == [(0, 0), (2, 1)]
    assert match_agnostic(preds[:0], GT) == [] and match_agnostic(preds, GT[:0]) == []


def test_class_accuracy_counts_confident_matched_detections_only():
    acc = ClassAccuracy(0.65)
    boxes = np.array([[0, 0, 10, 10], [20, 0, 30, 10], [40, 0, 50, 10], [70, 0, 80, 10]], float)
    scores = np.array([0.9, 0.8, 0.5, 0.99])      # the third is below the threshold, the last unmatched
    classes = np.array([1, 5, 2, 3])
    pairs = acc.add(boxes, scores, classes, GT, np.array([1, 2, 2]))
    assert pairs == [(0, 0), (1, 1)]
    assert (acc.matched, acc.correct, acc.ground_truth) == (2, 1, 3)
    assert acc.accuracy == 0.5 and abs(acc.recall - 2 / 3) < 1e-12


def test_perfect_predictions_score_an_ap_of_one_and_a_wrong_class_scores_zero():
    ev = DetectionEvaluator(3)
    ev.add(GT, np.array([0.9, 0.8, 0.7]), np.array([0, 1, 2]), GT, np.array([0, 1, 2]))
    s = ev.summary()
    assert s["map50"] == 1.0 and s["map50_95"] == 1.0
    ev = DetectionEvaluator(3)
    ev.add(GT, np.array([0.9, 0.8, 0.7]), np.array([1, 2, 0]), GT, np.array([0, 1, 2]))
    assert ev.summary()["map50"] == 0.0
