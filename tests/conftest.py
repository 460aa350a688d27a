"""Shared fixtures: a private roscore for the session, rospy inside the test process,
and a launcher that starts node executables and stops only what it started."""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Callable, Iterator

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from ur5_block_sorter.testing.ros_harness import NodeProcess, RosMaster  # noqa: E402


@pytest.fixture
def one_torch_thread():
    """One torch thread for the test (opt in: pytestmark = pytest.mark.usefixtures(...)): on the
    shared 2-core machine OpenMP threads waiting for each other cost more than they bring, for
    the tiny tensors of these tests."""
    import torch

    saved = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(saved)


@pytest.fixture(scope="session")
def ros_master(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RosMaster]:
    """A roscore on a free port for the whole session (rospy can join only one master per
    process). The test process's environment is pointed at it."""
    master = RosMaster(ros_home=tmp_path_factory.mktemp("ros_home")).start()
    saved = {k: os.environ.get(k) for k in ("ROS_MASTER_URI", "ROS_HOME", "ROS_HOSTNAME")}
    os.environ.update(ROS_MASTER_URI=master.uri, ROS_HOME=str(master.ros_home),
                      ROS_HOSTNAME="localhost")
    yield master
    master.stop()
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


@pytest.fixture(scope="session")
def rospy_node(ros_master: RosMaster):
    """rospy initialised once in the test process, as node /pytest_client."""
    import rospy

    rospy.init_node("pytest_client", anonymous=True, disable_signals=True)
    yield rospy
    rospy.signal_shutdown("tests finished")


@pytest.fixture
def private_master(tmp_path: Path) -> Iterator[RosMaster]:
    """A roscore of the test's own, for what sets /use_sim_time or other global parameters that
    the session's nodes must not see (a launch, start_system)."""
    master = RosMaster(ros_home=tmp_path / "ros_home").start()
    yield master
    master.stop()


@pytest.fixture
def start_node(ros_master: RosMaster, tmp_path: Path) -> Iterator[Callable[..., NodeProcess]]:
    """Factory: start_node(argv, name=..., extra_env=...) -> a started NodeProcess.
    Every node it started is stopped at the end of the test, and nothing else."""
    started: list[NodeProcess] = []

    def _start(argv, name: str | None = None, extra_env: dict | None = None) -> NodeProcess:
        env = dict(ros_master.env)
        env.update(extra_env or {})
        label = name or Path(str(argv[0])).name
        node = NodeProcess(argv, env, tmp_path / f"{label}.log", name=label).start()
        started.append(node)
        return node

    yield _start
    for node in reversed(started):
        node.stop()
