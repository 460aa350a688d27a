"""Planned paths executed in the PyBullet simulation (ur5_block_sorter.sim, driven directly as
the client would: each point's 8 positions commanded at its time_from_start): the arm follows
them, grasps each block and stands it in the slot of its class, long side along world y."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes, frames, ur5_motion
from ur5_block_sorter.evaluation import SLOT_TOLERANCE_M
from ur5_block_sorter.motion import planning

sim_world = pytest.importorskip("ur5_block_sorter.sim.world")


@pytest.fixture(scope="module")
def sim():
    world = sim_world.SimWorld()
    yield world
    world.close()


def execute(sim, path) -> float:
    """Stream the path to the simulated arm; return the largest joint lag (rad) seen."""
    start, lag = sim.time_s, 0.0
    for row, t in zip(path.positions, path.times):
        sim.set_arm_command(row[:6], row[6:])
        while sim.time_s - start < t:
            sim.step()
        lag = max(lag, float(np.abs(sim.arm_state()[0] - row[:6]).max()))
    sim.step(48)  # let the released block settle
    return lag


def sort_block(sim, index):
    block = sim.ground_truth()[index]
    q, fingers = sim.arm_state()
    path = planning.plan_for_world_pose(q, fingers, block.position_m,
                                        frames.yaw_to_quaternion(block.yaw_rad), block.class_name)
    lag = execute(sim, path)
    after = sim.ground_truth()[index]
    cls = block_classes.block_class(block.class_name)
    slot_err = float(np.linalg.norm(after.position_m - np.array(cls.slot_position_m())))
    yaw_err = block_classes.yaw_error_rad(after.yaw_rad, block_classes.SLOT_YAW_RAD, cls.yaw_symmetry_rad)
    return lag, slot_err, yaw_err, after.tilt_rad


def test_a_scene_is_sorted_into_the_slots(sim):
    sim.reset(seed=3, n_blocks=4)
    for i in range(sim.n_blocks):
        lag, slot_err, yaw_err, tilt = sort_block(sim, i)
        assert lag < 0.05, f"block {i}: the arm lagged {lag:.3f} rad behind the path"
        # A block grasped by a leaning tool near the base axis may turn a few degrees and shift a
        # few mm in the grasp (seed 3: 5.2 mm for X1-Y1-Z2); the system's rule is 1 cm.
        assert slot_err < SLOT_TOLERANCE_M and yaw_err < math.radians(5) and tilt < math.radians(3), \
            f"block {i}: {slot_err * 1000:.1f} mm, {math.degrees(yaw_err):.1f} deg from its slot"
        assert sim.grasped_block() is None


def test_a_block_near_the_base_axis_is_grasped_with_the_leaning_tool(sim):
    sim.reset(seed=11, n_blocks=1, classes=["X1-Y2-Z2"])
    sim.place_block(0, 0.5 + 0.115, 0.35 + 0.01, yaw_rad=0.7)
    sim.step(24)
    lag, slot_err, yaw_err, tilt = sort_block(sim, 0)
    assert lag < 0.05 and slot_err < 0.005 and yaw_err < math.radians(5) and tilt < math.radians(3)


@pytest.mark.parametrize("yaws", [(0.26, -2.96), (0.9, 0.2), (-0.6, 1.3)])
def test_square_blocks_in_neighbouring_slots_leave_each_other_in_place(sim, yaws):
    # X2-Y2-Z2 and X2-Y2-Z2-FILLET have neighbouring slots, 91 mm apart for 62 mm blocks: opened
    # along the strip, the second one's pads stand 6 mm off the first (clearance 3 mm).
    sim.reset(seed=5, n_blocks=0, classes=["X2-Y2-Z2", "X2-Y2-Z2-FILLET"])
    sim.place_block(0, 0.21, 0.68, yaws[0])
    sim.place_block(1, 0.32, 0.46, yaws[1])
    sim.step(48)
    for i in range(2):
        _, slot_err, yaw_err, tilt = sort_block(sim, i)
        assert slot_err < SLOT_TOLERANCE_M and yaw_err < math.radians(5) and tilt < math.radians(3)
    first = sim.ground_truth()[0]
    cls = block_classes.block_class("X2-Y2-Z2")
    assert np.linalg.norm(first.position_m - np.array(cls.slot_position_m())) < SLOT_TOLERANCE_M
    assert block_classes.yaw_error_rad(first.yaw_rad, block_classes.SLOT_YAW_RAD, cls.yaw_symmetry_rad) < math.radians(5)


@pytest.mark.parametrize("yaw", [0.1, 0.1 + math.pi / 2, -1.2, 2.4])
def test_a_square_fillet_block_is_grasped_across_its_slope_and_placed(sim, yaw):
    # Closing along the slope, one pad meets only the low end's 9.5 mm face and pushes the block
    # through the grasp (placed 1-2 cm off); the planner closes across it (yaw modulo pi).
    sim.reset(seed=6, n_blocks=0, classes=["X2-Y2-Z2-FILLET"])
    sim.place_block(0, 0.3, 0.5, yaw)
    sim.step(48)
    q, fingers = sim.arm_state()
    block = sim.ground_truth()[0]
    path = planning.plan_for_world_pose(q, fingers, block.position_m,
                                        frames.yaw_to_quaternion(block.yaw_rad), block.class_name)
    grasp_world_yaw = -path.grasp_yaw   # base z points down
    assert block_classes.yaw_error_rad(grasp_world_yaw, block.yaw_rad, math.pi) < 1e-6
    _, slot_err, yaw_err, tilt = sort_block(sim, 0)
    assert slot_err < 0.005 and yaw_err < math.radians(3) and tilt < math.radians(3)


@pytest.mark.parametrize("name, xy, yaw_deg", [("X1-Y4-Z1", (0.361, 0.43), 67.5),
                                                ("X1-Y2-Z1", (0.42, 0.489), 22.5)])
def test_a_thin_block_no_centred_grasp_reaches_is_grasped_off_centre_and_stands_in_its_slot(sim, name, xy, yaw_deg):
    # 0.16 m from the base axis, at this yaw every centred grasp leans so far that the pads would
    # pass above the 18.5 mm body; grasped along its length further from the axis, it is not
    sim.reset(seed=11, n_blocks=1, classes=[name])
    sim.place_block(0, xy[0], xy[1], yaw_rad=math.radians(yaw_deg))
    sim.step(24)
    block = sim.ground_truth()[0]
    q, fingers = sim.arm_state()
    path = planning.plan_for_world_pose(q, fingers, block.position_m, frames.yaw_to_quaternion(block.yaw_rad), name)
    segments = np.asarray(path.segment)
    close = int(np.nonzero(segments == list(ur5_motion.SEGMENT_NAMES).index("close"))[0][0])
    tcp = frames.WORLD_T_BASE[:3, :3] @ np.asarray(path.desired_tcp)[close, :3] + frames.WORLD_T_BASE[:3, 3]
    offset_m = math.hypot(tcp[0] - block.position_m[0], tcp[1] - block.position_m[1])
    assert offset_m > 0.01                       # off its centre: the centred grasps were refused
    cls = block_classes.block_class(name)
    assert offset_m < cls.length_m / 2 - 0.01    # the pads stay on the body
    execute(sim, path)
    after = sim.ground_truth()[0]
    slot_err = float(np.linalg.norm(after.position_m - np.array(cls.slot_position_m())))
    yaw_err = block_classes.yaw_error_rad(after.yaw_rad, block_classes.SLOT_YAW_RAD, cls.yaw_symmetry_rad)
    assert slot_err < SLOT_TOLERANCE_M and yaw_err < math.radians(5) and after.tilt_rad < math.radians(3), \
        f"{slot_err * 1000:.1f} mm, {math.degrees(yaw_err):.1f} deg from its slot"
