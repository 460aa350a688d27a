"""Box geometry of the detector: encode/decode, IoU, CIoU, anchors."""
import torch

from ur5_block_sorter.detector.boxes import bbox2dist, bbox_ciou, box_iou, dist2bbox, make_anchors


def test_encode_then_decode_returns_the_boxes():
    g = torch.Generator().manual_seed(0)
    points = torch.rand(50, 2, generator=g) * 40
    lt = torch.rand(50, 2, generator=g) * 7
    rb = torch.rand(50, 2, generator=g) * 7
    boxes = torch.cat((points - lt, points + rb), 1)
    dist = bbox2dist(points, boxes, max_dist=15)
    assert torch.allclose(dist2bbox(dist, points), boxes, atol=1e-5)


def test_encoding_clamps_to_the_dfl_range():
    points = torch.tensor([[10.0, 10.0]])
    boxes = torch.tensor([[-30.0, 9.0, 11.0, 50.0]])
    dist = bbox2dist(points, boxes, max_dist=15)
    assert float(dist.max()) < 15 and float(dist.min()) >= 0


def test_iou_and_ciou_of_known_boxes():
    a = torch.tensor([[0.0, 0.0, 10.0, 10.0]])
    b = torch.tensor([[5.0, 0.0, 15.0, 10.0]])
    assert torch.allclose(box_iou(a, b), torch.tensor([[1 / 3]]), atol=1e-6)
    assert torch.allclose(bbox_ciou(a, a), torch.ones(1, 1), atol=1e-6)
    c = bbox_ciou(a, b)
    # same shape and size: CIoU = IoU - centre distance^2 / enclosing diagonal^2
    assert torch.allclose(c, torch.tensor([[1 / 3 - 25 / (15 ** 2 + 10 ** 2)]]), atol=1e-5)
    far = torch.tensor([[100.0, 100.0, 110.0, 110.0]])
    assert float(bbox_ciou(a, far)) < 0


def test_anchors_are_cell_centres_in_row_major_order():
    points, strides = make_anchors([(2, 3), (1, 1)], [8, 16])
    assert points.shape == (7, 2) and strides.shape == (7, 1)
    assert points[:4].tolist() == [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5], [0.5, 1.5]]
    assert strides[:, 0].tolist() == [8] * 6 + [16]
