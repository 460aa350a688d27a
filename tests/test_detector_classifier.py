"""The box classifier's pure parts: patches, geometry, the two stages' vote, weights files."""
import numpy as np
import pytest
import torch

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.detector.classifier import (SIZE_SCALE_PX, WINDOW_GAIN, WINDOW_MARGIN_PX, BlockClassifier,
                                                  ClassifierConfig, box_geometry, box_patches,
                                                  fuse_class_probs, load_classifier, save_classifier)


def _image_with_rectangle(x1, y1, x2, y2, colour=(200, 40, 40)):
    img = np.full((120, 200, 3), 30, np.uint8)
    img[y1:y2, x1:x2] = colour
    return img


def test_a_patch_is_centred_on_its_box_and_keeps_the_aspect_ratio():
    img = _image_with_rectangle(60, 50, 100, 70)        # 40 x 20 px
    patch = box_patches(img, np.array([[60, 50, 100, 70]]), 48)[0]
    assert patch.shape == (48, 48, 3)
    red = patch[..., 0] > 115
    rows, cols = np.nonzero(red)
    assert abs((cols.min() + cols.max()) / 2 - 23.5) <= 0.5 and abs((rows.min() + rows.max()) / 2 - 23.5) <= 0.5
    scale = 48 / (WINDOW_GAIN * 40 + WINDOW_MARGIN_PX)
    assert abs(red.any(0).sum() - 40 * scale) <= 1.5 and abs(red.any(1).sum() - 20 * scale) <= 1.5


def test_a_box_at_the_image_edge_repeats_the_edge():
    img = _image_with_rectangle(0, 0, 10, 10)
    patch = box_patches(img, np.array([[0, 0, 10, 10]]), 32)[0]
    assert patch[0, 0, 0] > 115                          # beyond the corner: the corner's colour


def test_no_boxes_give_no_patches():
    assert box_patches(np.zeros((50, 50, 3), np.uint8), np.zeros((0, 4)), 48).shape == (0, 48, 48, 3)


def test_geometry_is_the_centre_in_image_fractions_and_the_size_in_scaled_pixels():
    g = box_geometry(np.array([[10.0, 20.0, 50.0, 40.0]]), (200, 100))
    assert np.allclose(g, [[30 / 200, 30 / 100, 40 / SIZE_SCALE_PX, 20 / SIZE_SCALE_PX]])


def test_the_vote_follows_the_classifier_without_the_detector_and_weighs_both_with_it():
    cls = np.array([[0.6, 0.4, 0.0], [0.1, 0.9, 0.0]])
    det = np.array([[0.1, 0.9, 0.1], [0.5, 0.5, 0.1]])
    assert fuse_class_probs(cls, det, power=0.0).tolist() == [0, 1]
    # 0.6 * 0.1 ** 0.5 = 0.19 < 0.4 * 0.9 ** 0.5 = 0.38: a confident detector tips a close call.
    assert fuse_class_probs(cls, det, power=0.5).tolist() == [1, 1]


def test_the_network_gives_one_row_of_logits_per_patch():
    net = BlockClassifier(ClassifierConfig(patch_size=32, widths=(4, 8, 8, 16), hidden=8)).eval()
    out = net(torch.rand(3, 3, 32, 32), torch.rand(3, 4))
    assert out.shape == (3, len(CLASS_NAMES))


def test_a_weights_file_reads_back_the_same_network(tmp_path):
    torch.manual_seed(0)
    net = BlockClassifier(ClassifierConfig(patch_size=32, widths=(4, 8, 8, 16), hidden=8)).eval()
    save_classifier(tmp_path / "c.pt", net, {"epoch": 3})
    back, blob = load_classifier(tmp_path / "c.pt")
    x, g = torch.rand(2, 3, 32, 32), torch.rand(2, 4)
    assert blob["extra"] == {"epoch": 3} and back.cfg == net.cfg
    assert torch.allclose(back(x, g), net(x, g), atol=2e-2)


def test_a_file_that_is_not_a_classifier_is_refused_with_a_reason(tmp_path):
    torch.save({"format": "something else"}, tmp_path / "x.pt")
    with pytest.raises(ValueError, match="not a block classifier"):
        load_classifier(tmp_path / "x.pt")
    with pytest.raises(FileNotFoundError, match="classifier weights not found"):
        load_classifier(tmp_path / "missing.pt")
