"""The top's shape read from where a block's studs stand (vision.top_shape), on synthetic clouds
whose blocks have the tops and studs of block_shapes, seen from the ZED camera of SPEC.md."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes
from ur5_block_sorter.vision import cloud, clustering, top_shape
from ur5_block_sorter.testing.synthetic import SynthBlock, render

FAMILY_CLASSES = [c.name for c in block_classes.BLOCK_CLASSES if top_shape.shape_tells_apart(c)]


def _block_points(block: SynthBlock, noise_m: float, seed: int) -> np.ndarray:
    frame = render([block], noise_sigma_m=noise_m, rng=np.random.default_rng(seed))
    prepared = cloud.prepare(frame.points_cam)
    (idx,) = clustering.cluster_xy(prepared.object_points, clustering.ClusterConfig(min_points=40))
    return prepared.object_points[idx]


@pytest.mark.parametrize("name", FAMILY_CLASSES)
@pytest.mark.parametrize("x_m, yaw_rad", [(0.15, 0.0), (0.5, math.pi), (0.85, 0.7), (0.6, -2.2)])
def test_the_studs_name_the_top_at_the_true_pose(name, x_m, yaw_rad):
    # Near and far, the studs towards the camera or away from it: the class of the top.
    block = SynthBlock(name, x_m, 0.45, yaw_rad)
    pts = _block_points(block, 0.002, seed=int(10 * x_m))
    for given in [block.cls] + top_shape.siblings(block.cls):     # whatever the detector said
        assert top_shape.top_class(pts, np.array([block.x_m, block.y_m]), block.yaw_rad, given).name == name
    assert top_shape.top_matches(pts, np.array([block.x_m, block.y_m]), block.yaw_rad, block.cls)


@pytest.mark.parametrize("name", FAMILY_CLASSES)
@pytest.mark.parametrize("x_m", [0.2, 0.8])
def test_the_studs_name_the_top_at_7mm_depth_noise(name, x_m):
    block = SynthBlock(name, x_m, 0.5, 2.6)
    pts = _block_points(block, 0.007, seed=3)
    centre = np.array([block.x_m, block.y_m])
    assert top_shape.top_matches(pts, centre, block.yaw_rad, block.cls)
    for other in top_shape.siblings(block.cls):
        assert not top_shape.top_matches(pts, centre, block.yaw_rad, other)


def test_a_z1_blocks_studs_stand_at_a_z2_bodys_height_not_on_its_studs():
    block = SynthBlock("X1-Y4-Z1", 0.4, 0.45, 0.3)
    pts = _block_points(block, 0.002, seed=1)
    top = np.percentile(pts[:, 2], 95) - 0.87
    assert top == pytest.approx(block.cls.top_of_studs_m, abs=0.002)
    assert top == pytest.approx(block_classes.block_class("X1-Y4-Z2").height_m, abs=0.002)
    assert top_shape.is_stud_point(pts, block.cls).sum() > 50
    assert not top_shape.is_stud_point(pts, block_classes.block_class("X1-Y4-Z2")).any()


def test_too_few_stud_points_read_no_top():
    # A block hidden behind another, or cut by the table's edge: no top is read, and a class
    # whose top must be told apart from its siblings' fails; the others need no top.
    cls = block_classes.block_class("X1-Y2-Z2")
    body_top_only = np.array([[x, y, 0.87 + cls.height_m] for x in np.linspace(-0.03, 0.03, 12)
                              for y in np.linspace(-0.015, 0.015, 6)])
    assert top_shape.top_class(body_top_only, np.zeros(2), 0.0, cls) is None
    assert not top_shape.top_matches(body_top_only, np.zeros(2), 0.0, cls)
    assert top_shape.top_matches(np.empty((0, 3)), np.zeros(2), 0.0, block_classes.block_class("X1-Y4-Z1"))


def test_the_top_is_checked_only_where_a_class_shares_footprint_and_height():
    assert set(FAMILY_CLASSES) == {"X1-Y2-Z2", "X1-Y2-Z2-CHAMFER", "X1-Y2-Z2-TWINFILLET", "X1-Y3-Z2",
                                   "X1-Y3-Z2-FILLET", "X2-Y2-Z2", "X2-Y2-Z2-FILLET"}


@pytest.mark.parametrize("yaw_rad", [0.3, 0.3 + math.pi / 2, 0.3 + math.pi, -1.0])
@pytest.mark.parametrize("noise_m", [0.002, 0.007])
def test_a_square_fillet_block_gets_the_yaw_of_its_slope(yaw_rad, noise_m):
    # Its footprint gives the yaw modulo 90 degrees; its studs (on one half of the slope's axis)
    # say which axis the slope runs along (the block's local x), so that the gripper closes across it.
    block = SynthBlock("X2-Y2-Z2-FILLET", 0.4, 0.45, yaw_rad)
    pts = _block_points(block, noise_m, seed=5)
    yaw_mod_quarter = (yaw_rad + math.pi / 4) % (math.pi / 2) - math.pi / 4
    got = top_shape.slope_yaw_rad(pts, np.array([block.x_m, block.y_m]), yaw_mod_quarter, block.cls)
    assert block_classes.yaw_error_rad(got, yaw_rad, math.pi) < math.radians(1)
