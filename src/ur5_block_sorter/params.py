"""A node's private parameters read and checked before any work (no ROS here: `get` is any
get_param(name, default) function, rospy's in a node, a dict's in a test). Each refusal is a
ValueError naming the parameter, its value and what is allowed."""
from __future__ import annotations

import math
from typing import Any, Callable

Get = Callable[[str, Any], Any]


def int_in(get: Get, name: str, default: int, lo: int, hi: int) -> int:
    """An integer parameter in lo .. hi."""
    value = get(name, default)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{name} = {value!r:.40} is not allowed; allowed: an integer {lo} .. {hi}")
    return value


def seconds_in(get: Get, name: str, default: float, hi: float) -> float:
    """A duration parameter (s), 0 < value <= hi: no value waits forever."""
    value = get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not 0 < value <= hi:
        raise ValueError(f"{name} = {value!r:.40} is not allowed; allowed: 0 < seconds <= {hi:g}")
    return float(value)


def number_in(get: Get, name: str, default: float, lo: float, hi: float) -> float:
    """A finite number parameter in [lo, hi]."""
    value = get(name, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        raise ValueError(f"{name} = {value!r:.40} is not allowed; allowed: a number {lo:g} .. {hi:g}")
    return float(value)


def text(get: Get, name: str, default: str) -> str:
    """A string parameter (a path, a topic name, a method)."""
    value = get(name, default)
    if not isinstance(value, str):
        raise ValueError(f"{name} = {value!r:.40} is not allowed; allowed: a string")
    return value
