"""ur5_motion.direct_kinematics and geometric_jacobian against independent references:
poses derived by hand, a plain numpy standard-DH chain, and finite differences."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import ur5_motion

MODELS = {"course": ur5_motion.Ur5Model.course(), "cb3": ur5_motion.Ur5Model.cb3()}
DH = {  # (a, d, alpha) written out again from SPEC.md, not read from the module
    "course": ((0, -0.425, -0.3922, 0, 0, 0), (0.1625, 0, 0, 0.1333, 0.0997, 0.0996)),
    "cb3": ((0, -0.425, -0.39225, 0, 0, 0), (0.089159, 0, 0, 0.10915, 0.09465, 0.0823)),
}
ALPHA = (math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0)


def numpy_dh_chain(name: str, q: np.ndarray) -> np.ndarray:
    a, d = DH[name]
    t = np.eye(4)
    for i in range(6):
        ct, st, ca, sa = math.cos(q[i]), math.sin(q[i]), math.cos(ALPHA[i]), math.sin(ALPHA[i])
        t = t @ np.array([[ct, -st * ca, st * sa, a[i] * ct],
                          [st, ct * ca, -ct * sa, a[i] * st],
                          [0, sa, ca, d[i]],
                          [0, 0, 0, 1]])
    return t


def random_configurations(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-math.pi, math.pi, size=(n, 6))


@pytest.mark.parametrize("name", MODELS)
def test_zero_configuration_by_hand(name):
    """At q = 0 the arm lies stretched along base x; derived by hand from the DH table:
    x = a2 + a3, y = -(d4 + d6), z = d1 - d5; the flange z axis points along -y."""
    (a, d), model = DH[name], MODELS[name]
    t = ur5_motion.direct_kinematics(np.zeros(6), model)
    assert t[:3, 3] == pytest.approx([a[1] + a[2], -(d[3] + d[5]), d[0] - d[4]], abs=1e-12)
    assert t[:3, :3] == pytest.approx(np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]), abs=1e-12)


def test_pan_quarter_turn_by_hand():
    """Turning only the shoulder pan by pi/2 rotates the q = 0 flange position about base z."""
    model = MODELS["course"]
    p0 = ur5_motion.direct_kinematics(np.zeros(6), model)[:3, 3]
    p1 = ur5_motion.direct_kinematics(np.array([math.pi / 2, 0, 0, 0, 0, 0]), model)[:3, 3]
    assert p1 == pytest.approx([-p0[1], p0[0], p0[2]], abs=1e-12)


def test_arm_pointing_up_by_hand():
    """q = (0, -pi/2, 0, -pi/2, 0, 0): upper arm and forearm straight up along base z."""
    model = MODELS["course"]
    a, d = DH["course"]
    q = np.array([0, -math.pi / 2, 0, -math.pi / 2, 0, 0])
    p = ur5_motion.direct_kinematics(q, model)[:3, 3]
    # Links 2 and 3 point along +z (a2, a3 < 0 turned by -pi/2 about y of frame 1), wrist 1
    # turned by -pi/2 brings frame 4 back level: frame 4 origin at z = d1 - a2 - a3, y = -d4;
    # d5 then runs along +z, d6 along -y.
    assert p == pytest.approx([0.0, -(d[3] + d[5]), d[0] - a[1] - a[2] + d[4]], abs=1e-12)


@pytest.mark.parametrize("name", MODELS)
def test_direct_kinematics_matches_numpy_dh(name):
    for q in random_configurations(200, seed=7):
        got = ur5_motion.direct_kinematics(q, MODELS[name])
        assert np.max(np.abs(got - numpy_dh_chain(name, q))) < 1e-9


@pytest.mark.parametrize("name", MODELS)
def test_jacobian_matches_finite_differences(name):
    """Linear rows: d p / d q_i; angular rows: the axis of R(q + h e_i) R(q)^T / h."""
    model, h = MODELS[name], 1e-6
    for q in random_configurations(50, seed=11):
        jac = ur5_motion.geometric_jacobian(q, model)
        assert jac.shape == (6, 6)
        t0 = ur5_motion.direct_kinematics(q, model)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            tp = ur5_motion.direct_kinematics(q + dq, model)
            tm = ur5_motion.direct_kinematics(q - dq, model)
            lin = (tp[:3, 3] - tm[:3, 3]) / (2 * h)
            skew = (tp[:3, :3] - tm[:3, :3]) / (2 * h) @ t0[:3, :3].T
            ang = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
            assert np.max(np.abs(jac[:3, i] - lin)) < 1e-6
            assert np.max(np.abs(jac[3:, i] - ang)) < 1e-6


def test_the_two_parameter_sets_differ_and_are_selectable_by_name():
    q = np.array([0.3, -1.0, 1.2, -0.5, 0.7, 0.1])
    course = ur5_motion.direct_kinematics(q, ur5_motion.Ur5Model.by_name("course"))
    cb3 = ur5_motion.direct_kinematics(q, ur5_motion.Ur5Model.by_name("cb3"))
    assert np.allclose(course, ur5_motion.direct_kinematics(q))  # course is the default
    assert not np.allclose(course, cb3)
    with pytest.raises(ValueError, match="unknown UR5 parameter set"):
        ur5_motion.Ur5Model.by_name("ur10")


def test_joint_limits_of_spec():
    model = MODELS["course"]
    assert list(model.q_min) == [-6.14, -3.14, -3.14, -6.28, -6.28, -6.28]
    assert list(model.q_max) == [6.14, 0.0, 3.14, 6.28, 6.28, 6.28]
    assert model.max_joint_speed == 3.14
    assert model.within_limits(np.array([-0.32, -0.78, -2.56, -1.63, -1.57, 3.49]))
    assert not model.within_limits(np.array([0, 0.1, 0, 0, 0, 0]))


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros(7), np.array([0, 0, np.nan, 0, 0, 0])])
def test_bad_joint_vectors_are_refused(bad):
    with pytest.raises(ValueError, match="joint positions"):
        ur5_motion.direct_kinematics(bad)
    with pytest.raises(ValueError, match="joint positions"):
        ur5_motion.geometric_jacobian(bad)
