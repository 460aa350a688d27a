"""The task-aligned assigner on hand-made cases."""
import torch

from ur5_block_sorter.detector.assigner import TaskAlignedAssigner
from ur5_block_sorter.detector.boxes import make_anchors


def _grid():
    points, strides = make_anchors([(4, 4)], [8])
    return points * strides            # (16, 2) pixels: 4, 12, 20, 28


def test_positives_are_the_best_aligned_anchors_inside_the_box():
    anchors = _grid()
    gt = torch.tensor([[[0.0, 0.0, 16.0, 16.0]]])          # contains anchors 0, 1, 4, 5
    pd_boxes = torch.tensor([[0.0, 0.0, 40.0, 40.0]]).repeat(16, 1)
    pd_boxes[0] = gt[0, 0]                                  # anchor 0 predicts the box exactly
    pd_boxes[5] = torch.tensor([1.0, 1.0, 17.0, 17.0])      # anchor 5 nearly
    pd_scores = torch.full((1, 16, 3), 0.3)
    asg = TaskAlignedAssigner(3, topk=2)(pd_scores, pd_boxes[None], anchors,
                                         torch.tensor([[2]]), gt, torch.tensor([[True]]))
    assert asg.fg_mask[0].nonzero().flatten().tolist() == [0, 5]
    assert asg.labels[0, 0] == 2 and asg.labels[0, 5] == 2
    assert torch.allclose(asg.boxes[0, 0], gt[0, 0]) and torch.allclose(asg.boxes[0, 5], gt[0, 0])
    # soft target: the best anchor gets the best IoU (1.0), the other less, other classes 0
    assert abs(float(asg.scores[0, 0, 2]) - 1.0) < 1e-4
    assert 0 < float(asg.scores[0, 5, 2]) < 1.0
    assert float(asg.scores[0, :, :2].abs().sum()) == 0
    assert float(asg.scores[0, ~asg.fg_mask[0]].abs().sum()) == 0


def test_an_anchor_in_two_boxes_goes_to_the_one_it_overlaps_more():
    anchors = _grid()
    gts = torch.tensor([[[0.0, 0.0, 16.0, 16.0], [8.0, 0.0, 32.0, 16.0]]])   # anchor 1 (12, 4) in both
    pd_boxes = torch.tensor([[0.0, 0.0, 1.0, 1.0]]).repeat(16, 1)
    pd_boxes[1] = torch.tensor([9.0, 0.0, 31.0, 16.0])        # nearly the second box
    asg = TaskAlignedAssigner(2, topk=3)(torch.full((1, 16, 2), 0.5), pd_boxes[None], anchors,
                                         torch.tensor([[0, 1]]), gts, torch.tensor([[True, True]]))
    assert bool(asg.fg_mask[0, 1]) and int(asg.gt_index[0, 1]) == 1 and int(asg.labels[0, 1]) == 1


def test_padding_and_empty_ground_truth_give_no_positives():
    anchors = _grid()
    asg = TaskAlignedAssigner(2)(torch.rand(2, 16, 2), torch.rand(2, 16, 4) * 30, anchors,
                                 torch.zeros(2, 1, dtype=torch.long), torch.tensor([[[0.0, 0, 16, 16]]] * 2),
                                 torch.tensor([[False], [False]]))
    assert not asg.fg_mask.any() and float(asg.scores.sum()) == 0
