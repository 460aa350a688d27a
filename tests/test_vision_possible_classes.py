"""vision.possible_classes on ray-cast frames (testing.synthetic): what the cloud can and cannot
rule out, from the camera's geometry alone."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import frames
from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.vision import possible_classes as pc
from ur5_block_sorter.testing import synthetic
from ur5_block_sorter.vision.pipeline import VisionPipeline

LOOK_XY = (0.2, 0.55)


def sight_rad(xy) -> float:
    return math.atan2(xy[1] - frames.WORLD_P_CAMERA[1], xy[0] - frames.WORLD_P_CAMERA[0])


def one_block(name: str, xy, yaw: float, noise: float, seen_as: str | None = None):
    """The pipeline's answer for one block alone (the oracle detector names it `seen_as`) and
    what the possible-classes test says of its cluster under that name."""
    block = synthetic.SynthBlock(name, xy[0], xy[1], yaw)
    frame = synthetic.render([block], noise_sigma_m=noise, rng=np.random.default_rng(7))
    det = synthetic.OracleDetector([block], 1280, 720, overrides={0: (seen_as or name, 0.95)})
    result = VisionPipeline(det).process(frame.rgb, frame.points_cam, frame.intrinsics)
    rays, cloud_noise = pc.rays_of_prepared(result.prepared, frame.points_cam, frame.intrinsics)
    (cluster,) = result.clusters
    fit_yaw = result.blocks[0].yaw_rad if result.blocks else yaw
    return result, pc.possible_classes(cluster.points, seen_as or name, fit_yaw, rays, cloud_noise)


@pytest.mark.parametrize("name", CLASS_NAMES)
def test_near_the_camera_and_turned_45_degrees_every_class_is_the_only_one_possible(name):
    result, possible = one_block(name, LOOK_XY, sight_rad(LOOK_XY) + math.pi / 4, 0.002)
    assert [b.class_name for b in result.blocks] == [name]
    assert result.blocks[0].possible_classes == (name,)
    assert possible == [name]


@pytest.mark.parametrize("name", ["X1-Y1-Z2", "X1-Y2-Z2-CHAMFER", "X1-Y3-Z2-FILLET", "X2-Y2-Z2-FILLET"])
def test_at_high_noise_too(name):
    _, possible = one_block(name, LOOK_XY, sight_rad(LOOK_XY) - math.pi / 4, 0.007)
    assert possible == [name]


@pytest.mark.parametrize("true_class", ["X1-Y3-Z2-FILLET", "X1-Y2-Z2-CHAMFER"])
def test_a_sloped_block_facing_away_cannot_be_told_from_its_studded_end(true_class):
    # block +x (the stud) towards the camera: the slope falls away from it, behind the stud
    xy = (0.75, 0.65)
    _, possible = one_block(true_class, xy, sight_rad(xy) + math.pi, 0.002, seen_as="X1-Y1-Z2")
    assert possible == ["X1-Y1-Z2", "X1-Y2-Z2-CHAMFER", "X1-Y3-Z2-FILLET"]
    # (plain blocks of those lengths would show their further studs: ruled out)


def test_at_the_far_edge_rays_that_pass_the_block_leave_the_table_and_say_nothing():
    xy = (0.9, 0.65)
    _, possible = one_block("X1-Y3-Z2-FILLET", xy, sight_rad(xy) + math.pi, 0.002, seen_as="X1-Y1-Z2")
    assert possible[0] == "X1-Y1-Z2" and "X1-Y3-Z2-FILLET" in possible
    assert "X1-Y3-Z2" in possible   # its further studs would stand where no ray measured anything


def test_the_same_fillet_facing_the_camera_is_sure():
    xy = (0.9, 0.65)
    result, possible = one_block("X1-Y3-Z2-FILLET", xy, sight_rad(xy), 0.002)
    assert possible == ["X1-Y3-Z2-FILLET"]


def test_a_chamfer_behind_its_own_stud_is_possible_for_a_cube_in_line_with_the_camera_not_at_45_degrees():
    _, in_line = one_block("X1-Y1-Z2", LOOK_XY, sight_rad(LOOK_XY), 0.002)
    assert in_line == ["X1-Y1-Z2", "X1-Y2-Z2-CHAMFER"]
    _, turned = one_block("X1-Y1-Z2", LOOK_XY, sight_rad(LOOK_XY) + math.pi / 4, 0.002)
    assert turned == ["X1-Y1-Z2"]


def test_a_wrong_name_from_the_detector_does_not_hide_the_true_class():
    # the detector calls a near plain X1-Y2-Z2 a CHAMFER: the cloud still says X1-Y2-Z2 is possible
    _, possible = one_block("X1-Y2-Z2", (0.4, 0.4), 0.3, 0.002, seen_as="X1-Y2-Z2-CHAMFER")
    assert possible[0] == "X1-Y2-Z2-CHAMFER" and "X1-Y2-Z2" in possible


def test_the_free_space_test_counts_rays_that_run_through_a_solid():
    # a ray-cast table without blocks: a block hypothesised on it has every ray through it
    frame = synthetic.render([], noise_sigma_m=0.0)
    rays = pc.CameraRays.of_image(frame.points_cam, frame.intrinsics)
    drawn = pc.sample_rays(rays, np.array([0.4, 0.4]), 0.1)
    pose = pc.Pose((0.4, 0.4), 0.0, 0, 0.4, 0.4)
    through = pc.rays_through_solid(pc.block_classes.block_class("X1-Y2-Z2"), pose,
                                    pc.axis_samples(drawn, 0.0), 0.003, 0.006)
    assert through * drawn.pixels_per_ray > 200
    # ... and none through a block that is not there but under the table
    none = pc.rays_through_solid(pc.block_classes.block_class("X1-Y2-Z2"), pc.Pose((5.0, 5.0), 0.0, 0, 5.0, 5.0),
                                 pc.axis_samples(drawn, 0.0), 0.003, 0.006)
    assert none == 0


def test_a_block_no_rule_returns_whose_points_fit_several_classes_is_returned_not_sure():
    # an unsure box (0.3) on a sloped block facing away: its points fit the cube, the CHAMFER
    # and the FILLET; the report's rules and the footprint fit's hold it back; returned unsure
    xy = (0.75, 0.65)
    block = synthetic.SynthBlock("X1-Y3-Z2-FILLET", xy[0], xy[1], sight_rad(xy) + math.pi)
    frame = synthetic.render([block], noise_sigma_m=0.002, rng=np.random.default_rng(7))
    det = synthetic.OracleDetector([block], 1280, 720, confidence=0.3)
    result = VisionPipeline(det).process(frame.rgb, frame.points_cam, frame.intrinsics)
    assert result.rule == "special_unsure"
    (returned,) = result.blocks
    # named by the first class that fits (the FILLET's own shows too little of its length to fit)
    assert returned.class_name == "X1-Y1-Z2"
    assert returned.possible_classes[0] == "X1-Y1-Z2"
    assert {"X1-Y2-Z2-CHAMFER", "X1-Y3-Z2-FILLET"} <= set(returned.possible_classes)


def test_a_block_the_detector_misses_is_named_by_its_cloud_when_nothing_else_is_returned():
    block = synthetic.SynthBlock("X1-Y2-Z2", LOOK_XY[0], LOOK_XY[1], sight_rad(LOOK_XY) + math.pi / 4)
    frame = synthetic.render([block], noise_sigma_m=0.002, rng=np.random.default_rng(7))
    no_boxes = synthetic.OracleDetector([], 1280, 720)
    result = VisionPipeline(no_boxes).process(frame.rgb, frame.points_cam, frame.intrinsics)
    assert result.rule == "special_no_box"
    (returned,) = result.blocks
    assert returned.class_name == "X1-Y2-Z2" and returned.possible_classes[0] == "X1-Y2-Z2"
    assert math.hypot(returned.position_m[0] - block.x_m, returned.position_m[1] - block.y_m) < 0.003


@pytest.mark.parametrize("turn", [0.0, 0.2])
def test_a_square_that_may_be_a_longer_block_gets_the_yaw_along_that_blocks_length(turn):
    # an X1-Y4-Z2 at the far edge, its far part out of the camera's view, named X1-Y1-Z2: of the
    # square's equal yaws vision gives the one along the long block, so that a grasp at that
    # yaw closes across the width whichever block it is
    xy = (0.94, 0.65)
    yaw = sight_rad(xy) + turn
    block = synthetic.SynthBlock("X1-Y4-Z2", xy[0], xy[1], yaw)
    frame = synthetic.render([block], noise_sigma_m=0.002, rng=np.random.default_rng(7))
    det = synthetic.OracleDetector([block], 1280, 720, overrides={0: ("X1-Y1-Z2", 0.95)})
    result = VisionPipeline(det).process(frame.rgb, frame.points_cam, frame.intrinsics)
    (returned,) = result.blocks
    assert returned.class_name == "X1-Y1-Z2" and "X1-Y4-Z2" in returned.possible_classes
    assert abs(math.degrees(math.remainder(returned.yaw_rad - yaw, math.pi))) < 3.0
