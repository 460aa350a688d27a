"""The differential-kinematics building blocks of the C++ core: quaternions, Nakamura damping,
the null-space joint-limit task, closed-loop tracking; and the numbers it mirrors from Python."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes, gripper, ur5_motion as m, world


def quat_about(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.r_[axis * math.sin(angle / 2), math.cos(angle / 2)]


def same_rotation(a, b, tol=1e-9):
    return abs(abs(float(np.dot(a, b))) - 1.0) < tol


# ---- quaternions ----

def test_slerp_ends_are_the_inputs_and_the_midpoint_halves_the_angle():
    q0 = quat_about([0, 0, 1], 0.3)
    q1 = quat_about([0, 0, 1], 1.5)
    assert same_rotation(m.slerp(q0, q1, 0.0), q0)
    assert same_rotation(m.slerp(q0, q1, 1.0), q1)
    assert same_rotation(m.slerp(q0, q1, 0.5), quat_about([0, 0, 1], 0.9))


def test_slerp_takes_the_shorter_arc_for_the_negated_quaternion():
    q0 = quat_about([1, 1, 0], 0.2)
    q1 = quat_about([1, 1, 0], 1.0)
    assert same_rotation(m.slerp(q0, -q1, 0.5), quat_about([1, 1, 0], 0.6))


def test_slerp_keeps_constant_angular_speed_about_a_general_axis():
    rng = np.random.default_rng(3)
    for _ in range(20):
        axis = rng.normal(size=3)
        q0 = quat_about(rng.normal(size=3), rng.uniform(0, 3))
        step = quat_about(axis, 1.2)
        q1 = np.r_[0, 0, 0, 0.0]
        # q1 = step * q0 (Hamilton product, x y z w)
        x1, y1, z1, w1 = step
        x2, y2, z2, w2 = q0
        q1 = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                       w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])
        for s in (0.25, 0.5, 0.75):
            mid = m.slerp(q0, q1, s)
            assert abs(2 * math.acos(min(1, abs(np.dot(mid, q0)))) - 1.2 * s) < 1e-9


def test_orientation_error_is_zero_at_the_goal_and_half_the_rotation_vector_near_it():
    qd = quat_about([0.3, -0.2, 0.9], 1.1)
    assert np.allclose(m.orientation_error(qd, qd), 0, atol=1e-15)
    assert np.allclose(m.orientation_error(qd, -qd), 0, atol=1e-15)  # same rotation
    # q_e = rotation by -eps about z, then qd: the error turns q_e into qd, eps about base z
    eps = 1e-3
    rz = quat_about([0, 0, 1], -eps)
    x1, y1, z1, w1 = rz
    x2, y2, z2, w2 = qd
    qe = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                   w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])
    assert m.orientation_error(qd, qe) == pytest.approx([0, 0, eps / 2], abs=1e-9)


def test_orientation_error_along_a_slerp_shrinks_to_zero():
    q0, q1 = quat_about([1, 0, 0], 0.0), quat_about([1, 0, 0], 2.0)
    norms = [np.linalg.norm(m.orientation_error(q1, m.slerp(q0, q1, s))) for s in (0, 0.5, 1)]
    assert norms[0] == pytest.approx(math.sin(1.0)) and norms[1] == pytest.approx(math.sin(0.5))
    assert norms[2] < 1e-12


def test_non_unit_quaternions_are_refused():
    with pytest.raises(ValueError, match="unit norm"):
        m.slerp(np.array([0, 0, 0, 2.0]), np.array([0, 0, 0, 1.0]), 0.5)


# ---- damping, pseudo-inverse, null space ----

def test_nakamura_damping_law():
    p = m.DampingParams()
    p.lambda0, p.w_threshold = 0.02, 0.004
    assert m.nakamura_damping(0.0, p) == pytest.approx(0.02)
    assert m.nakamura_damping(0.002, p) == pytest.approx(0.02 * 0.25)
    assert m.nakamura_damping(0.004, p) == 0.0
    assert m.nakamura_damping(0.1, p) == 0.0


def test_manipulability_is_sqrt_det_j_jt():
    q = np.array([0.3, -1.0, 1.2, -0.5, 0.7, 0.1])
    j = m.tool_jacobian(q)
    assert m.manipulability(j) == pytest.approx(math.sqrt(np.linalg.det(j @ j.T)))


def test_damped_pseudo_inverse_is_the_inverse_without_damping_and_bounded_with_it():
    q = np.array([0.3, -1.0, 1.2, -0.5, 0.7, 0.1])
    j = m.tool_jacobian(q)
    assert m.damped_pseudo_inverse(j, 0.0) == pytest.approx(np.linalg.inv(j), rel=1e-9, abs=1e-9)
    lam = 0.01
    assert m.damped_pseudo_inverse(j, lam) == pytest.approx(j.T @ np.linalg.inv(j @ j.T + lam * np.eye(6)))
    singular = m.tool_jacobian(np.array([0.3, -1.0, 0.0, -0.5, 0.7, 0.1]))  # elbow stretched
    assert np.linalg.norm(m.damped_pseudo_inverse(singular, lam), 2) <= 0.5 / math.sqrt(lam) + 1e-9


def test_joint_limit_task_is_the_report_gradient():
    q = np.array([1.0, -2.0, 0.5, 3.0, -1.0, 6.0])
    expected = -20.0 * q / (6 * (2 * math.pi) ** 2)
    assert m.joint_limit_task_velocity(q) == pytest.approx(expected)


@pytest.mark.parametrize("q", [
    [0.3, -1.0, 0.0, -0.5, 0.7, 0.1],      # elbow stretched
    [0.3, -1.0, 1.2, -0.5, 0.0, 0.1],      # wrist 2 at zero: axes 4 and 6 aligned
    [0.3, -1.0, 1.2, -0.5, 0.7, 0.1],      # regular: the projector is zero
])
def test_secondary_task_leaves_the_tool_velocity_unchanged(q):
    j = m.tool_jacobian(np.array(q))
    n = m.null_space_projector(j)
    q0_dot = m.joint_limit_task_velocity(np.array([2.0, -2.5, 2.0, 4.0, -5.0, 6.0]))
    assert np.linalg.norm(j @ n @ q0_dot) < 1e-9
    assert n @ n == pytest.approx(n, abs=1e-9)  # a projector


def test_null_space_projector_is_not_zero_at_a_singularity():
    j = m.tool_jacobian(np.array([0.3, -1.0, 1.2, -0.5, 0.0, 0.1]))
    assert np.linalg.matrix_rank(m.null_space_projector(j), tol=1e-6) == 1


def test_clik_velocity_with_damping_near_the_singularity_still_adds_only_null_space_motion():
    q = np.array([0.3, -1.0, 1.2, -0.5, 0.0, 0.1])  # singular: damping active
    pose_p, pose_q = m.tool_pose(q)
    params = m.ClikParams()
    with_task = m.clik_velocity(q, pose_p, pose_q, np.zeros(6), params)
    params.joint_limit_task.enabled = False
    without = m.clik_velocity(q, pose_p, pose_q, np.zeros(6), params)
    assert with_task["damping"] == pytest.approx(params.damping.lambda0)
    j = m.tool_jacobian(q)
    assert np.linalg.norm(j @ (with_task["q_dot"] - without["q_dot"])) < 1e-9
    assert np.linalg.norm(with_task["q_dot"] - without["q_dot"]) > 1e-3  # it does move the joints


# ---- tracking ----

def line_samples(p0, p1, quat, n):
    s = np.linspace(0, 1, n)[:, None]
    return p0 + s * (p1 - p0), np.tile(quat, (n, 1))


def test_tracking_a_line_in_the_workspace_is_sub_millimetre():
    q0 = np.array(world.HOME_Q_RAD)
    p0, quat = m.tool_pose(q0)
    pos, quats = line_samples(p0, p0 + np.array([0.2, -0.1, -0.1]), quat, 200)
    res = m.track_path(q0, pos, quats)
    assert res["max_pos_error_m"] < 1e-4 and res["max_rot_error_rad"] < 1e-3
    got_p, _ = m.tool_pose(res["q"][-1])
    assert got_p == pytest.approx(pos[-1], abs=1e-4)


def test_tracking_through_a_near_singular_configuration_stays_bounded():
    """A straight line through the pose of a nearly stretched elbow (q3 = 0.02 rad), across the
    arm: the damping keeps the joint steps bounded and the tool on the line. (The line's ends
    leave the sphere the stretched arm reaches by about 0.6 mm, so a little error is forced.)"""
    q_s = np.array([0.3, -1.0, 0.02, -0.5, 1.2, 0.1])
    p_s, quat = m.tool_pose(q_s)
    d = m.tool_jacobian(q_s)[:3, 1]
    d /= np.linalg.norm(d)                      # the way the shoulder lift moves the tool
    params = m.ClikParams()
    params.damping.w_threshold, params.damping.lambda0 = 0.01, 0.005
    back = m.track_path(q_s, *line_samples(p_s, p_s - 0.03 * d, quat, 100), params)
    q0 = back["q"][-1]
    pos, quats = line_samples(m.tool_pose(q0)[0], p_s + 0.03 * d, quat, 200)
    res = m.track_path(q0, pos, quats, params)
    assert res["min_manipulability"] < params.damping.w_threshold  # it did get near-singular
    assert np.all(np.isfinite(res["q"]))
    assert np.abs(np.diff(res["q"], axis=0)).max() < 0.05   # no joint jumps (rad per 0.3 mm)
    assert res["max_pos_error_m"] < 3e-3 and res["max_rot_error_rad"] < math.radians(1)


# ---- the numbers of SPEC.md, defined once in the C++ core (Python reads them) ----

def test_the_tool_and_gripper_numbers_are_spec_s():
    assert gripper.TOOL_LENGTH_M == m.TOOL_LENGTH_M == 0.13
    assert gripper.FINGER_MAX_M == 0.06 and gripper.FINGER_SPEED_M_S == 0.2
    assert gripper.FINGER_JOINT_NAMES == ("finger_left_joint", "finger_right_joint")
    for cls in block_classes.BLOCK_CLASSES:
        # open: the pads stand OPEN_MARGIN_M off the faces; closed: SQUEEZE_M into them
        assert gripper.finger_position_open(cls.width_m) == pytest.approx(cls.width_m / 2 + gripper.OPEN_MARGIN_M)
        assert gripper.finger_position_closed(cls.width_m) == pytest.approx(cls.width_m / 2 - gripper.SQUEEZE_M)


def test_the_block_table_and_the_world_numbers_are_spec_s():
    cpp = m.block_classes()
    assert [c["name"] for c in cpp] == list(block_classes.CLASS_NAMES)
    assert len(cpp) == 11 and block_classes.CLASS_NAMES[0] == "X1-Y1-Z2"
    for c, py in zip(cpp, block_classes.BLOCK_CLASSES):
        assert c["width_m"] == pytest.approx(py.nx * 0.032 - 0.001)
        assert c["length_m"] == pytest.approx(py.ny * 0.032 - 0.001)
        assert c["height_m"] == pytest.approx(py.nz * 0.019 - 0.0005)
        assert c["slot_position_m"] == pytest.approx(py.slot_position_m())
    assert world.TABLE_TOP_Z_M == 0.87 and world.STRIP_TOP_Z_M == 1.025
    assert world.STRIP_CENTRE_M == pytest.approx((0.5, 0.08, 0.95))
    assert world.STRIP_SIZE_M == pytest.approx((1.0, 0.15, 0.15))
    assert world.BACK_WALL_Y_M == -0.02
    assert world.HOME_Q_RAD == pytest.approx((-0.32, -0.78, -2.56, -1.63, -1.57, 3.49))
    assert block_classes.SLOT_Y_M == 0.075 and block_classes.SLOT_YAW_RAD == pytest.approx(math.pi / 2)


def test_tool_jacobian_matches_finite_differences_of_the_tcp():
    q = np.array([0.4, -1.2, 1.0, -1.4, -1.5, 0.3])
    j, h = m.tool_jacobian(q), 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        lin = (m.tool_pose(q + dq)[0] - m.tool_pose(q - dq)[0]) / (2 * h)
        assert j[:3, i] == pytest.approx(lin, abs=1e-6)


def test_gripper_housing_numbers_agree_with_the_simulated_robot_model():
    ur5_urdf = pytest.importorskip("ur5_block_sorter.sim.ur5_urdf")
    assert m.HOUSING_SIZE_XY_M == pytest.approx(ur5_urdf.HOUSING_SIZE_XY_M)
    assert m.HOUSING_HEIGHT_M == pytest.approx(ur5_urdf.HOUSING_HEIGHT_M)
