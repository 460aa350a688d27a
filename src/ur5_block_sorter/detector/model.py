"""A compact YOLOv8-style detector: C2f backbone with SPPF, PAN neck, anchor-free decoupled head
at strides 8/16/32 with distribution-focal box regression.

Sizes follow YOLOv8's scheme: base channels (64, 128, 256, 512, 1024) times `width`, base depths
(3, 6, 6, 3) times `depth` (at least 1 bottleneck). Input (B, 3, H, W) float in [0, 1], H and W
multiples of 32.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
from torch import nn
import torch.nn.functional as F

from ur5_block_sorter.detector.boxes import dist2bbox, make_anchors


@dataclass(frozen=True)
class ModelConfig:
    """Hyperparameters of the network (saved with its weights)."""

    num_classes: int = 11
    width: float = 0.125        # channel multiplier of (64, 128, 256, 512, 1024)
    depth: float = 0.33         # multiplier of the bottleneck counts (3, 6, 6, 3)
    reg_max: int = 16           # DFL bins per box side (distances 0 .. reg_max-1 strides)
    max_channels: int = 1024
    head_channels: int = 0      # width of both head branches; 0 -> YOLOv8's rule

    def to_dict(self) -> dict:
        return asdict(self)


STRIDES: tuple[int, int, int] = (8, 16, 32)


class Conv(nn.Module):
    """Conv2d (no bias) + BatchNorm + SiLU; 'same' padding for odd kernels."""

    def __init__(self, c_in: int, c_out: int, k: int = 1, s: int = 1):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, k, s, k // 2, bias=False)
        self.bn = nn.BatchNorm2d(c_out, eps=1e-3, momentum=0.03)
        self.act = nn.SiLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))


class Bottleneck(nn.Module):
    """Two 3x3 convs with an optional residual connection (when channels match)."""

    def __init__(self, c: int, shortcut: bool = True):
        super().__init__()
        self.cv1 = Conv(c, c, 3)
        self.cv2 = Conv(c, c, 3)
        self.add = shortcut

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.cv2(self.cv1(x))
        return x + y if self.add else y


class C2f(nn.Module):
    """CSP block with two-way split: 1x1 to 2c, n bottlenecks chained on one half, every
    intermediate output concatenated ((2 + n) c channels) and fused by a 1x1 conv."""

    def __init__(self, c_in: int, c_out: int, n: int = 1, shortcut: bool = False):
        super().__init__()
        self.c = c_out // 2
        self.cv1 = Conv(c_in, 2 * self.c, 1)
        self.cv2 = Conv((2 + n) * self.c, c_out, 1)
        self.m = nn.ModuleList(Bottleneck(self.c, shortcut) for _ in range(n))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = list(self.cv1(x).chunk(2, 1))          # 2 x (B, c, H, W)
        for m in self.m:
            y.append(m(y[-1]))
        return self.cv2(torch.cat(y, 1))            # (B, c_out, H, W)


class SPPF(nn.Module):
    """Spatial pyramid pooling (fast): three chained 5x5 max-pools, concatenated."""

    def __init__(self, c_in: int, c_out: int, k: int = 5):
        super().__init__()
        c_mid = c_in // 2
        self.cv1 = Conv(c_in, c_mid, 1)
        self.cv2 = Conv(c_mid * 4, c_out, 1)
        self.pool = nn.MaxPool2d(k, 1, k // 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = [self.cv1(x)]
        for _ in range(3):
            y.append(self.pool(y[-1]))
        return self.cv2(torch.cat(y, 1))


class DFL(nn.Module):
    """Distribution focal decode: the expectation of a softmax over reg_max bins, per side."""

    def __init__(self, reg_max: int):
        super().__init__()
        self.reg_max = reg_max
        self.register_buffer("bins", torch.arange(reg_max, dtype=torch.float32), persistent=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # x: (B, A, 4 * reg_max) -> (B, A, 4) distances in grid units
        b, a, _ = x.shape
        return x.view(b, a, 4, self.reg_max).softmax(-1) @ self.bins


class Detect(nn.Module):
    """Decoupled anchor-free head: per level a box branch (4 * reg_max logits) and a class
    branch (num_classes logits)."""

    def __init__(self, num_classes: int, channels: tuple[int, ...], reg_max: int = 16,
                 head_channels: int = 0):
        super().__init__()
        self.nc, self.reg_max, self.nl = num_classes, reg_max, len(channels)
        c2 = head_channels or max(16, channels[0] // 4, reg_max * 4)
        c3 = head_channels or max(channels[0], min(num_classes, 100))
        self.box = nn.ModuleList(
            nn.Sequential(Conv(c, c2, 3), Conv(c2, c2, 3), nn.Conv2d(c2, 4 * reg_max, 1)) for c in channels)
        self.cls = nn.ModuleList(
            nn.Sequential(Conv(c, c3, 3), Conv(c3, c3, 3), nn.Conv2d(c3, num_classes, 1)) for c in channels)
        self.dfl = DFL(reg_max)

    def init_bias(self, image_size: int = 640) -> None:
        """Box logits start flat; class logits start at a prior of ~5 objects per image."""
        for box, cls, s in zip(self.box, self.cls, STRIDES):
            nn.init.constant_(box[-1].bias, 1.0)
            nn.init.constant_(cls[-1].bias, math.log(5 / self.nc / (image_size / s) ** 2))

    def forward(self, feats: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor, list[tuple[int, int]]]:
        """Raw outputs: box logits (B, A, 4 * reg_max), class logits (B, A, nc), level shapes."""
        boxes, scores, shapes = [], [], []
        for i, x in enumerate(feats):
            b, _, h, w = x.shape
            shapes.append((h, w))
            boxes.append(self.box[i](x).flatten(2))      # (B, 4R, h*w)
            scores.append(self.cls[i](x).flatten(2))     # (B, nc, h*w)
        return (torch.cat(boxes, 2).transpose(1, 2).contiguous(),
                torch.cat(scores, 2).transpose(1, 2).contiguous(), shapes)


class YoloDetector(nn.Module):
    """Backbone (P3, P4, P5) -> PAN neck -> Detect head."""

    def __init__(self, cfg: ModelConfig = ModelConfig()):
        super().__init__()
        self.cfg = cfg

        def ch(c: int) -> int:
            return max(8, int(math.ceil(min(c, cfg.max_channels) * cfg.width / 8) * 8))

        def n(k: int) -> int:
            return max(round(k * cfg.depth), 1)

        c1, c2, c3, c4, c5 = (ch(c) for c in (64, 128, 256, 512, 1024))
        # backbone
        self.stem = Conv(3, c1, 3, 2)                                            # /2
        self.stage2 = nn.Sequential(Conv(c1, c2, 3, 2), C2f(c2, c2, n(3), True))  # /4
        self.stage3 = nn.Sequential(Conv(c2, c3, 3, 2), C2f(c3, c3, n(6), True))  # /8  -> P3
        self.stage4 = nn.Sequential(Conv(c3, c4, 3, 2), C2f(c4, c4, n(6), True))  # /16 -> P4
        self.stage5 = nn.Sequential(Conv(c4, c5, 3, 2), C2f(c5, c5, n(3), True), SPPF(c5, c5))  # /32
        # PAN neck: top-down then bottom-up
        self.td4 = C2f(c5 + c4, c4, n(3))
        self.td3 = C2f(c4 + c3, c3, n(3))
        self.down3 = Conv(c3, c3, 3, 2)
        self.bu4 = C2f(c3 + c4, c4, n(3))
        self.down4 = Conv(c4, c4, 3, 2)
        self.bu5 = C2f(c4 + c5, c5, n(3))
        self.head = Detect(cfg.num_classes, (c3, c4, c5), cfg.reg_max, cfg.head_channels)
        self.head.init_bias()

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, list[tuple[int, int]]]:
        """x (B, 3, H, W) in [0, 1] -> box logits (B, A, 4R), class logits (B, A, nc), level shapes."""
        p3 = self.stage3(self.stage2(self.stem(x)))                             # (B, c3, H/8, W/8)
        p4 = self.stage4(p3)                                                    # (B, c4, H/16, W/16)
        p5 = self.stage5(p4)                                                    # (B, c5, H/32, W/32)
        t4 = self.td4(torch.cat((F.interpolate(p5, scale_factor=2.0, mode="nearest"), p4), 1))
        o3 = self.td3(torch.cat((F.interpolate(t4, scale_factor=2.0, mode="nearest"), p3), 1))
        o4 = self.bu4(torch.cat((self.down3(o3), t4), 1))
        o5 = self.bu5(torch.cat((self.down4(o4), p5), 1))
        return self.head([o3, o4, o5])

    @torch.no_grad()
    def decode(self, box_logits: torch.Tensor, cls_logits: torch.Tensor,
               shapes: list[tuple[int, int]]) -> tuple[torch.Tensor, torch.Tensor]:
        """Raw outputs -> boxes (B, A, 4) xyxy in input pixels and class probabilities (B, A, nc)."""
        points, strides = make_anchors(shapes, list(STRIDES), box_logits.device, box_logits.dtype)
        boxes = dist2bbox(self.head.dfl(box_logits), points) * strides
        return boxes, cls_logits.sigmoid()


@torch.no_grad()
def fuse_conv_bn(model: nn.Module) -> nn.Module:
    """Fold every Conv's batch norm into its convolution (for inference; in place)."""
    for m in model.modules():
        if isinstance(m, Conv) and isinstance(m.bn, nn.BatchNorm2d):
            conv, bn = m.conv, m.bn
            scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)            # (C_out,)
            fused = nn.Conv2d(conv.in_channels, conv.out_channels, conv.kernel_size, conv.stride,
                              conv.padding, bias=True).to(conv.weight.device)
            fused.weight.copy_(conv.weight * scale.view(-1, 1, 1, 1))
            fused.bias.copy_(bn.bias - bn.running_mean * scale)
            m.conv, m.bn = fused, nn.Identity()
    return model


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
