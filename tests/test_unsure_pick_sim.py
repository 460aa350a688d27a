"""A block vision is not sure of, picked as the client picks it (cascade.grasped_as) with the
planner's path, really ends in the gripper: the rendered scene, the trained detector, the
vision pipeline, the planner and the simulated gripper, no ground truth but for the checks.

Scene seed 193 of 8 blocks holds a far X1-Y3-Z2-FILLET whose slope faces away from the camera:
vision reads its flat end as an X1-Y1-Z2 (32 mm from the block's centre) that may be a CHAMFER
or the FILLET. Grasped as the square, the planner may turn the grasp a quarter: the pads then
close along the block's length and one comes down on the slope."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import frames
from ur5_block_sorter.client.cascade import DetectedBlock, grasped_as
from ur5_block_sorter.motion import planning
from ur5_block_sorter.sim import SimConfig, SimWorld

LOOK_SPOT_XY_M = (0.130, 0.590)   # the client's first look-again spot (client.places)


@pytest.fixture(scope="module")
def first_read():
    from ur5_block_sorter.detector import Detector
    from ur5_block_sorter.vision.pipeline import PipelineConfig, VisionPipeline

    world = SimWorld(SimConfig())
    world.reset(seed=193, n_blocks=8)
    frame = world.capture()
    pipeline = VisionPipeline(Detector(), PipelineConfig())
    try:
        blocks = pipeline.process(frame.rgb, frame.points_cam, frame.intrinsics).blocks
    finally:
        pipeline.close()
    yield world, blocks
    world.close()


def _follow(world: SimWorld, path) -> bool:
    """Stream the path's rows at their times (simulated); whether the grasp ever formed."""
    start, held = world.time_s, False
    for row, t in zip(path.positions, path.times):
        world.set_arm_command(row[:6], row[6:])
        while world.time_s - start < t:
            world.step()
            held = held or world.grasped_block() is not None
    world.step(240)
    return held


def test_the_far_fillet_vision_reads_by_its_flat_end_is_held_across_its_width(first_read):
    world, blocks = first_read
    truth = {t.class_name: t for t in world.ground_truth()}
    fillet = truth["X1-Y3-Z2-FILLET"]
    nearest = min(blocks, key=lambda b: math.dist(b.position_m[:2], fillet.position_m[:2]))
    assert math.dist(nearest.position_m[:2], fillet.position_m[:2]) < 0.05, "vision returned no block there"
    block = grasped_as(DetectedBlock(nearest.class_name, nearest.position_m, nearest.yaw_rad,
                                     nearest.possible_classes))
    q, fingers = world.arm_state()
    place = (*LOOK_SPOT_XY_M, block.position_m[2], block.yaw_rad)
    path = planning.plan_for_world_pose(q, fingers, block.position_m, frames.yaw_to_quaternion(block.yaw_rad),
                                        block.class_name, place_world=place)
    assert _follow(world, path), "the grasp never formed"
    end = next(t for t in world.ground_truth() if t.class_name == "X1-Y3-Z2-FILLET")
    # carried: set down within a block's half length of the spot, upright, nothing else moved
    assert math.dist(end.position_m[:2], LOOK_SPOT_XY_M) < 0.05
    assert end.tilt_rad < 0.05
    for other in world.ground_truth():
        if other.class_name != "X1-Y3-Z2-FILLET":
            assert np.allclose(other.position_m, truth[other.class_name].position_m, atol=0.002), other.class_name
