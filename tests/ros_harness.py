"""A rostest-style harness: a private roscore per test session and node processes.

`RosMaster` starts `roscore -p PORT` on a free loopback port with its own ROS_HOME;
`NodeProcess` starts one node executable as a subprocess in its own process group,
waits until a service or topic it provides is up (failing with the node's log), and
stops only what it started. Used by tests/conftest.py and by the benchmarks.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Mapping, Sequence

import rosgraph

REPO_ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _stop_group(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """SIGINT, then SIGTERM, then SIGKILL to the process group that `proc` leads."""
    if proc.poll() is not None:
        return
    for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


def _tail(path: Path, n_chars: int = 4000) -> str:
    try:
        text = path.read_text(errors="replace")
    except FileNotFoundError:
        return "(no log written)"
    return text[-n_chars:]


class RosMaster:
    """A private roscore on a free port; `env` is the environment that talks to it."""

    def __init__(self, ros_home: Path | None = None) -> None:
        self.port = free_port()
        self.uri = f"http://localhost:{self.port}"
        self.ros_home = Path(ros_home or tempfile.mkdtemp(prefix="ur5bs_ros_home_"))
        self.ros_home.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ)
        self.env.update(ROS_MASTER_URI=self.uri, ROS_HOME=str(self.ros_home),
                        ROS_HOSTNAME="localhost", ROS_IP="")
        self.env.pop("ROS_IP")
        self.log_path = self.ros_home / "roscore.log"
        self._proc: subprocess.Popen | None = None

    def start(self, timeout_s: float = 20.0) -> "RosMaster":
        log = open(self.log_path, "w")
        self._proc = subprocess.Popen(
            ["roscore", "-p", str(self.port)], env=self.env, stdout=log,
            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)
        deadline = time.monotonic() + timeout_s
        master = rosgraph.Master("/ur5bs_harness", master_uri=self.uri)
        while True:
            if self._proc.poll() is not None:
                raise RuntimeError(f"roscore exited with {self._proc.returncode}:\n{_tail(self.log_path)}")
            if time.monotonic() > deadline:
                self.stop()
                raise TimeoutError(f"roscore on port {self.port} did not come up in {timeout_s} s:\n"
                                   f"{_tail(self.log_path)}")
            try:
                # Up when the master answers and roscore's /rosout node subscribes to /rosout.
                subscribers = master.getSystemState()[1]
                if any(topic == "/rosout" for topic, _ in subscribers):
                    return self
            except OSError:
                pass
            time.sleep(0.1)

    def stop(self) -> None:
        if self._proc is not None:
            _stop_group(self._proc)
            self._proc = None

    def is_up(self) -> bool:
        try:
            rosgraph.Master("/ur5bs_harness", master_uri=self.uri).getPid()
            return True
        except OSError:
            return False


class NodeProcess:
    """One node executable started as a subprocess against a given master.

    The process leads its own process group so that `stop()` ends it and its children
    and nothing else. Its stdout and stderr go to `log_path`.
    """

    def __init__(self, argv: Sequence[str], env: Mapping[str, str], log_path: Path,
                 name: str | None = None) -> None:
        self.argv = [str(a) for a in argv]
        self.env = dict(env)
        self.log_path = Path(log_path)
        self.name = name or Path(self.argv[0]).name
        self.master_uri = self.env["ROS_MASTER_URI"]
        self._proc: subprocess.Popen | None = None

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def start(self) -> "NodeProcess":
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "w")
        self._proc = subprocess.Popen(self.argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True,
                                      cwd=str(REPO_ROOT))
        return self

    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def log(self) -> str:
        return _tail(self.log_path)

    def _wait(self, what: str, ready, timeout_s: float) -> "NodeProcess":
        deadline = time.monotonic() + timeout_s
        master = rosgraph.Master("/ur5bs_harness", master_uri=self.master_uri)
        while time.monotonic() < deadline:
            if not self.running():
                code = None if self._proc is None else self._proc.returncode
                raise RuntimeError(f"node {self.name} exited (code {code}) before {what} was up; "
                                   f"its log:\n{self.log()}")
            try:
                if ready(master):
                    return self
            except OSError:
                pass
            time.sleep(0.1)
        raise TimeoutError(f"{what} of node {self.name} not up within {timeout_s} s; "
                           f"its log:\n{self.log()}")

    def wait_for_service(self, service: str, timeout_s: float = 30.0) -> "NodeProcess":
        """Block until `service` is registered with the master and answers a probe."""
        import rosservice

        def ready(master: rosgraph.Master) -> bool:
            uri = master.lookupService(service) if _has_service(master, service) else None
            if uri is None:
                return False
            # Probe the service's TCP port, as rospy.wait_for_service does.
            return rosservice.get_service_headers(service, uri) is not None
        return self._wait(f"service {service}", ready, timeout_s)

    def wait_for_topic(self, topic: str, timeout_s: float = 30.0) -> "NodeProcess":
        """Block until some node publishes `topic`."""
        def ready(master: rosgraph.Master) -> bool:
            return any(name == topic for name, _ in master.getSystemState()[0])
        return self._wait(f"topic {topic}", ready, timeout_s)

    def stop(self, timeout_s: float = 10.0) -> int | None:
        """Stop the node (SIGINT first, as Ctrl-C); return its exit code."""
        if self._proc is None:
            return None
        _stop_group(self._proc, timeout_s)
        return self._proc.returncode


def _has_service(master: rosgraph.Master, service: str) -> bool:
    return any(name == service for name, _ in master.getSystemState()[2])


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
    import sys
    return [sys.executable, str(path), *args]
