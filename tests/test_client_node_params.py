"""The client node's private parameters, read from a dict as rospy.get_param would give them."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter import world
from ur5_block_sorter.client.node_params import MAX_LOOKS, read_params


def params(**given):
    return read_params(lambda name, default: given.get(name.lstrip("~"), default))


def test_the_defaults():
    p = params()
    np.testing.assert_allclose(p.park_q, np.r_[world.HOME_Q_RAD, 0.0, 0.0])
    assert p.arrival_timeout_s == 5.0 and p.result_path == ""
    c = p.config
    assert (c.max_rounds_without_progress, c.max_rounds, c.vision_attempts, c.vision_ahead, c.max_looks) == \
        (3, 60, 5, True, 2)


def test_given_values_are_taken():
    p = params(park_q=[0.1, -1.0, 1.0, -1.5, -1.57, 0.0], max_looks=0, vision_ahead=False,
               arrival_timeout_s=2, result_path="/tmp/r.json", vision_attempts=60)
    assert p.park_q[0] == 0.1 and p.config.max_looks == 0 and p.config.vision_ahead is False
    assert p.arrival_timeout_s == 2.0 and p.result_path == "/tmp/r.json" and p.config.vision_attempts == 60


@pytest.mark.parametrize("given, says", [
    ({"park_q": [0.0] * 5}, "~park_q must be 6 finite joint positions"),
    ({"park_q": [0.0, 0.0, float("nan"), 0.0, 0.0, 0.0]}, "~park_q must be 6 finite"),
    ({"park_q": "home"}, "~park_q must be 6 finite"),
    ({"vision_ahead": "yes"}, "~vision_ahead = 'yes' is not allowed; allowed: true or false"),
    ({"max_looks": MAX_LOOKS + 1}, f"~max_looks = {MAX_LOOKS + 1} is not allowed; allowed: an integer 0 .. {MAX_LOOKS}"),
    ({"max_looks": True}, "~max_looks = True is not allowed"),
    ({"max_rounds": 0}, "~max_rounds = 0 is not allowed"),
    ({"arrival_timeout_s": float("inf")}, "~arrival_timeout_s = inf is not allowed"),
    ({"arrival_timeout_s": -1.0}, "~arrival_timeout_s = -1.0 is not allowed"),
    ({"result_path": 3}, "~result_path = 3 is not allowed"),
])
def test_a_bad_value_is_refused_naming_it(given, says):
    with pytest.raises(ValueError, match=None) as err:
        params(**given)
    assert says in str(err.value)
