"""Network shapes, the loss when over-fitting one batch, and checkpoint / resume."""
import numpy as np
import pytest
import torch

from ur5_block_sorter.detector.loss import DetectionLoss
from ur5_block_sorter.detector.model import ModelConfig, YoloDetector, fuse_conv_bn


def _synthetic_batch(n: int, h: int, w: int, seed: int):
    """Images with coloured rectangles (class = colour) on grey, and their targets."""
    rng = np.random.default_rng(seed)
    imgs = np.full((n, h, w, 3), 150, np.uint8)
    rows = []
    for i in range(n):
        for _ in range(2):
            c = int(rng.integers(3))
            bw, bh = int(rng.integers(12, 30)), int(rng.integers(12, 30))
            x, y = int(rng.integers(0, w - bw)), int(rng.integers(0, h - bh))
            imgs[i, y:y + bh, x:x + bw] = [(230, 30, 30), (30, 200, 30), (30, 30, 230)][c]
            rows.append([i, c, x, y, x + bw, y + bh])
    return imgs, np.array(rows, np.float32)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_output_shapes_on_a_random_tensor():
    model = YoloDetector(ModelConfig(num_classes=11, width=0.125, head_channels=32)).eval()
    x = torch.rand(2, 3, 96, 160)
    box, cls, shapes = model(x)
    anchors = sum(96 // s * 160 // s for s in (8, 16, 32))
    assert shapes == [(12, 20), (6, 10), (3, 5)]
    assert box.shape == (2, anchors, 4 * 16) and cls.shape == (2, anchors, 11)
    boxes, probs = model.decode(box, cls, shapes)
    assert boxes.shape == (2, anchors, 4) and float(probs.min()) >= 0 and float(probs.max()) <= 1


def test_fused_model_gives_the_same_outputs():
    torch.manual_seed(0)
    model = YoloDetector(ModelConfig(num_classes=3, width=0.125, head_channels=16))
    model.train()
    model(torch.rand(4, 3, 64, 64))          # move the batch-norm statistics off their defaults
    model.eval()
    x = torch.rand(1, 3, 64, 96)
    with torch.no_grad():
        ref = model(x)
        fused = fuse_conv_bn(model)(x)
    assert torch.allclose(ref[0], fused[0], atol=1e-4) and torch.allclose(ref[1], fused[1], atol=1e-4)


def test_loss_falls_when_overfitting_one_small_batch():
    torch.manual_seed(0)
    imgs, rows = _synthetic_batch(2, 64, 96, seed=1)
    x = torch.from_numpy(imgs).permute(0, 3, 1, 2).float() / 255
    t = torch.from_numpy(rows)
    model = YoloDetector(ModelConfig(num_classes=3, width=0.125, head_channels=16))
    loss_fn = DetectionLoss(3)
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(60):
        loss, parts = loss_fn(*model(x), t)
        assert torch.isfinite(loss) and parts.shape == (3,)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    # The loss first rises (the soft targets grow with the IoU of the predicted boxes), then falls.
    assert np.mean(losses[-5:]) < 0.5 * max(losses)
    assert losses[-1] < losses[0]


def test_loss_without_any_box_trains_only_the_classes():
    model = YoloDetector(ModelConfig(num_classes=3, width=0.125, head_channels=16))
    loss, parts = DetectionLoss(3)(*model(torch.rand(1, 3, 64, 64)), torch.zeros(0, 6))
    assert torch.isfinite(loss) and float(parts[0]) == 0 and float(parts[2]) == 0 and float(parts[1]) > 0
