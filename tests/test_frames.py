"""The fixed frames of SPEC.md: world <-> base and camera <-> world."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import frames, ur5_motion


def test_world_T_base_is_the_spec_matrix():
    expected = np.array([[1, 0, 0, 0.5], [0, -1, 0, 0.35], [0, 0, -1, 1.75], [0, 0, 0, 1]])
    assert np.array_equal(frames.WORLD_T_BASE, expected)
    assert frames.WORLD_T_BASE @ frames.BASE_T_WORLD == pytest.approx(np.eye(4), abs=1e-15)


def test_table_top_under_the_base_axis_is_0_88_below_the_base():
    assert frames.world_to_base(np.array([0.5, 0.35, 0.87])) == pytest.approx([0, 0, 0.88])
    # the C++ functions and the Python ones agree
    p = np.array([0.2, 0.7, 1.0])
    assert ur5_motion.world_to_base(p) == pytest.approx(frames.world_to_base(p))
    assert frames.base_to_world(frames.world_to_base(p)) == pytest.approx(p)


def test_world_to_base_takes_arrays_of_points():
    pts = np.random.default_rng(0).uniform(0, 1, size=(10, 3))
    back = frames.base_to_world(frames.world_to_base(pts))
    assert back.shape == (10, 3) and back == pytest.approx(pts)
    with pytest.raises(ValueError, match="3 coordinates"):
        frames.world_to_base(np.zeros(2))


def test_camera_looks_at_the_table():
    """The optical axis (camera z) from (-0.4, 0.59, 1.4) points down towards +x."""
    axis = frames.camera_to_world(np.array([0, 0, 1.0])) - frames.WORLD_P_CAMERA
    assert axis[0] > 0.8 and axis[2] < -0.4
    centre = np.array([0.5, 0.4, 0.87])
    cam = frames.world_to_camera(centre)
    assert cam[2] > 0  # in front of the camera
    assert frames.camera_to_world(cam) == pytest.approx(centre, abs=1e-12)


def test_focal_length_of_spec_at_1280():
    assert frames.camera_focal_px(1280) == pytest.approx(527, abs=0.5)


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.2, math.pi / 2, 3.0])
def test_yaw_quaternion_round_trip(yaw):
    assert frames.quaternion_to_yaw(*frames.yaw_to_quaternion(yaw)) == pytest.approx(yaw)


@pytest.mark.parametrize("quaternion", [(0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0),
                                        (0.0, 0.0, 1.0, 0.0), (0.3, -0.5, 0.2, 0.787), (0.7, 0.1, -0.7, 0.1)])
def test_rotation_and_quaternion_are_each_others_inverse(quaternion):
    q = np.asarray(quaternion) / np.linalg.norm(quaternion)
    r = frames.rotation_from_quaternion(*q)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    back = np.asarray(frames.quaternion_from_rotation(r))
    assert abs(np.dot(back, q)) == pytest.approx(1.0)          # q and -q are the same rotation


def test_a_yaw_quaternion_turns_x_towards_y():
    r = frames.rotation_from_quaternion(*frames.yaw_to_quaternion(math.pi / 2))
    np.testing.assert_allclose(r @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)
