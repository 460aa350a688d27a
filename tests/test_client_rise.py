"""The client's straight rise after a failed path (client.rise), on the C++ core's kinematics."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter import ur5_motion
from ur5_block_sorter.client.rise import RISE_PEAK_SPEED_M_S, rise_path, travel_tcp_base_z_m

MODEL = ur5_motion.Ur5Model.course()
# The arm at a slot on the strip, fingers open (a configuration of a failed release).
AT_SLOT = np.array([2.851, -1.663, -1.773, -1.276, -1.571, 0.29, 0.043, 0.045])


def tcp(row):
    position, quaternion = ur5_motion.tool_pose(row[:6], MODEL)
    return np.asarray(position), np.asarray(quaternion)


def test_the_rise_goes_straight_up_to_the_travel_height_holding_orientation_and_fingers():
    positions, times = rise_path(AT_SLOT)
    start_p, start_q = tcp(AT_SLOT)
    for row in positions:
        p, q = tcp(row)
        assert np.linalg.norm(p[:2] - start_p[:2]) < 1e-3        # straight: x, y held (m)
        assert abs(abs(np.dot(q, start_q)) - 1.0) < 1e-6         # orientation held
        np.testing.assert_allclose(row[6:], AT_SLOT[6:])          # fingers as they are
    heights = [tcp(row)[0][2] for row in positions]
    assert np.all(np.diff(heights) <= 1e-6)                       # base z points down: only up
    assert heights[-1] == pytest.approx(travel_tcp_base_z_m(), abs=1e-3)


def test_the_rise_keeps_to_its_speed():
    positions, times = rise_path(AT_SLOT)
    assert np.all(np.diff(times) > 0) and times[0] > 0
    heights = np.array([tcp(row)[0][2] for row in positions])
    speed = np.abs(np.diff(np.r_[tcp(AT_SLOT)[0][2], heights])) / np.diff(np.r_[0.0, times])
    assert speed.max() <= RISE_PEAK_SPEED_M_S * 1.05


def test_no_rise_from_the_travel_height():
    positions, _ = rise_path(AT_SLOT)
    assert rise_path(positions[-1]) is None


def test_a_bad_configuration_is_refused():
    with pytest.raises(ValueError, match="8 finite"):
        rise_path(np.r_[AT_SLOT[:6], np.nan, 0.0])
    with pytest.raises(ValueError, match="8 finite"):
        rise_path(AT_SLOT[:6])
