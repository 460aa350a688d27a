"""The start-up every node shares: join the graph, read and check the node's parameters (and
whatever else it must have) before it offers anything, and on a bad one stop with one fatal line
that names it, and one exit status."""
from __future__ import annotations

from typing import Callable, TypeVar

import rospy

#: The exit status of a node that could not start (a bad parameter, a missing file, ...).
START_FAILED_EXIT = 1

T = TypeVar("T")


def start(node_name: str, build: Callable[[], T],
          errors: tuple[type[BaseException], ...] = (ValueError,)) -> T:
    """rospy.init_node(node_name), then build() (the node's server, which reads its parameters
    first: ros.node_params); one of `errors` is logged as "<node>: cannot start: <why>" and the
    process exits with START_FAILED_EXIT."""
    rospy.init_node(node_name)
    try:
        return build()
    except errors as exc:
        rospy.logfatal("%s: cannot start: %s", node_name, exc)
        raise SystemExit(START_FAILED_EXIT) from None
