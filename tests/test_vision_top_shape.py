"""The top's shape read from a block's points (vision.top_shape), on synthetic clouds whose
blocks have the tops of block_shapes, seen from the ZED camera of SPEC.md."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes
from ur5_block_sorter.vision import cloud, clustering, top_shape
from ur5_block_sorter.vision.synthetic import SynthBlock, render

Z2_CLASSES = [c.name for c in block_classes.BLOCK_CLASSES if c.nz == 2]


def _block_points(block: SynthBlock, noise_m: float, seed: int) -> np.ndarray:
    frame = render([block], noise_sigma_m=noise_m, rng=np.random.default_rng(seed))
    prepared = cloud.prepare(frame.points_cam)
    (idx,) = clustering.cluster_xy(prepared.object_points, clustering.ClusterConfig(min_points=40))
    return prepared.object_points[idx]


@pytest.mark.parametrize("name", Z2_CLASSES)
@pytest.mark.parametrize("x_m, yaw_rad", [(0.2, 0.0), (0.5, math.pi), (0.8, 0.7), (0.6, -2.2)])
def test_low_ends_count_the_sloped_ends_at_the_true_pose(name, x_m, yaw_rad):
    # Towards the camera, away from it, at the near and the far edge: the count is the top's.
    block = SynthBlock(name, x_m, 0.45, yaw_rad)
    pts = _block_points(block, 0.002, seed=int(10 * x_m))
    count = top_shape.low_end_count(pts, np.array([block.x_m, block.y_m]), block.yaw_rad, block.cls)
    assert count == top_shape.LOW_ENDS_OF_TOP[block.cls.top]


@pytest.mark.parametrize("name", ["X1-Y2-Z2", "X1-Y2-Z2-CHAMFER", "X1-Y2-Z2-TWINFILLET", "X2-Y2-Z2-FILLET"])
def test_low_ends_hold_at_7mm_depth_noise(name):
    block = SynthBlock(name, 0.45, 0.5, 2.6)
    pts = _block_points(block, 0.007, seed=3)
    assert top_shape.low_end_count(pts, np.array([block.x_m, block.y_m]), block.yaw_rad,
                                   block.cls) == top_shape.LOW_ENDS_OF_TOP[block.cls.top]


def test_the_low_end_of_a_chamfer_is_the_end_its_slope_runs_to():
    block = SynthBlock("X1-Y2-Z2-CHAMFER", 0.4, 0.4, 0.0)  # slope towards +x (block frame)
    pts = _block_points(block, 0.002, seed=4)
    ends = top_shape.read_ends(pts, np.array([0.4, 0.4]), 0.0, block.cls)
    low = [e.direction_xy for e in ends if not e.high]
    assert low == [(1.0, 0.0)]


def test_an_end_without_points_reads_low():
    # A sloped end facing away from the camera can be hidden: no point there, no flat top there.
    cls = block_classes.block_class("X1-Y2-Z2")
    flat_half = np.array([[x, y, 0.87 + cls.height_m] for x in np.linspace(-0.031, 0.0, 12)
                          for y in np.linspace(-0.015, 0.015, 6)])
    assert top_shape.low_end_count(flat_half, np.zeros(2), 0.0, cls) == 1


def test_the_top_is_checked_only_where_a_class_shares_footprint_and_height():
    tells = {c.name for c in block_classes.BLOCK_CLASSES if top_shape.shape_tells_apart(c)}
    assert tells == {"X1-Y2-Z2", "X1-Y2-Z2-CHAMFER", "X1-Y2-Z2-TWINFILLET", "X1-Y3-Z2",
                     "X1-Y3-Z2-FILLET", "X2-Y2-Z2", "X2-Y2-Z2-FILLET"}
    nothing = np.empty((0, 3))
    assert top_shape.top_matches(nothing, np.zeros(2), 0.0, block_classes.block_class("X1-Y4-Z1"))
    assert not top_shape.top_matches(nothing, np.zeros(2), 0.0, block_classes.block_class("X1-Y2-Z2"))


@pytest.mark.parametrize("yaw_rad", [0.3, 0.3 + math.pi / 2, 0.3 + math.pi, -1.0])
def test_a_square_fillet_block_gets_the_yaw_of_its_slope(yaw_rad):
    # Its footprint gives the yaw modulo 90 degrees; the low end says which axis the slope runs
    # along (the block's local x), so that the gripper closes across it.
    block = SynthBlock("X2-Y2-Z2-FILLET", 0.4, 0.45, yaw_rad)
    pts = _block_points(block, 0.002, seed=5)
    yaw_mod_quarter = (yaw_rad + math.pi / 4) % (math.pi / 2) - math.pi / 4
    got = top_shape.slope_yaw_rad(pts, np.array([block.x_m, block.y_m]), yaw_mod_quarter, block.cls)
    assert block_classes.yaw_error_rad(got, yaw_rad, math.pi) < math.radians(1)
