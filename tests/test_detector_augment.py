"""Augmentations: the in-place mosaic keeps every block where the camera saw it."""
import numpy as np

from ur5_block_sorter.detector.augment import AugmentConfig, mosaic


def _sample(rng: np.random.Generator, w: int = 96, h: int = 64):
    img = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
    boxes = np.array([[5.0, 4.0, 20.0, 18.0], [60.0, 40.0, 80.0, 58.0]])
    return img, boxes, np.array([0, 1])


def test_in_place_mosaic_at_unit_zoom_takes_each_quadrant_from_the_same_place_of_its_source():
    rng = np.random.default_rng(1)
    samples = [_sample(rng) for _ in range(4)]
    out, boxes, classes = mosaic(samples, 96, 64, np.random.default_rng(2),
                                 AugmentConfig(scale=(1.0, 1.0), mosaic_in_place=True))
    # Each output pixel comes from the source of its quadrant at the same coordinates.
    matches = np.stack([np.all(out == s[0], axis=2) for s in samples])
    assert matches.any(axis=0).mean() > 0.99
    # The top-left block of sample 0 and the bottom-right block of sample 3 keep their boxes.
    assert any(np.allclose(b, [5, 4, 20, 18]) and c == 0 for b, c in zip(boxes, classes))
    assert any(np.allclose(b, [60, 40, 80, 58]) and c == 1 for b, c in zip(boxes, classes))


def test_default_mosaic_moves_blocks_away_from_where_they_were_seen():
    rng = np.random.default_rng(1)
    samples = [_sample(rng) for _ in range(4)]
    moved = 0
    for k in range(20):
        _, boxes, _ = mosaic(samples, 96, 64, np.random.default_rng(k), AugmentConfig())
        kept = [any(np.allclose(b, g, atol=0.5) for g in samples[0][1]) for b in boxes]
        moved += not all(kept)
    assert moved >= 15
