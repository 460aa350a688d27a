"""The gripper really holds blocks: a scripted grasp (reading the ground truth) lifts a block
of each width class, carries it and releases it upright; opening lets go."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter import block_classes, gripper
from ur5_block_sorter.client.joint_moves import holds_block
from ur5_block_sorter.sim import SimConfig, SimWorld
from ur5_block_sorter.testing import oracle


@pytest.fixture(scope="module")
def sim():
    w = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    yield w
    w.close()


@pytest.mark.parametrize("name", ["X1-Y2-Z1", "X1-Y4-Z2", "X2-Y2-Z2", "X2-Y2-Z2-FILLET"])
def test_a_scripted_grasp_lifts_carries_and_releases_a_block(sim, name):
    states = sim.reset(seed=7, classes=[name])
    sim.step(1200)     # 5 s: the resting block has fallen asleep; the pads must wake it
    start = states[0]
    cls = block_classes.block_class(name)
    target = (0.3, 0.6)
    result = oracle.pick_and_place(sim, 0, target, place_yaw=0.4)
    assert result.grasped, "the grasp constraint did not hold the block"
    assert result.lifted_m > 0.09
    end = sim.ground_truth()[0]
    assert sim.grasped_block() is None
    assert end.position_m[:2] == pytest.approx(target, abs=0.004)
    assert end.position_m[2] == pytest.approx(cls.rest_centre_z_m, abs=0.002)
    assert end.tilt_rad < 0.02
    assert block_classes.yaw_error_rad(end.yaw_rad, 0.4, cls.yaw_symmetry_rad) < 0.05
    _, fingers = sim.arm_state()
    assert np.all(fingers > cls.width_m / 2)          # opened past the block
    assert start.position_m[:2] != pytest.approx(target, abs=0.05)


def test_a_block_placed_in_its_slot_on_the_strip_stands_there(sim):
    sim.reset(seed=2, classes=["X1-Y3-Z2"])
    cls = block_classes.block_class("X1-Y3-Z2")
    x, y, z = cls.slot_position_m()
    oracle.pick_and_place(sim, 0, (x, y), block_classes.SLOT_YAW_RAD, place_surface_z=1.025)
    end = sim.ground_truth()[0]
    assert end.position_m == pytest.approx([x, y, z], abs=0.004)
    assert block_classes.yaw_error_rad(end.yaw_rad, block_classes.SLOT_YAW_RAD, cls.yaw_symmetry_rad) < 0.05


def test_closing_on_nothing_attaches_nothing_and_fingers_meet_their_target(sim):
    sim.reset(seed=0, n_blocks=0)
    q, _ = sim.arm_state()
    sim.set_arm_command(q, [0.0, 0.0])
    sim.step(240)
    assert sim.grasped_block() is None
    assert sim.arm_state()[1] == pytest.approx([0.0, 0.0], abs=5e-4)


def test_a_block_knocked_out_of_the_gripper_is_let_go(sim):
    sim.reset(seed=3, classes=["X1-Y2-Z2"])
    s = sim.ground_truth()[0]
    cls = block_classes.block_class("X1-Y2-Z2")
    x, y, z = s.position_m
    zg = oracle.grasp_tcp_z(cls, z)
    q, _ = sim.arm_state()
    down = oracle.tool_down_ik(x, y, zg, s.yaw_rad, q)
    open_f = np.full(2, gripper.finger_position_open(cls.width_m))
    closed_f = np.full(2, gripper.finger_position_closed(cls.width_m))
    oracle.move_to(sim, oracle.tool_down_ik(x, y, zg + 0.1, s.yaw_rad, q), open_f)
    oracle.move_to(sim, down, open_f)
    oracle.move_to(sim, down, closed_f, settle_steps=48)
    assert sim.grasped_block() == 0
    oracle.move_to(sim, oracle.tool_down_ik(x, y, zg + 0.1, s.yaw_rad, down), closed_f)
    # Holding it, the pads stand on the block's faces, short of their closed target.
    assert np.mean(sim.arm_state()[1]) == pytest.approx(cls.width_m / 2, abs=0.0015)
    sim.place_block(0, 0.25, 0.7, 0.0)
    sim.step(120)
    assert sim.grasped_block() is None
    assert sim.ground_truth()[0].position_m[:2] == pytest.approx([0.25, 0.7], abs=2e-3)
    # The fingers close on the empty air: a client sees the gripper narrower than the block.
    assert np.all(sim.arm_state()[1] < cls.width_m / 2 - 0.002)


@pytest.mark.parametrize("yaw_error, offset_m", [(0.15, 0.0), (-0.2, -0.005), (0.0, 0.006)])
def test_a_misaligned_grasp_squares_the_block_and_holds_it_firmly(sim, yaw_error, offset_m):
    sim.reset(seed=4, classes=["X1-Y2-Z2"])
    s = sim.ground_truth()[0]
    cls = block_classes.block_class("X1-Y2-Z2")
    x, y, z = s.position_m
    zg = oracle.grasp_tcp_z(cls, z)
    yaw = s.yaw_rad + yaw_error
    gx, gy = x - np.sin(s.yaw_rad) * offset_m, y + np.cos(s.yaw_rad) * offset_m
    q, _ = sim.arm_state()
    open_f = np.full(2, gripper.finger_position_open(cls.width_m))
    closed_f = np.full(2, gripper.finger_position_closed(cls.width_m))
    above = oracle.tool_down_ik(gx, gy, zg + 0.1, yaw, q)
    oracle.move_to(sim, above, open_f)
    down = oracle.tool_down_ik(gx, gy, zg, yaw, above)
    oracle.move_to(sim, down, open_f)
    oracle.move_to(sim, down, closed_f, settle_steps=48)
    oracle.move_to(sim, above, closed_f)
    held = sim.ground_truth()[0]
    tcp = sim.tcp_pose_world()
    # The squeeze turned the block square to the pads (long side along flange x).
    tool_yaw = np.arctan2(tcp[1, 0], tcp[0, 0])
    assert block_classes.yaw_error_rad(held.yaw_rad, tool_yaw, np.pi) < 0.05
    # (the course's taller blocks, squared from 11 degrees off, keep up to 1.4 degrees of tilt)
    assert held.tilt_rad < 0.03
    rel_before = np.linalg.inv(tcp) @ np.append(held.position_m, 1.0)
    # Swing the arm fast (full joint speed) and come back: the block must not slip or spin.
    swing = above.copy()
    swing[0] += 1.0
    oracle.move_to(sim, swing, closed_f)
    oracle.move_to(sim, above, closed_f)
    after = sim.ground_truth()[0]
    rel_after = np.linalg.inv(sim.tcp_pose_world()) @ np.append(after.position_m, 1.0)
    assert sim.grasped_block() == 0
    assert np.abs(rel_after - rel_before).max() < 1e-3
    assert block_classes.yaw_error_rad(after.yaw_rad, held.yaw_rad, 2 * np.pi) < 0.01
    assert after.position_m[2] > z + 0.09


def grasp_and_lift(sim, name, yaw_error, offset_m=0.0, settle_steps=48):
    """A block of class `name` placed at (0.3, 0.6), yaw 0.4, grasped with the tool turned by
    yaw_error (rad) and moved offset_m across the fingers, closed for settle_steps physics steps
    and lifted 0.1 m; returns (its class, the closed finger target)."""
    sim.reset(seed=4, classes=[name])
    sim.place_block(0, 0.3, 0.6, 0.4)
    sim.step(48)
    s = sim.ground_truth()[0]
    cls = block_classes.block_class(name)
    x, y, z = s.position_m
    zg = oracle.grasp_tcp_z(cls, z)
    gx, gy = x - np.sin(s.yaw_rad) * offset_m, y + np.cos(s.yaw_rad) * offset_m
    q, _ = sim.arm_state()
    open_f = np.full(2, gripper.finger_position_open(cls.width_m))
    closed_f = np.full(2, gripper.finger_position_closed(cls.width_m))
    above = oracle.tool_down_ik(gx, gy, zg + 0.1, s.yaw_rad + yaw_error, q)
    oracle.move_to(sim, above, open_f)
    down = oracle.tool_down_ik(gx, gy, zg, s.yaw_rad + yaw_error, above)
    oracle.move_to(sim, down, open_f)
    oracle.move_to(sim, down, closed_f, settle_steps=settle_steps)
    oracle.move_to(sim, above, closed_f)
    return cls, closed_f


@pytest.mark.parametrize("name", ["X1-Y1-Z2", "X1-Y2-Z2"])
@pytest.mark.parametrize("yaw_error", [0.009, -0.017, 0.035])
def test_a_grasp_a_degree_or_two_off_square_holds_the_block_square(sim, name, yaw_error):
    # Without squaring, a pad arriving at a 31 mm wide block 0.5-2 degrees off square kicked it
    # some 5 degrees round and the pads held it there: placed 3-5 degrees off its slot's yaw.
    cls, _ = grasp_and_lift(sim, name, yaw_error)
    assert sim.grasped_block() == 0
    tcp = sim.tcp_pose_world()
    tool_yaw = np.arctan2(tcp[1, 0], tcp[0, 0])
    held = sim.ground_truth()[0]
    assert block_classes.yaw_error_rad(held.yaw_rad, tool_yaw, cls.yaw_symmetry_rad) < np.radians(0.5)


def test_a_released_block_can_be_grasped_again(sim):
    sim.reset(seed=5, classes=["X1-Y3-Z2"])
    oracle.pick_and_place(sim, 0, (0.3, 0.55), place_yaw=0.0)
    assert sim.grasped_block() is None
    result = oracle.pick_and_place(sim, 0, (0.7, 0.6), place_yaw=1.0)
    assert result.grasped and result.lifted_m > 0.09
    assert sim.ground_truth()[0].position_m[:2] == pytest.approx((0.7, 0.6), abs=0.004)


@pytest.mark.parametrize("name", ["X1-Y1-Z2", "X1-Y2-Z2", "X1-Y2-Z1"])
@pytest.mark.parametrize("yaw_error, offset_m", [(0.0, 0.0), (0.03, 0.002), (-0.05, -0.004)])
def test_held_fingers_read_the_blocks_width_not_how_far_the_squeeze_pressed(sim, name, yaw_error,
                                                                            offset_m):
    # The squeeze presses the pads into the block's collision shape before the grasp forms; the
    # fingers once held there (2.3 mm inside a 31 mm block, e2e seed 5) and the client read
    # "nothing held" at the release of a block it had carried to its slot.
    cls, closed_f = grasp_and_lift(sim, name, yaw_error, offset_m, settle_steps=96)
    assert sim.grasped_block() == 0
    fingers = sim.arm_state()[1]
    # never inside the block (a block still turning square in the pads may read a little wide)
    assert cls.width_m - 0.0003 <= fingers.sum() <= cls.width_m + 0.002
    assert holds_block(fingers, closed_f)   # what the client reads at the release


def test_pads_stopped_on_a_block_s_end_do_not_grasp_it_nor_carry_it_off(sim):
    # A X1-Y3-Z2-FILLET misread as an X1-Y1-Z2 32 mm from its centre (e2e seed 217 under load),
    # the fingers closing along its length: they stop on its end, wider than the block. Formed
    # there, the grasp turned the block square through the pads; after the let-go the pads,
    # inside its walls, hooked it and the rise carried it 0.1 m up (0.3 m in the episode).
    sim.reset(seed=4, classes=["X1-Y3-Z2-FILLET"])
    sim.place_block(0, 0.3, 0.6, 0.4)
    sim.step(48)
    s = sim.ground_truth()[0]
    read_as = block_classes.block_class("X1-Y1-Z2")
    x, y, z = s.position_m
    zg = oracle.grasp_tcp_z(read_as, z)
    along = 0.032
    gx, gy = x + np.cos(s.yaw_rad) * along, y + np.sin(s.yaw_rad) * along
    q, _ = sim.arm_state()
    open_f = np.full(2, gripper.finger_position_open(read_as.width_m))
    closed_f = np.full(2, gripper.finger_position_closed(read_as.width_m))
    yaw = s.yaw_rad + np.pi / 2 - 0.04            # closing along the block's length
    above = oracle.tool_down_ik(gx, gy, zg + 0.1, yaw, q)
    oracle.move_to(sim, above, open_f)
    down = oracle.tool_down_ik(gx, gy, zg, yaw, above)
    oracle.move_to(sim, down, open_f)
    oracle.move_to(sim, down, closed_f, settle_steps=48)
    assert sim.grasped_block() is None
    fingers = sim.arm_state()[1]
    let_go = np.minimum(fingers + gripper.OPEN_MARGIN_M, gripper.FINGER_MAX_M)
    oracle.move_to(sim, down, let_go, settle_steps=48)
    oracle.move_to(sim, above, let_go, settle_steps=120)
    assert sim.grasped_block() is None
    assert sim.ground_truth()[0].position_m[2] == pytest.approx(z, abs=0.01)   # still on the table
