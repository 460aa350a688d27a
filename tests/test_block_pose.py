"""block_pose: the face a block rests on, from its attitude alone."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_pose, frames


def _quaternion(r: np.ndarray) -> tuple[float, float, float, float]:
    return frames.quaternion_from_rotation(r)


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.9, math.pi])
@pytest.mark.parametrize("turn, face", [
    (np.eye(3), "bottom"),
    (_rx(math.pi), "top"), (_ry(math.pi), "top"),
    (_rx(math.pi / 2), "side"), (_rx(-math.pi / 2), "side"),     # on a long side
    (_ry(math.pi / 2), "side"), (_ry(-math.pi / 2), "side"),     # on an end
])
def test_each_resting_face_is_named_whatever_the_yaw(turn, face, yaw):
    assert block_pose.face_down(_quaternion(_rz(yaw) @ turn)) == face


def test_a_leaning_block_is_named_by_the_face_nearest_down():
    assert block_pose.face_down(_quaternion(_rx(math.radians(40)))) == "bottom"
    assert block_pose.face_down(_quaternion(_rx(math.radians(50)))) == "side"
    assert block_pose.face_down(_quaternion(_ry(math.radians(140)))) == "top"
    assert block_pose.face_down(_quaternion(_ry(math.radians(130)))) == "side"
    # a turn about world z never changes the face
    assert block_pose.face_down(_quaternion(_rz(1.0) @ _rx(math.radians(140)))) == "top"


def test_the_quaternion_need_not_be_of_unit_length_and_its_sign_does_not_matter():
    q = np.array(_quaternion(_rx(math.pi / 2) @ _rz(0.3)))
    assert block_pose.face_down(3.0 * q) == block_pose.face_down(-q) == "side"
    assert block_pose.face_down((0, 0, 0, 1)) == "bottom" and block_pose.face_down((1, 0, 0, 0)) == "top"


@pytest.mark.parametrize("q", [(0, 0, 0, 0), (float("nan"), 0, 0, 1), (0, 0, float("inf"), 1)])
def test_a_quaternion_that_is_no_rotation_is_refused(q):
    with pytest.raises(ValueError, match="not a finite, non-zero rotation"):
        block_pose.face_down(q)


def test_poses_are_checked_by_name():
    assert block_pose.check_poses("upright") == "upright" and block_pose.check_poses("any") == "any"
    with pytest.raises(ValueError, match=r"^poses = 'lying' is not allowed; allowed: upright \| any$"):
        block_pose.check_poses("lying")
    with pytest.raises(ValueError, match=r"\(1000 characters\)"):
        block_pose.check_poses("x" * 1000)
