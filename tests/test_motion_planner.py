"""The section-3 planner: its waypoints (heights, circle points, the shorter arc, the gripper
steps), the grasp and release yaws, the robot's limits (item 3 of the issue) and bad requests."""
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
SHARP = m.PlannerParams()   # the report's geometry exactly: the circle route, corners not rounded
SHARP.corner_blend_m = 0.0
SHARP.polar_route = False
ARM_ACCEL_LIMITS = np.array([PARAMS.max_joint_accel] * 3 + [PARAMS.max_wrist_accel] * 3)
MODEL = m.Ur5Model.course()


def plan(x, y, yaw_world, name, q=HOME, fingers=(0.0, 0.0), params=None):
    cls = block_classes.block_class(name)
    return planning.plan_for_world_pose(q, fingers, [x, y, cls.rest_centre_z_m],
                                        frames.yaw_to_quaternion(yaw_world), name, params=params)


@pytest.fixture(scope="module")
def one_plan():
    """The report's waypoints, corners sharp (the rounded default: the tests of the timing)."""
    return plan(0.2, 0.6, 0.4, "X1-Y3-Z2", params=SHARP)


@pytest.fixture(scope="module")
def rounded_plan():
    return plan(0.2, 0.6, 0.4, "X1-Y3-Z2")


def rows(path, segment):
    return np.flatnonzero(np.asarray(path.segment) == SEG[segment])


def tcp_world(path, i):
    return frames.base_to_world(m.tool_pose(path.positions[i, :6])[0])


# ---- the circle ----

def test_circle_has_40_equally_spaced_points_at_std_height_around_the_base_axis():
    pts = m.circle_points(PARAMS)
    assert pts.shape == (40, 3)
    assert np.linalg.norm(pts[:, :2], axis=1) == pytest.approx(np.full(40, PARAMS.circle_radius_m))
    assert pts[:, 2] == pytest.approx(np.full(40, PARAMS.std_height_m + gripper.TOOL_LENGTH_M))
    chords = np.linalg.norm(np.diff(np.vstack([pts, pts[:1]]), axis=0), axis=1)
    assert chords == pytest.approx(np.full(40, chords[0]))


def test_nearest_circle_point_and_the_shorter_direction():
    pts = m.circle_points(PARAMS)
    assert m.nearest_circle_point(pts[7] * 0.3, PARAMS) == 7
    assert m.nearest_circle_point(np.array([0.2, -0.001, 0.5]), PARAMS) == 0
    assert m.shorter_circle_steps(0, 10, 40) == 10
    assert m.shorter_circle_steps(0, 30, 40) == -10
    assert m.shorter_circle_steps(38, 2, 40) == 4
    assert m.shorter_circle_steps(5, 5, 40) == 0
    assert abs(m.shorter_circle_steps(0, 20, 40)) == 20


# ---- the waypoints of one plan ----

def test_segments_come_in_the_order_of_the_report(one_plan):
    seg = np.asarray(one_plan.segment)
    order = [s for i, s in enumerate(seg) if i == 0 or s != seg[i - 1]]
    assert order == sorted(order) and set(order) >= {SEG[n] for n in (
        "up_to_std", "open", "down_to_block", "close", "up_from_block", "down_to_slot",
        "release", "up_from_slot")}
    assert [m.SEGMENT_REPORT_STEPS[s] for s in order] == sorted(m.SEGMENT_REPORT_STEPS[s] for s in order)


def test_travel_is_at_std_height_of_the_flange(one_plan):
    for name in ("to_circle", "circle", "to_block", "to_circle_2", "circle_2", "to_slot"):
        for i in rows(one_plan, name):
            flange = m.direct_kinematics(one_plan.positions[i, :6])
            assert flange[2, 3] == pytest.approx(PARAMS.std_height_m, abs=1e-3)
            assert one_plan.desired_tcp[i, 2] == pytest.approx(PARAMS.std_height_m + gripper.TOOL_LENGTH_M)


def test_rounded_corners_keep_the_travel_height_within_the_blend_and_do_not_stop(rounded_plan, one_plan):
    travel = np.concatenate([rows(rounded_plan, n) for n in
                             ("to_circle", "circle", "to_block", "to_circle_2", "circle_2", "to_slot")])
    flange_z = np.array([m.direct_kinematics(rounded_plan.positions[i, :6])[2, 3] for i in travel])
    # base z points down: never above STD_HEIGHT, at most one blend leg below it
    assert flange_z.min() >= PARAMS.std_height_m - 2e-3
    assert flange_z.max() <= PARAMS.std_height_m + PARAMS.corner_blend_m
    assert np.median(flange_z) == pytest.approx(PARAMS.std_height_m, abs=1e-3)
    # the arm need not brake to a crawl where a line meets the circle: the transfers take less time
    def transfer_s(path):
        idx = np.concatenate([rows(path, n) for n in ("to_circle", "circle", "to_block")])
        return path.times[idx.max()] - path.times[idx.min() - 1]
    assert transfer_s(rounded_plan) < 0.9 * transfer_s(one_plan)
    assert rounded_plan.times[-1] < one_plan.times[-1]


def travel_rows(path, names=("to_circle", "circle", "to_block")):
    return np.concatenate([rows(path, n) for n in names])


def test_between_two_places_off_the_circle_the_base_turns_all_the_way_on_the_polar_route():
    # both ends further from the base axis than the circle: radius and azimuth change together
    polar = plan(0.85, 0.62, 0.3, "X1-Y2-Z2")
    circle = plan(0.85, 0.62, 0.3, "X1-Y2-Z2", params=SHARP)
    idx = travel_rows(polar)
    r = np.linalg.norm(polar.desired_tcp[idx, :2], axis=1)
    assert len(rows(polar, "to_circle")) == 0 and len(rows(polar, "to_block")) == 0
    assert r.min() >= min(r[0], r[-1]) - 2e-3 and r.min() > PARAMS.circle_radius_m
    azimuth = np.unwrap(np.arctan2(polar.desired_tcp[idx, 1], polar.desired_tcp[idx, 0]))
    assert np.all(np.diff(azimuth) * np.sign(azimuth[-1] - azimuth[0]) > 0)  # turning all along
    assert polar.times[-1] < circle.times[-1]
    # the same grasp and release
    for name in ("down_to_block", "down_to_slot"):
        i, j = rows(polar, name)[-1], rows(circle, name)[-1]
        assert polar.positions[i, :6] == pytest.approx(circle.positions[j, :6], abs=1e-3)


def test_a_place_inside_the_circle_is_reached_by_the_circle_route():
    near = plan(0.55, 0.55, 0.3, "X1-Y2-Z2")   # 0.21 m from the base axis
    assert len(rows(near, "to_block")) > 0
    r = np.linalg.norm(near.desired_tcp[rows(near, "circle"), :2], axis=1)
    middle = r[len(r) // 4: len(r) - len(r) // 4]   # the ends are rounded into the lines
    assert middle == pytest.approx(np.full(len(middle), PARAMS.circle_radius_m), abs=2e-3)


def test_the_travel_never_comes_nearer_the_back_wall_than_its_ends_or_the_circle():
    # a polar route through base +y (towards the wall) further out than the circle is not taken
    checked = 0
    for x, y, yaw, name in random_targets(40, seed=11):
        try:
            path = plan(x, y, yaw, name)
        except m.PlanningError:
            continue
        for names in (("to_circle", "circle", "to_block"), ("to_circle_2", "circle_2", "to_slot")):
            idx = travel_rows(path, names)
            ends = path.desired_tcp[[idx.min() - 1, idx.max()], 1]   # base y (+y: the wall)
            assert path.desired_tcp[idx, 1].max() <= max(PARAMS.circle_radius_m, ends.max()) + 2e-3
        checked += 1
    assert checked >= 35


def test_circle_segments_lie_on_the_circle_and_take_the_shorter_arc(one_plan):
    for name in ("circle", "circle_2"):
        idx = rows(one_plan, name)
        xy = one_plan.desired_tcp[idx, :2]
        assert np.linalg.norm(xy, axis=1) == pytest.approx(np.full(len(idx), PARAMS.circle_radius_m))
        phi = np.unwrap(np.arctan2(xy[:, 1], xy[:, 0]))
        start_phi = np.arctan2(*one_plan.desired_tcp[idx[0] - 1, 1::-1])
        total = phi[-1] - start_phi
        assert abs(total) <= math.pi + 1e-9
        ends = [round(a / (2 * math.pi / 40)) * (2 * math.pi / 40) for a in (start_phi, phi[-1])]
        assert start_phi == pytest.approx(ends[0], abs=1e-9) and phi[-1] == pytest.approx(ends[1], abs=1e-9)
        assert np.all(np.diff(phi) * np.sign(total) > 0)  # one direction only


def test_grasp_and_release_heights_and_places(one_plan):
    cls = block_classes.block_class("X1-Y3-Z2")
    grasp = tcp_world(one_plan, rows(one_plan, "down_to_block")[-1])
    assert grasp == pytest.approx([0.2, 0.6, max(cls.rest_centre_z_m, world.TABLE_TOP_Z_M + 0.012)], abs=5e-4)
    release = tcp_world(one_plan, rows(one_plan, "down_to_slot")[-1])
    sx, sy, sz = cls.slot_position_m()
    assert release == pytest.approx([sx, sy, sz + 0.005], abs=5e-4)
    above = tcp_world(one_plan, rows(one_plan, "to_block")[-1])
    assert above[:2] == pytest.approx([0.2, 0.6], abs=5e-4)


def test_thin_blocks_are_grasped_no_lower_than_12_mm_above_the_table():
    path = plan(0.7, 0.6, 0.0, "X1-Y2-Z1")  # centre 9.5 mm above the table
    grasp = tcp_world(path, rows(path, "down_to_block")[-1])
    assert grasp[2] == pytest.approx(world.TABLE_TOP_Z_M + 0.012, abs=5e-4)


def test_gripper_steps_open_close_open_with_the_arm_still(one_plan):
    width = block_classes.block_class("X1-Y3-Z2").width_m
    fingers = one_plan.positions[:, 6:]
    for name, target in (("open", gripper.finger_position_open(width)),
                         ("close", gripper.finger_position_closed(width)),
                         ("release", gripper.finger_position_open(width))):
        idx = rows(one_plan, name)
        assert fingers[idx[-1]] == pytest.approx([target, target])
        arm = one_plan.positions[np.r_[idx[0] - 1, idx], :6]
        assert np.ptp(arm, axis=0).max() < 1e-12
        travel = abs(fingers[idx[-1], 0] - fingers[idx[0] - 1, 0])
        duration = one_plan.times[idx[-1]] - one_plan.times[idx[0] - 1]
        settle = {"open": 0.0, "close": PARAMS.grip_settle_s, "release": PARAMS.release_settle_s}[name]
        assert duration >= travel / gripper.FINGER_SPEED_M_S + settle - 1e-9
    down = rows(one_plan, "down_to_block")
    assert np.all(fingers[down] == pytest.approx(gripper.finger_position_open(width)))


def test_grasp_lays_flange_x_along_the_long_side_and_turns_the_wrist_less(one_plan):
    i = rows(one_plan, "down_to_block")[-1]
    flange = m.direct_kinematics(one_plan.positions[i, :6])
    long_side_world = np.array([math.cos(0.4), math.sin(0.4), 0.0])
    x_world = frames.WORLD_T_BASE[:3, :3] @ flange[:3, 0]
    assert abs(x_world @ long_side_world) == pytest.approx(1.0, abs=1e-4)
    assert frames.WORLD_T_BASE[:3, :3] @ flange[:3, 2] == pytest.approx([0, 0, -1], abs=1e-4)
    # the other grasp would turn wrist 3 by pi more; the chosen turn is the smaller one
    start = rows(one_plan, "to_circle")[0] - 1
    turn = one_plan.positions[i, 5] - one_plan.positions[start, 5]
    assert abs(turn) <= math.pi / 2 + 0.35


def test_a_block_turned_by_its_symmetry_gets_the_same_plan(one_plan):
    other = plan(0.2, 0.6, 0.4 + math.pi, "X1-Y3-Z2", params=SHARP)
    assert other.grasp_yaw == pytest.approx(one_plan.grasp_yaw)
    assert other.positions == pytest.approx(one_plan.positions)


def test_release_puts_the_long_side_along_world_y(one_plan):
    i = rows(one_plan, "down_to_slot")[-1]
    x_world = frames.WORLD_T_BASE[:3, :3] @ m.direct_kinematics(one_plan.positions[i, :6])[:3, 0]
    assert abs(x_world[1]) == pytest.approx(1.0, abs=1e-4)


# ---- the robot's limits over many plans (item 3) ----

def random_targets(n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        x, y = rng.uniform(0.05, 0.95), rng.uniform(0.2, 0.75)
        if math.hypot(x - 0.5, y - 0.35) > 0.1:
            out.append((x, y, rng.uniform(-math.pi, math.pi), block_classes.CLASS_NAMES[rng.integers(11)]))
    return out


@pytest.fixture(scope="module")
def chained_plans():
    q, fingers, paths = HOME, np.zeros(2), []
    for x, y, yaw, name in random_targets(15, seed=5):
        path = plan(x, y, yaw, name, q, fingers)
        paths.append(path)
        q, fingers = path.positions[-1, :6], path.positions[-1, 6:]
    return paths


def test_every_point_within_joint_limits_and_speeds(chained_plans):
    for path in chained_plans:
        q, t = path.positions, path.times
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
        assert all(MODEL.within_limits(row[:6]) for row in q)
        metrics = planning.measure(path)
        assert metrics.max_joint_speed <= PARAMS.max_joint_speed + 1e-9 <= 3.14
        assert np.all(metrics.max_joint_accel_by_joint <= ARM_ACCEL_LIMITS * (1 + 1e-6))
        assert metrics.max_finger_speed <= gripper.FINGER_SPEED_M_S + 1e-9
        assert np.abs(np.diff(q[:, :6], axis=0)).max() <= 0.05 + 1e-9
        assert np.linalg.norm(np.diff(path.desired_tcp[:, :3], axis=0), axis=1).max() <= 0.02 + 1e-9
        assert metrics.max_pos_err_m <= 0.002 and metrics.max_rot_err_rad <= math.radians(1)


def test_tool_never_below_the_table_or_the_strip(chained_plans):
    pad_half = gripper.PAD_HEIGHT_M / 2
    for path in chained_plans:
        for i in range(len(path.times)):
            p = tcp_world(path, i)
            assert p[2] - pad_half >= world.TABLE_TOP_Z_M - 1e-4
            over_strip = abs(p[0] - 0.5) <= 0.5 + 0.02 and abs(p[1] - 0.08) <= 0.075 + 0.02
            if over_strip:
                assert p[2] - pad_half >= world.STRIP_TOP_Z_M - 1e-4


def test_plans_are_as_fast_as_the_limits_allow_not_fixed_segments(chained_plans):
    durations = [p.times[-1] for p in chained_plans]
    assert max(durations) < 7.0 and np.median(durations) < 5.0
    for path in chained_plans:  # some joint at its speed limit and some at its acceleration limit
        metrics = planning.measure(path)
        assert metrics.max_joint_speed > 0.95 * PARAMS.max_joint_speed
        assert np.any(metrics.max_joint_accel_by_joint > 0.9 * ARM_ACCEL_LIMITS)


def test_the_arm_stands_still_only_where_the_fingers_move_and_at_the_ends(chained_plans):
    grip = {SEG["open"], SEG["close"], SEG["release"]}
    for path in chained_plans:
        q, t, seg = path.positions[:, :6], path.times, np.asarray(path.segment)
        speed = np.abs(np.diff(q, axis=0)).max(axis=1) / np.diff(t)
        moving = np.array([s not in grip for s in seg[1:]])
        # inside each run of arm motion no interval but the first and last is slow
        runs = np.split(np.arange(len(speed)), np.flatnonzero(np.diff(moving.astype(int))) + 1)
        for run in runs:
            if moving[run[0]] and len(run) > 4:
                assert speed[run[2:-2]].min() > 0.05


# ---- bad requests ----

def test_unknown_class_fails_with_the_known_classes():
    with pytest.raises(ValueError, match="unknown block class 'X9'.*X1-Y1-Z2"):
        planning.plan_for_world_pose(HOME, [0, 0], [0.3, 0.6, 0.889], [0, 0, 0, 1], "X9")
    with pytest.raises(ValueError, match="unknown block class"):
        m.plan_pick_and_place(HOME, np.zeros(2), np.array([0.2, -0.2, 0.85]), 0.0, "X9")


@pytest.mark.parametrize("position,quat,message", [
    ([math.nan, 0.6, 0.889], [0, 0, 0, 1], "position must be finite"),
    ([0.3, math.inf, 0.889], [0, 0, 0, 1], "position must be finite"),
    ([0.3, 0.6, 0.889], [0, 0, math.nan, 1], "orientation must be finite"),
    ([0.3, 0.6, 0.889], [0, 0, 0, 0], "zero quaternion"),
    ([0.3, 0.6, 0.889], [0, 0, 0, 2], "not a unit quaternion"),
    ([0.3, 0.6, 0.889], [math.sin(0.5), 0, 0, math.cos(0.5)], "not upright"),
])
def test_bad_poses_fail_with_a_message_saying_which(position, quat, message):
    with pytest.raises(ValueError, match=message):
        planning.plan_for_world_pose(HOME, [0, 0], position, quat, "X1-Y2-Z2")


def test_unreachable_pose_fails_with_planning_error():
    # on the table, under the base axis: the disc the arm does not reach tool-down
    with pytest.raises(m.PlanningError, match="unreachable"):
        planning.plan_for_world_pose(HOME, [0, 0], [0.5, 0.36, 0.889], [0, 0, 0, 1], "X1-Y2-Z2")


@pytest.mark.parametrize("position, field", [
    ([2.5, 0.4, 0.889], "x"), ([-0.05, 0.4, 0.889], "x"), ([0.3, 0.85, 0.889], "y"), ([1e6, 1e6, 1e6], "x"),
    ([0.3, 0.6, 1.5], "z"), ([0.3, 0.6, 1e308], "z"), ([0.3, 0.6, 0.86], "z"), ([0.3, 0.6, 0.9], "z"),
])
def test_a_block_off_the_table_or_not_resting_on_it_is_refused_before_planning(position, field):
    with pytest.raises(ValueError, match=rf"pose\.position\.{field} = .* m is out of range: allowed"):
        planning.plan_for_world_pose(HOME, [0, 0], position, [0, 0, 0, 1], "X1-Y2-Z2")


def test_start_outside_the_joint_limits_is_refused():
    q = HOME.copy()
    q[1] = 0.5
    with pytest.raises(ValueError, match="outside the joint limits"):
        planning.plan_for_world_pose(q, [0, 0], [0.3, 0.6, 0.889], [0, 0, 0, 1], "X1-Y2-Z2")


def test_world_yaw_becomes_minus_yaw_about_the_base_z():
    t = block_target_from_world([0.3, 0.6, 0.889], frames.yaw_to_quaternion(0.7), "X1-Y2-Z2")
    assert t.yaw_base == pytest.approx(-0.7)
    assert t.position_base == pytest.approx(frames.world_to_base(np.array([0.3, 0.6, 0.889])))


def test_near_the_base_axis_the_tool_leans_just_enough_and_reaches_the_block():
    """A vertical tool keeps the wrist centre d4 = 0.133 m off the axis: a block 0.11 m from the
    axis is grasped with the tool leaning asin((0.16 - 0.11) / (d6 + tool)) towards it (here
    with no limit on the pads' tilt: the next test has the default)."""
    x, y = 0.5 + 0.11 * 0.6, 0.35 + 0.11 * 0.8
    unlimited = m.PlannerParams()
    unlimited.max_pad_tilt_rad = math.pi / 2
    path = plan(x, y, 0.3, "X1-Y1-Z2", params=unlimited)
    i = rows(path, "down_to_block")[-1]
    lean = math.acos(m.direct_kinematics(path.positions[i, :6])[2, 2])
    expected = math.asin((PARAMS.near_axis_wrist_radius_m - 0.11) / (MODEL.d[5] + gripper.TOOL_LENGTH_M))
    assert lean == pytest.approx(expected, abs=1e-3)
    assert tcp_world(path, i)[:2] == pytest.approx([x, y], abs=5e-4)
    far = plan(0.2, 0.6, 0.3, "X1-Y1-Z2")  # away from the axis the tool points straight down
    j = rows(far, "down_to_block")[-1]
    assert m.direct_kinematics(far.positions[j, :6])[2, 2] == pytest.approx(1.0, abs=1e-6)


def test_near_the_base_axis_the_pads_stay_upright_at_the_grasp():
    """Leaning towards the axis tilts the line the fingers close along unless it is tangential;
    squeezed between tilted pads a block turns to them, one edge off the table. By default the
    tool leans about the closing line instead, and still reaches the block."""
    x, y = 0.5 + 0.11 * 0.6, 0.35 + 0.11 * 0.8
    path = plan(x, y, 0.3, "X1-Y1-Z2")
    i = rows(path, "close")[0]
    closing = m.direct_kinematics(path.positions[i, :6])[:3, 1]
    assert math.asin(abs(closing[2])) <= PARAMS.max_pad_tilt_rad + 1e-6
    assert math.acos(m.direct_kinematics(path.positions[i, :6])[2, 2]) > 0.1   # it leans all the same
    assert tcp_world(path, i)[:2] == pytest.approx([x, y], abs=5e-4)


def test_right_under_the_base_is_unreachable():
    with pytest.raises(m.PlanningError, match="unreachable"):
        plan(0.5 + 0.012, 0.35 + 0.016, 0.0, "X1-Y1-Z2")


def forearm_world_y(q):
    """World y of the elbow and wrist 1 (DH frames 2 and 3), the forearm's two ends."""
    t, ys = np.eye(4), []
    for i in range(3):
        t = t @ m.dh_transform(q[i], MODEL.d[i], MODEL.a[i], MODEL.alpha[i])
        if i >= 1:
            ys.append(frames.base_to_world(t[:3, 3])[1])
    return min(ys)


def test_the_forearm_keeps_clear_of_the_back_wall_near_the_base_axis():
    """In front of the base axis the folded arm's elbow swings back towards the wall: the
    planner leans the tool further there, so the forearm stays wall_clearance_m off the wall."""
    x, y = 0.5 + 0.15 * math.cos(math.radians(140)), 0.35 + 0.15 * math.sin(math.radians(140))
    path = plan(x, y, 0.3, "X1-Y2-Z2")
    worst = min(forearm_world_y(row[:6]) for row in path.positions)
    assert worst >= world.BACK_WALL_Y_M + PARAMS.wall_clearance_m - 1e-9
    assert path.grasp_tilt > 0.1  # more than the reach alone needs (0.15 m > the 0.133 offset)
    loose = m.PlannerParams()
    loose.wall_clearance_m = -1.0  # without the check the same block brings it closer
    unchecked = planning.plan_for_world_pose(HOME, [0, 0], [x, y, 0.889], frames.yaw_to_quaternion(0.3),
                                             "X1-Y2-Z2", params=loose)
    assert min(forearm_world_y(row[:6]) for row in unchecked.positions) < worst - 0.02


def test_a_leaning_grasp_is_released_leaning_alike_so_the_block_stands_upright():
    x, y = 0.5 + 0.15 * math.cos(math.radians(140)), 0.35 + 0.15 * math.sin(math.radians(140))
    path = plan(x, y, 0.3, "X1-Y2-Z2")
    g = m.direct_kinematics(path.positions[rows(path, "down_to_block")[-1], :6])[:3, :3]
    r = m.direct_kinematics(path.positions[rows(path, "down_to_slot")[-1], :6])[:3, :3]
    # block upright at both: the tool's tilt from vertical is the same at grasp and release
    assert math.acos(g[2, 2]) == pytest.approx(path.grasp_tilt, abs=1e-3)
    assert math.acos(r[2, 2]) == pytest.approx(path.grasp_tilt, abs=1e-3)
    # and the block (fixed in the tool) turns only about the vertical between them
    turn = r @ g.T
    assert turn[2, 2] == pytest.approx(1.0, abs=1e-6)


def gripper_points_world(q, finger):
    """World corners of the simulation's gripper housing and the finger pads' outer bottoms."""
    hx, hy, hz = 0.025, (2 * (gripper.FINGER_MAX_M + gripper.PAD_THICKNESS_M) + 0.01) / 2, 0.03
    f, z_pad = finger + gripper.PAD_THICKNESS_M, gripper.TOOL_LENGTH_M + gripper.PAD_HEIGHT_M / 2
    pts = [[sx * hx, sy * hy, z] for z in (0, hz) for sx in (1, -1) for sy in (1, -1)]
    pts += [[sx * gripper.PAD_WIDTH_M / 2, sy * f, z_pad] for sx in (1, -1) for sy in (1, -1)]
    t = frames.WORLD_T_BASE @ m.direct_kinematics(q)
    return np.array(pts) @ t[:3, :3].T + t[:3, 3]


def test_next_to_the_strip_the_gripper_leans_clear_of_it():
    """A block 0.2 m from the table's back edge, long side along world x: the housing (0.146 m
    across) would reach over the strip below its top; the tool leans until it does not."""
    path = plan(0.8, 0.2, 0.0, "X1-Y2-Z2")
    assert path.grasp_tilt > 0.1
    for row in path.positions:
        w = gripper_points_world(row[:6], row[6])
        inside = (w[:, 1] < 0.155 + 0.003) & (w[:, 2] < world.STRIP_TOP_Z_M + 0.003)
        assert not inside.any()
    # the same block turned across the strip needs no lean
    assert plan(0.8, 0.2, math.pi / 2, "X1-Y2-Z2").grasp_tilt == pytest.approx(0.0)


def test_a_block_the_gripper_cannot_reach_past_the_strip_is_refused_with_a_reason():
    with pytest.raises(m.PlanningError, match="gripper would hit the strip .* next to the block"):
        plan(0.3, 0.16, 0.0, "X1-Y2-Z1")


def test_a_thin_block_next_to_the_strip_is_grasped_leaning_about_flange_y_with_level_fingers():
    # 9 mm further from the strip than with the project's old 62 mm blocks: the course's
    # X1-Y2-Z1 (63 mm, 18.5 mm body) is refused at 0.2166 whatever the lean
    path = plan(0.94, 0.225, 0.62, "X1-Y2-Z1")
    i = rows(path, "down_to_block")[-1]
    flange = m.direct_kinematics(path.positions[i, :6])
    assert path.grasp_tilt > 0.1
    assert abs(flange[2, 1]) < 1e-6          # flange y (the fingers' travel) stays horizontal
    for row in path.positions:
        w = gripper_points_world(row[:6], row[6])
        assert not ((w[:, 1] < 0.155 + 0.003) & (w[:, 2] < world.STRIP_TOP_Z_M + 0.003)).any()
    grasp = tcp_world(path, i)
    top = world.TABLE_TOP_Z_M + block_classes.block_class("X1-Y2-Z1").height_m
    assert grasp[2] <= top - 0.004 + 1e-9    # the pads still close on the body


def test_a_thin_block_near_the_base_axis_is_grasped_leaning_about_the_fingers_when_leaning_out_would_lift_the_pads():
    """An X1-Y2-Z1 0.19 m from the base axis (e2e seed 15): upright, the folded arm's elbow comes
    too near the back wall; leaning the tool towards the axis (wrist 0.23 m out) dips the lower
    pad so far that the TCP must rise above the 18.5 mm body's top - 4 mm. Leaning about the
    fingers' line instead keeps the pads level and the block between them."""
    x, y, yaw = 0.359, 0.478, math.radians(-29.9)
    assert math.hypot(x - world.BASE_AXIS_XY_M[0], y - world.BASE_AXIS_XY_M[1]) == pytest.approx(0.19, abs=0.002)
    path = plan(x, y, yaw, "X1-Y2-Z1")
    i = rows(path, "down_to_block")[-1]
    flange = m.direct_kinematics(path.positions[i, :6])
    assert path.grasp_tilt > 0.1
    assert abs(flange[2, 1]) < 1e-6          # flange y (the fingers' travel) stays horizontal
    top = world.TABLE_TOP_Z_M + block_classes.block_class("X1-Y2-Z1").height_m
    assert tcp_world(path, i)[2] <= top - PARAMS.min_pad_overlap_m + 1e-9
    assert min(forearm_world_y(row[:6]) for row in path.positions) >= \
        world.BACK_WALL_Y_M + PARAMS.wall_clearance_m - 1e-9


@pytest.mark.parametrize("name", ["X1-Y4-Z1", "X1-Y2-Z1"])
@pytest.mark.parametrize("yaw", [0.5, 1.0, 1.5])
def test_a_thin_block_the_single_leans_cannot_take_is_grasped_leaning_less_than_above_it(name, yaw):
    """0.18 m from the base axis (the issue's X1-Y4-Z1 at (0.361, 0.468)): at the travel height
    the folded arm's elbow needs a lean that would lift the pads off the 18.5 mm body at the
    grasp, and the lean the pads allow brings the elbow too near the wall up there (refused
    before). Held above the block, the lean turns on the way down to what the pads allow; the
    arm, less folded at the grasp, keeps off the wall there. (With no limit on the pads' tilt:
    at some yaws the default finds a plan with upright pads before this one.)"""
    x, y = 0.361, 0.468
    cls = block_classes.block_class(name)
    unlimited = m.PlannerParams()
    unlimited.max_pad_tilt_rad = math.pi / 2
    path = plan(x, y, yaw, name, params=unlimited)
    down, i = rows(path, "down_to_block"), rows(path, "down_to_block")[-1]
    tilt = [math.acos(m.direct_kinematics(path.positions[j, :6])[2, 2]) for j in (down[0], i)]
    assert tilt[0] > tilt[1] + 0.05 and tilt[1] == pytest.approx(path.grasp_tilt, abs=1e-3)
    top = world.TABLE_TOP_Z_M + cls.height_m
    grasp_z = frames.base_to_world(path.desired_tcp[i, :3])[2]   # as planned, the limit itself
    assert grasp_z <= top - PARAMS.min_pad_overlap_m + 1e-9           # the pads on the body
    assert tcp_world(path, i)[2] == pytest.approx(grasp_z, abs=1e-4)
    assert min(forearm_world_y(row[:6]) for row in path.positions) >= \
        world.BACK_WALL_Y_M + PARAMS.wall_clearance_m - 1e-9
    # turning near the table neither the gripper nor the held block comes below the table top
    for row in path.positions:
        assert gripper_points_world(row[:6], row[6])[:, 2].min() >= world.TABLE_TOP_Z_M
    half = np.array([cls.length_m, cls.width_m, cls.height_m]) / 2
    corners = np.array([[sx, sy, sz] for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)]) * half
    block = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    block[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    block[:3, 3] = [x, y, cls.rest_centre_z_m]
    def world_t_tcp(q):
        t = frames.WORLD_T_BASE @ m.direct_kinematics(q)
        t[:3, 3] += t[:3, 2] * gripper.TOOL_LENGTH_M
        return t
    in_tool = np.linalg.inv(world_t_tcp(path.positions[rows(path, "close")[0], :6])) @ block
    for j in rows(path, "up_from_block"):
        t = world_t_tcp(path.positions[j, :6]) @ in_tool
        assert (corners @ t[:3, :3].T + t[:3, 3])[:, 2].min() >= world.TABLE_TOP_Z_M - 1e-6
    # released leaning as it was grasped: upright in its slot
    r = m.direct_kinematics(path.positions[rows(path, "down_to_slot")[-1], :6])[:3, :3]
    assert math.acos(r[2, 2]) == pytest.approx(path.grasp_tilt, abs=1e-3)


def test_a_start_the_tool_cannot_rise_from_goes_home_in_joint_space_first():
    """From this start the straight way up fails; the plan first moves the joints to HOME (the
    TCP staying above the table), then carries on as usual (with rounded corners the rise's
    corner may begin before HOME is reached, so HOME itself is checked on the sharp plan)."""
    assert list(PARAMS.home_q) == pytest.approx(list(world.HOME_Q_RAD))
    q = np.array([-0.155, -0.363, -2.611, -1.083, -1.836, 3.631])
    for params in (SHARP, None):
        path = plan(0.3, 0.6, 0.0, "X1-Y2-Z2", q=q, params=params)
        assert path.positions[0, :6] == pytest.approx(q)
        near_home = np.abs(path.positions[:, :6] - HOME).max(axis=1)
        assert near_home.min() < (1e-9 if params is SHARP else PARAMS.corner_blend_rad)
        first = int(np.argmin(near_home))
        assert all(path.segment[i] == SEG["up_to_std"] for i in range(first + 1))
        metrics = planning.measure(path)
        assert metrics.max_joint_speed <= 3.14 and metrics.tcp_world_z.min() > world.TABLE_TOP_Z_M


@pytest.mark.parametrize("name", ["X2-Y2-Z2", "X2-Y2-Z2-FILLET"])
@pytest.mark.parametrize("yaw", [0.18, 0.9, -0.6, 1.3, 2.5, -2.9])
def test_a_square_block_is_released_with_its_fingers_across_the_strip(name, yaw):
    # Opened along the strip (world x), a 62 mm block's pads would stand 6 mm from a 62 mm
    # block in the next slot; across it (world y) they have the strip's width.
    p = plan(0.32, 0.46, yaw, name)
    assert abs(math.sin(p.release_yaw)) < 1e-6


@pytest.mark.parametrize("base_position", [(100.0, 100.0, 100.0), (1e6, 1e6, 1e6), (0.0, 1e4, 0.0)])
def test_the_core_bounds_its_work_for_a_block_anywhere(base_position):
    # The C++ core alone (no world-frame checks before it): a segment longer than the planner
    # tracks is refused at once, instead of sampling it by the millimetre (1e6 m took 3 GB).
    import time
    from ur5_block_sorter.motion.request import BlockTarget
    t0 = time.perf_counter()
    with pytest.raises(m.PlanningError, match="needs more than the 5000 samples the planner tracks"):
        planning.plan_for_target(HOME, [0, 0], BlockTarget(np.array(base_position), 0.0, "X1-Y2-Z2"))
    assert time.perf_counter() - t0 < 2.0


def test_a_plan_over_its_wall_time_budget_is_refused():
    params = m.PlannerParams()
    params.max_planning_s = 0.0
    with pytest.raises(m.PlanningError, match=r"planning budget exceeded: .* \(at most 0 s\)"):
        planning.plan_for_world_pose(HOME, [0, 0], [0.3, 0.6, 0.889], [0, 0, 0, 1], "X1-Y2-Z2", params=params)
    assert m.PlannerParams().max_planning_s == pytest.approx(1.0)


def test_a_block_on_the_strip_is_picked_there_and_set_in_its_slot():
    """A client sets again a block knocked off its slot: picked on the strip (at the height of a
    block resting on the strip's top), the pads kept clear of the strip's top."""
    for name in ("X1-Y2-Z1", "X1-Y4-Z2", "X2-Y2-Z2"):
        cls = block_classes.block_class(name)
        x, y, z = cls.slot_position_m()
        path = planning.plan_for_world_pose(HOME, [0, 0], [x + 0.02, y + 0.01, z],
                                            frames.yaw_to_quaternion(math.pi / 2 + 0.1), name)
        assert path.times[-1] > 1.0
    # at the strip's height but over the table in front of it: not a resting block
    with pytest.raises(ValueError, match=r"pose\.position\.z = .* \(the centre of a X1-Y2-Z2 resting on the table\)$"):
        planning.plan_for_world_pose(HOME, [0, 0], [0.3, 0.5, 1.044], [0, 0, 0, 1], "X1-Y2-Z2")
