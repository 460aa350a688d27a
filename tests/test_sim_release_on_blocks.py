"""The shipped castle, set block by block by the planner's paths in the simulation, stands as
designed: each block is let go just above the blocks it rests on
(design.RELEASE_ABOVE_BLOCKS_M), the blocks' contacts hold (SimConfig.block_friction_anchor), and
a block picked a millimetre off slides in the grasp into nesting (sim.arm.GRASP_MAX_FORCE_N).

Let go 5 mm up (the slots' release), a block's walls land at 0.3 m/s, 1.3 mm a physics step,
and sink into the lower block's 1.2 mm top plate; the contact there pushes sideways, the block
tilts and shoves its neighbours 0.75 mm away: on one layout of the materials the castle built so
toppled at its third level. Without friction anchors the finished castle turned by up to 3.9 deg
in 10 s (its bridge and crowns awake while the arm worked beside them). No vision here: the materials are teleported to the table's right part and picked
where ground truth has them; each block goes to its design pose in build order, with the
order's tool yaw (design.build_order), each path followed whole by the simulation's trajectory
follower (which waits for the arm before each finger move, as sim_node's does)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes, frames
from ur5_block_sorter.design import (RELEASE_ABOVE_BLOCKS_M, bill_of_materials, build_order, design_path,
                                     load_design)
from ur5_block_sorter.motion import planning
from ur5_block_sorter.sim import SimConfig, SimWorld

#: Where the materials wait: a grid on the table's right part, clear of the castle's site.
MATERIALS_X0_M, MATERIALS_Y0_M, MATERIALS_DX_M, MATERIALS_DY_M = 0.63, 0.32, 0.09, 0.14
#: Longest a path may take to be followed (s of simulation): a bound, not an expectation.
MAX_PATH_S = 30.0


def _follow(world: SimWorld, path) -> None:
    world.set_arm_trajectory(np.asarray(path.positions), np.asarray(path.times))
    end = world.time_s + MAX_PATH_S
    while world.arm.following and world.time_s < end:
        world.step()
    world.step(48)


def build_castle(release_above_m: float | None, pick_error_m: float = 0.0, pick_error_rad: float = 0.0):
    """The castle built from teleported materials; (build order, material index of each block id,
    ground truth 10 s after the last placement). With pick errors each material is picked where
    ground truth has it plus a normal error of that sigma (x, y; yaw), as from vision's reading."""
    rng = np.random.default_rng(0)
    design = load_design(design_path("castle"))
    order = build_order(design)
    classes = [c for c, n in sorted(bill_of_materials(design).items()) for _ in range(n)]
    world = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    try:
        world.reset(seed=0, classes=classes)
        for i in range(len(classes)):
            world.place_block(i, MATERIALS_X0_M + MATERIALS_DX_M * (i % 4), MATERIALS_Y0_M + MATERIALS_DY_M * (i // 4),
                              math.pi / 2 + 0.15 * (i % 3 - 1))     # long sides along y, 14 cm rows
        world.step(240)
        used: dict[str, int] = {}
        for block in order:
            truth = world.ground_truth()
            index = next(k for k, b in enumerate(truth) if b.class_name == block.class_name and k not in used.values())
            used[block.id] = index
            material = truth[index]
            q, fingers = world.arm_state()
            seen_xy = np.asarray(material.position_m[:2]) + rng.normal(0.0, pick_error_m, 2)
            seen_yaw = material.yaw_rad + rng.normal(0.0, pick_error_rad)
            path = planning.plan_for_world_pose(q, fingers, [*seen_xy, material.position_m[2]],
                                                frames.yaw_to_quaternion(seen_yaw), block.class_name,
                                                place_world=(*block.centre_m, block.yaw_rad),
                                                place_tool_yaw_world=block.grasp_yaw_rad,
                                                release_above_m=release_above_m)
            _follow(world, path)
        world.step(2400)        # 10 s: a block pushed off its studs creeps on, or falls
        return order, used, world.ground_truth()
    finally:
        world.close()


def _off_design(order, used, final) -> list[str]:
    """The ids of the blocks more than 3 mm or 3 deg from their design pose, or tilted 3 deg."""
    off = []
    for block in order:
        got = final[used[block.id]]
        symmetry = block_classes.block_class(block.class_name).yaw_symmetry_rad
        if (np.linalg.norm(got.position_m - np.asarray(block.centre_m)) > 0.003
                or abs(block_classes.yaw_error_rad(got.yaw_rad, block.yaw_rad, symmetry)) > math.radians(3)
                or got.tilt_rad > math.radians(3)):
            off.append(block.id)
    return off


def test_every_block_of_the_castle_stands_within_3_mm_and_3_deg_of_its_design_pose_10_s_on():
    assert _off_design(*build_castle(RELEASE_ABOVE_BLOCKS_M)) == []



def test_picked_with_vision_s_errors_the_castle_still_stands_as_designed():
    """Vision reads a block's centre within about a millimetre: each pick 1 mm (sigma) off along
    x and y and 0.3 deg in yaw. Held rigidly (300 N) such blocks landed on the studs and shoved
    the structure apart; held as the pads' friction holds them they slide into place."""
    assert _off_design(*build_castle(RELEASE_ABOVE_BLOCKS_M, pick_error_m=0.001,
                                     pick_error_rad=math.radians(0.3))) == []
