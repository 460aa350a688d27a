"""An explicit place instead of the class's slot: a free spot on the table (the client's
"look-again" place near the camera) or a reject tray beside the table. The block is released
where and as asked, every collision check still runs, and bad or unreachable places are refused."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes, frames, gripper, ur5_motion as m, world
from ur5_block_sorter.motion import planning
from ur5_block_sorter.motion.request import block_target_from_world

HOME = np.array(world.HOME_Q_RAD)
SEG = {name: i for i, name in enumerate(m.SEGMENT_NAMES)}
PARAMS = m.PlannerParams()


def rest_z(name):
    return block_classes.block_class(name).rest_centre_z_m


def plan(block_xy_yaw, name, place_world=None, q=HOME):
    x, y, yaw = block_xy_yaw
    return planning.plan_for_world_pose(q, [0, 0], [x, y, rest_z(name)], frames.yaw_to_quaternion(yaw),
                                        name, place_world=place_world)


def rows(path, segment):
    return np.flatnonzero(np.asarray(path.segment) == SEG[segment])


def tcp_world_pose(q_arm):
    """4x4 world <- TCP at these arm joints (the TCP: TOOL_LENGTH_M along flange z)."""
    t = frames.WORLD_T_BASE @ m.direct_kinematics(q_arm)
    t[:3, 3] += t[:3, 2] * gripper.TOOL_LENGTH_M
    return t


def block_world_at_release(path, block_xy_yaw, name):
    """World pose (4x4) of the block at the release: fixed in the tool from the close (where it
    rested on the table as requested) to the opening at the release (segment 'release')."""
    x, y, yaw = block_xy_yaw
    block = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    block[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    block[:3, 3] = [x, y, rest_z(name)]
    grasp = tcp_world_pose(path.positions[rows(path, "close")[0], :6])
    release = tcp_world_pose(path.positions[rows(path, "release")[0], :6])
    return release @ np.linalg.inv(grasp) @ block


def yaw_gap(a, b, symmetry):
    """|a - b| modulo the footprint's symmetry (rad)."""
    return abs(math.remainder(a - b, symmetry))


PLACES = [
    # class, block on the table (world x, y, yaw), place (world x, y, z, yaw; z None: the
    # class's rest height on the table, as at a reject tray at table height beyond the table's
    # far edge, world y 0.85..0.95), whether the grasp leans by more than 0.1 rad (the release
    # then leans alike so that the block stands upright)
    ("X1-Y3-Z2", (0.7, 0.5, 0.3), (0.2, 0.6, None, math.pi / 2), False),  # look-again spot
    ("X1-Y2-Z2", (0.7, 0.5, 0.3), (0.5, 0.9, 0.8887, 0.0), False),        # reject tray
    ("X1-Y2-Z1", (0.7, 0.5, -1.0), (0.15, 0.9, None, 0.4), False),        # thin: held above centre
    ("X2-Y2-Z2", (0.32, 0.46, 0.9), (0.2, 0.6, None, 0.7), False),        # square: symmetry pi/2
    ("X1-Y2-Z2", (0.5 + 0.15 * math.cos(math.radians(140)),               # near the base axis
                  0.35 + 0.15 * math.sin(math.radians(140)), 0.3), (0.2, 0.6, None, -0.5), True),
    ("X1-Y2-Z2", (0.8, 0.2, 0.0), (0.85, 0.9, None, 1.2), True),          # next to the strip
]


@pytest.mark.parametrize("name, block, place, leans", PLACES)
def test_the_block_is_released_where_and_as_asked(name, block, place, leans):
    px, py, z, pyaw = place
    z = rest_z(name) if z is None else z
    path = plan(block, name, place_world=(px, py, z, pyaw))
    if leans:
        assert path.grasp_tilt > 0.1
    b = block_world_at_release(path, block, name)
    # like the slot's: the block centre release_above_slot_m above where it will rest
    assert b[:3, 3] == pytest.approx([px, py, z + PARAMS.release_above_slot_m], abs=2e-3)
    assert math.acos(min(1.0, b[2, 2])) < math.radians(1)     # upright: it stands, not tips
    yaw = math.atan2(b[1, 0], b[0, 0])
    sym = block_classes.block_class(name).yaw_symmetry_rad
    assert yaw_gap(yaw, pyaw, sym) < math.radians(1)
    # the whole plan stays within the robot's limits and keeps the tool over the table / tray
    metrics = planning.measure(path)
    assert metrics.max_joint_speed <= PARAMS.max_joint_speed + 1e-9
    assert metrics.max_pos_err_m <= 0.002
    assert metrics.tcp_world_z.min() > world.TABLE_TOP_Z_M


def test_a_place_at_the_slot_gives_the_slot_plan():
    """The place's frames agree with the slot's: asked to put an X1-Y3-Z2 (not square, so the
    neighbour test plays no part) where its slot is, with the slot's yaw, the planner makes the
    very plan it makes without a place."""
    name, block = "X1-Y3-Z2", (0.2, 0.6, 0.4)
    slot = block_classes.block_class(name).slot_position_m()
    default = plan(block, name)
    at_slot = plan(block, name, place_world=(*slot, m.SLOT_YAW_RAD))
    assert at_slot.positions == pytest.approx(default.positions, abs=1e-9)
    assert at_slot.times == pytest.approx(default.times, abs=1e-9)
    assert plan(block, name, place_world=None).positions == pytest.approx(default.positions, abs=0)


def test_a_square_block_at_a_place_may_open_its_fingers_along_world_x():
    """The slot keeps a square block's opened fingers across the strip (its neighbours' slots lie
    along world x, test_motion_planner); a place has no neighbours, so its release takes the
    smallest wrist turn, whichever of the four yaws that is."""
    along_x = 0
    for yaw in (0.18, 0.9, -0.6, 1.3, 2.5, -2.9):
        p = plan((0.32, 0.46, yaw), "X2-Y2-Z2", place_world=(0.2, 0.6, rest_z("X2-Y2-Z2"), 0.0))
        along_x += abs(math.sin(p.release_yaw)) > 0.99
    assert along_x > 0


def test_the_collision_checks_still_run_at_a_place():
    # released next to the strip, long side along world x: the housing (0.146 m across the
    # fingers) would reach over the strip below its top
    with pytest.raises(m.PlanningError, match="gripper would hit the strip .* next to the place"):
        plan((0.7, 0.5, 0.3), "X1-Y2-Z2", place_world=(0.3, 0.17, rest_z("X1-Y2-Z2"), 0.0))


def test_a_place_under_the_base_axis_is_refused_with_a_reason():
    with pytest.raises(m.PlanningError, match="unreachable: .*the place"):
        plan((0.7, 0.5, 0.3), "X1-Y2-Z2", place_world=(0.5, 0.35, rest_z("X1-Y2-Z2"), 0.0))


def test_a_world_place_becomes_the_base_frame_place_the_core_takes():
    # base z points down: the point through frames, a yaw about world z is minus that about base z
    place = planning.place_target_from_world((0.2, 0.6, 0.889, 0.7))
    assert place.position_base == pytest.approx(frames.world_to_base(np.array([0.2, 0.6, 0.889])))
    assert place.yaw_base == pytest.approx(-0.7)
    name = "X1-Y3-Z2"
    target = block_target_from_world([0.7, 0.5, rest_z(name)], frames.yaw_to_quaternion(0.3), name)
    via_target = planning.plan_for_target(HOME, [0, 0], target, place=place)
    via_world = plan((0.7, 0.5, 0.3), name, place_world=(0.2, 0.6, 0.889, 0.7))
    assert via_target.positions == pytest.approx(via_world.positions, abs=0)


@pytest.mark.parametrize("place", [
    (math.nan, 0.6, 0.889, 0.0), (0.2, math.inf, 0.889, 0.0), (0.2, 0.6, 0.889, math.nan),
])
def test_a_non_finite_place_is_refused_naming_place_world(place):
    with pytest.raises(ValueError, match="place_world must be finite"):
        plan((0.7, 0.5, 0.3), "X1-Y2-Z2", place_world=place)


def test_a_place_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match=r"place_world must be \(x, y, z, yaw\)"):
        plan((0.7, 0.5, 0.3), "X1-Y2-Z2", place_world=(0.2, 0.6, 0.889))


def test_the_binding_takes_both_place_arguments_or_neither():
    block = frames.world_to_base(np.array([0.7, 0.5, rest_z("X1-Y2-Z2")]))
    place = frames.world_to_base(np.array([0.2, 0.6, rest_z("X1-Y2-Z2")]))
    args = (HOME, np.zeros(2), block, -0.3, "X1-Y2-Z2")
    with pytest.raises(ValueError, match="place_position_base and place_yaw_base go together"):
        m.plan_pick_and_place(*args, place_position_base=place)
    with pytest.raises(ValueError, match="place_position_base and place_yaw_base go together"):
        m.plan_pick_and_place(*args, place_yaw_base=0.5)
    with pytest.raises(ValueError, match="place_position_base: expected a 3-vector"):
        m.plan_pick_and_place(*args, place_position_base=place[:2], place_yaw_base=0.5)
    # the C++ core names the non-finite field
    with pytest.raises(ValueError, match="place_position .* must be finite"):
        m.plan_pick_and_place(*args, place_position_base=np.array([0.3, math.nan, 0.86]),
                              place_yaw_base=0.5)
    with pytest.raises(ValueError, match="place_yaw .* must be finite"):
        m.plan_pick_and_place(*args, place_position_base=place, place_yaw_base=math.inf)
    # both None: the slot, as without them
    slot = m.plan_pick_and_place(*args, place_position_base=None, place_yaw_base=None)
    assert slot.positions == pytest.approx(m.plan_pick_and_place(*args).positions, abs=0)
    placed = m.plan_pick_and_place(*args, place_position_base=place, place_yaw_base=-0.5)
    i = rows(placed, "release")[0]
    tcp = frames.base_to_world(m.tool_pose(placed.positions[i, :6])[0])
    assert tcp[:2] == pytest.approx([0.2, 0.6], abs=2e-3)   # a Z2 is grasped at its centre


def test_a_plan_to_a_place_chains_from_the_last_one():
    """A look-again place, then the same block from there to its slot: the second plan starts
    where the first ended (the arm above the place, fingers open)."""
    name = "X1-Y2-Z2"
    first = plan((0.7, 0.5, 0.3), name, place_world=(0.2, 0.6, rest_z(name), 1.0))
    q, fingers = first.positions[-1, :6], first.positions[-1, 6:]
    second = planning.plan_for_world_pose(q, fingers, [0.2, 0.6, rest_z(name)],
                                          frames.yaw_to_quaternion(1.0), name)
    assert second.positions[0, :6] == pytest.approx(q)


def _release_tool_yaw_world(path) -> float:
    """World yaw (rad, modulo pi) of the TCP's x at the release: the row where the fingers open."""
    k = rows(path, "release")[0]
    t = tcp_world_pose(np.asarray(path.positions)[k, :6])
    return math.atan2(t[1, 0], t[0, 0]) % math.pi


@pytest.mark.parametrize("quarter", [0, 1])
def test_a_required_tool_yaw_at_the_place_picks_that_side_of_a_square_for_the_fingers(quarter):
    # a design's square block whose one side stands against a neighbour: the opened fingers must
    # come down across the other side (PlacedBlock.grasp_yaw_rad)
    place_yaw = 0.3
    tool_yaw = place_yaw + quarter * math.pi / 2
    path = planning.plan_for_world_pose(HOME, [0, 0], [0.15, 0.30, rest_z("X1-Y1-Z2")], frames.yaw_to_quaternion(0.0),
                                        "X1-Y1-Z2", place_world=(0.30, 0.60, rest_z("X1-Y1-Z2"), place_yaw),
                                        place_tool_yaw_world=tool_yaw)
    got = _release_tool_yaw_world(path)
    assert abs(math.remainder(got - tool_yaw % math.pi, math.pi)) < math.radians(1.0)


def test_a_tool_yaw_the_place_does_not_allow_or_without_a_place_is_refused():
    pick = ([0.15, 0.30, rest_z("X1-Y2-Z2")], frames.yaw_to_quaternion(0.0), "X1-Y2-Z2")
    place = (0.30, 0.60, rest_z("X1-Y2-Z2"), 0.3)
    with pytest.raises(ValueError, match="place_tool_yaw .* is not allowed: allowed the place's yaw"):
        planning.plan_for_world_pose(HOME, [0, 0], *pick, place_world=place, place_tool_yaw_world=0.3 + math.pi / 2)
    with pytest.raises(ValueError, match="place_tool_yaw_world goes with place_world"):
        planning.plan_for_world_pose(HOME, [0, 0], *pick, place_tool_yaw_world=0.3)
    with pytest.raises(ValueError, match="must be finite"):
        planning.plan_for_world_pose(HOME, [0, 0], *pick, place_world=place, place_tool_yaw_world=float("inf"))


@pytest.mark.parametrize("above_m", [0.0, 0.0015, 0.012])
def test_the_release_height_can_be_asked_for(above_m):
    # a block set on blocks is let go just above them (design.RELEASE_ABOVE_BLOCKS_M)
    name, block = "X1-Y2-Z2", (0.7, 0.5, 0.3)
    place = (0.2, 0.6, rest_z(name) + 0.0375, 0.0)       # on a Z2 body: one level up
    path = planning.plan_for_world_pose(HOME, [0, 0], [*block[:2], rest_z(name)], frames.yaw_to_quaternion(block[2]),
                                        name, place_world=place, release_above_m=above_m)
    b = block_world_at_release(path, block, name)
    assert b[:3, 3] == pytest.approx([place[0], place[1], place[2] + above_m], abs=2e-3)
    assert b[2, 3] == pytest.approx(place[2] + above_m, abs=3e-4)


@pytest.mark.parametrize("above_m", [-0.001, m.MAX_RELEASE_ABOVE_M + 0.001, float("nan")])
def test_a_release_height_out_of_range_is_refused_naming_it(above_m):
    pick = ([0.7, 0.5, rest_z("X1-Y2-Z2")], frames.yaw_to_quaternion(0.0), "X1-Y2-Z2")
    place = (0.2, 0.6, rest_z("X1-Y2-Z2"), 0.0)
    with pytest.raises(ValueError, match="release_above_m"):
        planning.plan_for_world_pose(HOME, [0, 0], *pick, place_world=place, release_above_m=above_m)


def _pad_tilt_at_grasp_rad(path) -> float:
    """How far the fingers' closing line (tool y) leans from level at the close (rad)."""
    close = list(m.SEGMENT_NAMES).index("close")
    i = next(k for k, s in enumerate(path.segment) if s == close)
    closing = m.direct_kinematics(np.asarray(path.positions)[i, :6])[:3, 1]
    return math.asin(abs(closing[2]))


def _to_a_structure(block_xy_yaw, max_pad_tilt_rad=None):
    name = "X1-Y2-Z2"
    x, y, yaw = block_xy_yaw
    return planning.plan_for_world_pose(HOME, [0, 0], [x, y, rest_z(name)], frames.yaw_to_quaternion(yaw), name,
                                        place_world=(0.216, 0.532, rest_z(name) + 0.0375, math.pi / 2),
                                        release_above_m=0.0015, max_pad_tilt_rad=max_pad_tilt_rad)


def test_the_pad_limit_a_request_asks_holds_at_the_grasp():
    # 0.15 m from the base axis the tool leans; by default the pads may lean 2 deg, and the
    # block squeezed between them arrives so tilted; a structure's block asks 0.005 rad
    near_axis = (0.65, 0.35, 0.8)
    assert _pad_tilt_at_grasp_rad(_to_a_structure(near_axis)) > 0.02
    assert _pad_tilt_at_grasp_rad(_to_a_structure(near_axis, 0.005)) <= 0.005 + 1e-6


def test_a_pad_limit_no_grasp_keeps_to_is_refused_not_given_up():
    # by default the planner falls back to leaning pads where no grasp keeps them upright
    under_the_base = (0.38, 0.35, 1.6)
    assert _pad_tilt_at_grasp_rad(_to_a_structure(under_the_base)) > 0.1
    with pytest.raises(m.PlanningError, match="unreachable"):
        _to_a_structure(under_the_base, 0.005)


@pytest.mark.parametrize("limit", [-0.001, m.MAX_PAD_TILT_LIMIT_RAD + 0.001, float("nan")])
def test_a_pad_limit_out_of_range_is_refused_naming_it(limit):
    with pytest.raises(ValueError, match="max_pad_tilt_rad"):
        _to_a_structure((0.7, 0.5, 0.3), limit)
