"""A rostest-style harness: a private roscore per test session and node processes.

`RosMaster` starts `roscore -p PORT` on a free loopback port with its own ROS_HOME;
`NodeProcess` starts one node executable as a subprocess in its own process group,
waits until a service or topic it provides is up (failing with the node's log), and
stops only what it started. Built on ur5_block_sorter.system.processes, which
scripts/start_system uses too. Used by tests/conftest.py and by the benchmarks.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Mapping, Sequence

from ur5_block_sorter import paths
from ur5_block_sorter.system.processes import (ManagedProcess, RosCore, free_port, master_is_up,
                                               service_is_up, start_roscore, topic_is_published)

REPO_ROOT = paths.repo_root()


class RosMaster:
    """A private roscore on a free port; `env` is the environment that talks to it."""

    def __init__(self, ros_home: Path | None = None) -> None:
        self.port = free_port()
        self.uri = f"http://localhost:{self.port}"
        self.ros_home = Path(ros_home or tempfile.mkdtemp(prefix="ur5bs_ros_home_"))
        self.ros_home.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ)
        self.env.pop("ROS_IP", None)
        self.env.update(ROS_MASTER_URI=self.uri, ROS_HOME=str(self.ros_home),
                        ROS_HOSTNAME="localhost")
        self.log_path = self.ros_home / "roscore.log"
        self._core: RosCore | None = None

    def start(self, timeout_s: float = 20.0) -> "RosMaster":
        self._core = start_roscore(self.port, self.env, self.log_path, timeout_s)
        return self

    def stop(self) -> None:
        if self._core is not None:
            self._core.stop()
            self._core = None

    def is_up(self) -> bool:
        return master_is_up(self.uri)


class NodeProcess(ManagedProcess):
    """A node executable started against the master named by env['ROS_MASTER_URI']."""

    def __init__(self, argv: Sequence[str], env: Mapping[str, str], log_path: Path,
                 name: str | None = None) -> None:
        super().__init__(argv, env, log_path, name=f"node {name or Path(str(argv[0])).name}",
                         cwd=REPO_ROOT)
        self.master_uri = self.env["ROS_MASTER_URI"]

    def ros_name(self) -> str:
        """The node's name: its __name:= remap, else the executable's stem (sim_node ...)."""
        for arg in self.argv:
            if arg.startswith("__name:="):
                return "/" + arg.split(":=", 1)[1].lstrip("/")
        exe = self.argv[1] if len(self.argv) > 1 and self.argv[0] == sys.executable else self.argv[0]
        return "/" + Path(exe).stem

    def start(self) -> "NodeProcess":
        """Start the node after removing private parameters an earlier node of the same name
        left on the master (rospy sets them from _name:=value and never removes them: a test's
        _image_width:=320 would otherwise reach the next test's node)."""
        import rosgraph
        master = rosgraph.Master("/ur5bs_harness", master_uri=self.master_uri)
        try:
            if master.hasParam(self.ros_name()):
                master.deleteParam(self.ros_name())
        except OSError:
            pass  # no master yet: nothing can have leaked
        super().start()
        return self

    def wait_for_service(self, service: str, timeout_s: float = 30.0) -> "NodeProcess":
        """Block until `service` is registered with the master and answers a probe."""
        self.wait_until(f"service {service}", lambda: service_is_up(self.master_uri, service),
                        timeout_s)
        return self

    def wait_for_topic(self, topic: str, timeout_s: float = 30.0) -> "NodeProcess":
        """Block until some node publishes `topic`."""
        self.wait_until(f"topic {topic}", lambda: topic_is_published(self.master_uri, topic),
                        timeout_s)
        return self


class RosoutWatch:
    """The /rosout messages (rosgraph_msgs/Log) of one node, collected from when it is made
    (rospy must be initialised): what a node logged, read through ROS rather than from its
    log file (which buffers its stdout)."""

    def __init__(self, rospy, node_name: str, master_uri: str) -> None:
        from rosgraph_msgs.msg import Log
        self.node_name, self.master_uri = node_name, master_uri
        self._cond = threading.Condition()
        self.messages: list = []
        self._sub = rospy.Subscriber("/rosout", Log, self._on_log, queue_size=100)

    def _on_log(self, msg) -> None:
        if msg.name == self.node_name:
            with self._cond:
                self.messages.append(msg)
                self._cond.notify_all()

    def wait_connected(self, timeout_s: float = 10.0) -> "RosoutWatch":
        """Until the node's /rosout publisher is connected to this watch."""
        import rosgraph
        deadline = time.monotonic() + timeout_s
        while True:
            publishers, _, _ = rosgraph.Master("/ur5bs_harness", master_uri=self.master_uri).getSystemState()
            nodes = next((n for topic, n in publishers if topic == "/rosout"), [])
            # rospy's own record of each connection's publisher (TCPROSTransport.callerid_pub)
            connected = {getattr(c, "callerid_pub", None) for c in getattr(self._sub.impl, "connections", ())}
            if self.node_name in nodes and self.node_name in connected:
                return self
            if time.monotonic() > deadline:
                raise TimeoutError(f"{self.node_name}'s /rosout not connected within {timeout_s:.0f} s")
            time.sleep(0.05)

    def wait_for(self, text: str, timeout_s: float = 10.0):
        """The first message of the node whose text holds `text`, or None by the timeout."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                found = next((m for m in self.messages if text in m.msg), None)
                left = deadline - time.monotonic()
                if found is not None or left <= 0:
                    return found
                self._cond.wait(min(left, 0.1))

    def close(self) -> None:
        self._sub.unregister()


def rosservice_call(service: str, request_yaml: str, env: Mapping[str, str],
                    timeout_s: float = 30.0) -> subprocess.CompletedProcess:
    """Run `rosservice call SERVICE REQUEST` from the shell, as a user would."""
    argv = ["rosservice", "call", service]
    if request_yaml:
        argv.append(request_yaml)
    return subprocess.run(argv, env=dict(env), capture_output=True, text=True, timeout=timeout_s)


def script(name: str) -> Path:
    """Path of an executable in the repository's scripts/ folder."""
    return REPO_ROOT / "scripts" / name


def python_node(path: Path | str, *args: str) -> list[str]:
    """argv that runs a Python node file with this interpreter (the venv's)."""
    return [sys.executable, str(path), *args]
