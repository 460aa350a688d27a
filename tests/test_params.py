"""params: a node's parameters checked before any work, each refusal naming the parameter, its
value and what is allowed."""
from __future__ import annotations

import math

import pytest

from ur5_block_sorter import params


def getter(values: dict):
    return lambda name, default: values.get(name, default)


def test_defaults_and_good_values_pass_through():
    get = getter({"~n": 7, "~t": 2, "~x": 0.25, "~s": "a/b"})
    assert params.int_in(get, "~n", 1, 0, 10) == 7
    assert params.seconds_in(get, "~t", 5.0, 60.0) == 2.0 and isinstance(params.seconds_in(get, "~t", 5.0, 60.0), float)
    assert params.number_in(get, "~x", 0.5, 0.0, 1.0) == 0.25
    assert params.text(get, "~s", "") == "a/b"
    assert params.seconds_in(getter({}), "~missing", 5.0, 60.0) == 5.0


@pytest.mark.parametrize("call, message", [
    (lambda g: params.int_in(g, "~n", 1, 0, 10), "~n = 11 is not allowed; allowed: an integer 0 .. 10"),
    (lambda g: params.seconds_in(g, "~t", 5.0, 60.0), "~t = 1000000000.0 is not allowed; allowed: 0 < seconds <= 60"),
    (lambda g: params.number_in(g, "~x", 0.5, 0.0, 1.0), "~x = 1.5 is not allowed; allowed: a number 0 .. 1"),
    (lambda g: params.text(g, "~s", ""), "~s = 3 is not allowed; allowed: a string"),
])
def test_out_of_range_values_are_refused_by_name_value_and_range(call, message):
    get = getter({"~n": 11, "~t": 1e9, "~x": 1.5, "~s": 3})
    with pytest.raises(ValueError) as err:
        call(get)
    assert str(err.value) == message


@pytest.mark.parametrize("value", [True, "5", float("nan"), math.inf, 0, -1.0, None])
def test_a_duration_never_unbounded_nor_zero(value):
    with pytest.raises(ValueError, match="~t = .* is not allowed"):
        params.seconds_in(getter({"~t": value}), "~t", 5.0, 60.0)
