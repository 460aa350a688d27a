"""Vision on the course's blocks (studs 19.5 mm tall): every class near and far, at the depth
noise of the project (2 mm) and of the course's simulator (7 mm), through the whole pipeline on
synthetic clouds with a perfect detector, and with a detector that names the wrong height."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes
from ur5_block_sorter.vision.pipeline import PipelineConfig, VisionPipeline
from ur5_block_sorter.testing.synthetic import OracleDetector, SynthBlock, render

pytestmark = pytest.mark.timeout(120)


def _run(blocks, noise_m, seed, overrides=None):
    frame = render(blocks, noise_sigma_m=noise_m, rng=np.random.default_rng(seed))
    pipe = VisionPipeline(OracleDetector(blocks, 1280, 720, overrides=overrides))
    try:
        return pipe.process(frame.rgb, frame.points_cam, frame.intrinsics)
    finally:
        pipe.close()


@pytest.mark.parametrize("name", block_classes.CLASS_NAMES)
@pytest.mark.parametrize("x_m, noise_m", [(0.15, 0.002), (0.8, 0.002), (0.15, 0.007), (0.8, 0.007)])
def test_every_class_is_found_with_its_class_and_pose_and_the_body_height(name, x_m, noise_m):
    block = SynthBlock(name, x_m, 0.5, 0.4)
    result = _run([block], noise_m, seed=int(100 * x_m) + int(1e4 * noise_m))
    assert [b.class_name for b in result.blocks] == [name]
    (got,) = result.blocks
    assert math.hypot(got.position_m[0] - x_m, got.position_m[1] - 0.5) < (0.003 if noise_m < 0.005 else 0.005)
    assert block_classes.yaw_error_rad(got.yaw_rad, 0.4, block.cls.yaw_symmetry_rad) < math.radians(3)
    # the grasp and the placement use the body: the pose's z is the body's centre, not the studs'
    assert got.position_m[2] == pytest.approx(0.87 + block.cls.height_m / 2)


@pytest.mark.parametrize("true_name, said", [("X1-Y4-Z1", "X1-Y4-Z2"), ("X1-Y2-Z1", "X1-Y2-Z2"),
                                             ("X1-Y4-Z2", "X1-Y4-Z1"), ("X1-Y2-Z2", "X1-Y2-Z1")])
@pytest.mark.parametrize("noise_m", [0.002, 0.007])
def test_a_z1_block_is_never_returned_as_z2_nor_the_reverse(true_name, said, noise_m):
    # A Z1 block's stud tops stand at a Z2 body's height: the height check compares the points'
    # top with the class's top of studs (38 vs 57 mm), so the detector's wrong height is refused
    # and the cloud alone names the block.
    block = SynthBlock(true_name, 0.45, 0.45, -0.8)
    result = _run([block], noise_m, seed=7, overrides={0: (said, 0.95)})
    assert said not in [b.class_name for b in result.blocks]
    for got in result.blocks:   # the cloud's own name, or one it is not sure of (looked at again)
        assert got.class_name == true_name or (len(got.possible_classes) > 1 and true_name in got.possible_classes)


def _two_blocks():
    return [SynthBlock("X1-Y4-Z2", 0.3, 0.55, 0.2), SynthBlock("X1-Y2-Z1", 0.6, 0.5, -0.7)]


def test_an_unsure_box_the_cloud_confirms_alone_is_returned_beside_the_sure_ones():
    blocks = _two_blocks()
    result = _run(blocks, 0.002, seed=3, overrides={1: ("X1-Y2-Z1", 0.45)})
    assert sorted(b.class_name for b in result.blocks) == ["X1-Y2-Z1", "X1-Y4-Z2"]
    off = VisionPipeline(OracleDetector(blocks, 1280, 720, overrides={1: ("X1-Y2-Z1", 0.45)}),
                         PipelineConfig(cloud_confirm_min_confidence=None))
    frame = render(blocks, noise_sigma_m=0.002, rng=np.random.default_rng(3))
    try:   # the report's threshold alone holds the unsure block back for a later round
        assert [b.class_name for b in off.process(frame.rgb, frame.points_cam,
                                                  frame.intrinsics).blocks] == ["X1-Y4-Z2"]
    finally:
        off.close()


@pytest.mark.parametrize("said, confidence", [("X1-Y2-Z2", 0.45), ("X1-Y2-Z1", 0.2)])
def test_an_unsure_box_is_held_back_when_the_cloud_disagrees_or_it_is_too_unsure(said, confidence):
    result = _run(_two_blocks(), 0.002, seed=3, overrides={1: (said, confidence)})
    assert [b.class_name for b in result.blocks] == ["X1-Y4-Z2"]


@pytest.mark.parametrize("value", [0.9, -0.1, float("nan")])
def test_a_cloud_confirm_threshold_out_of_range_is_refused(value):
    with pytest.raises(ValueError, match=r"cloud_confirm_min_confidence = .* is out of range; allowed 0 \.\. 0\.65"):
        PipelineConfig(cloud_confirm_min_confidence=value)

