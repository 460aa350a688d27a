"""Processes of a ROS 1 system: a roscore and node executables, each in its own process group.

Used by scripts/start_system and by the test harness. A `ManagedProcess` leads its own process
group, so stopping it (SIGINT as Ctrl-C, then SIGTERM, then SIGKILL) ends it and its children
and nothing else. Readiness is asked of the master (rosgraph), never guessed from sleeps.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Mapping, Sequence

import rosgraph

from ur5_block_sorter import paths
from ur5_block_sorter.ros.names import ROSOUT

_CALLER_ID = "/ur5bs_launcher"


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port on `host` that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        return sock.getsockname()[1]


def tail_of(path: Path, n_chars: int = 4000) -> str:
    """The last `n_chars` of a log file, or a note that it does not exist."""
    try:
        return Path(path).read_text(errors="replace")[-n_chars:]
    except FileNotFoundError:
        return "(no log written)"


def master_is_up(master_uri: str) -> bool:
    """True when a ROS master answers at `master_uri`."""
    try:
        rosgraph.Master(_CALLER_ID, master_uri=master_uri).getPid()
        return True
    except OSError:
        return False


def service_is_up(master_uri: str, service: str) -> bool:
    """True when `service` is registered with the master and its server accepts a probe."""
    import rosservice  # Debian's rosservice; imported late, it is slow to import

    master = rosgraph.Master(_CALLER_ID, master_uri=master_uri)
    try:
        if not any(name == service for name, _ in master.getSystemState()[2]):
            return False
        uri = master.lookupService(service)
        return rosservice.get_service_headers(service, uri) is not None
    except Exception:  # noqa: BLE001 - a server going down mid-probe just means "not up"
        return False


def topic_is_published(master_uri: str, topic: str) -> bool:
    """True when some node publishes `topic`."""
    try:
        publishers = rosgraph.Master(_CALLER_ID, master_uri=master_uri).getSystemState()[0]
    except OSError:
        return False
    return any(name == topic for name, _ in publishers)


class ManagedProcess:
    """One executable run in its own process group, with its output in `log_path`."""

    def __init__(self, argv: Sequence[str], env: Mapping[str, str], log_path: Path,
                 name: str | None = None, cwd: Path | None = None) -> None:
        self.argv = [str(a) for a in argv]
        self.env = dict(env)
        self.log_path = Path(log_path)
        self.name = name or Path(self.argv[0]).name
        self.cwd = cwd
        self._proc: subprocess.Popen | None = None

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    @property
    def returncode(self) -> int | None:
        return None if self._proc is None else self._proc.poll()

    def start(self) -> "ManagedProcess":
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.log_path, "w") as log:
            self._proc = subprocess.Popen(
                self.argv, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, start_new_session=True,
                cwd=None if self.cwd is None else str(self.cwd))
        return self

    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def log(self, n_chars: int = 4000) -> str:
        return tail_of(self.log_path, n_chars)

    def wait_until(self, what: str, ready: Callable[[], bool], timeout_s: float) -> "ManagedProcess":
        """Poll `ready()` until true; fail with this process's log if it dies or times out."""
        deadline = time.monotonic() + timeout_s
        while True:
            if not self.running():
                raise RuntimeError(f"{self.name} exited (code {self.returncode}) before {what} was "
                                   f"up; its log ({self.log_path}):\n{self.log()}")
            if ready():
                return self
            if time.monotonic() > deadline:
                raise TimeoutError(f"{what} of {self.name} not up within {timeout_s:.0f} s; its log "
                                   f"({self.log_path}):\n{self.log()}")
            time.sleep(0.1)

    def stop(self, timeout_s: float = 10.0) -> int | None:
        """Stop the process group: SIGINT (as Ctrl-C), then SIGTERM, then SIGKILL."""
        if self._proc is None:
            return None
        if self._proc.poll() is None:
            for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 3.0),
                                (signal.SIGKILL, 3.0)):
                try:
                    os.killpg(self._proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self._proc.wait(timeout=wait_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
        # Children that outlived the leader in its group (rosmaster under roscore, say).
        try:
            os.killpg(self._proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return self._proc.returncode


class RosCore:
    """The master (rosmaster --core) and the /rosout aggregator (scripts/rosout_node), started
    together; the roscore of ROS 1 without its C++ rosout, which listens on every interface."""

    def __init__(self, master: ManagedProcess, rosout: ManagedProcess) -> None:
        self.master = master
        self.rosout = rosout

    def stop(self, timeout_s: float = 10.0) -> int | None:
        self.rosout.stop(timeout_s)
        return self.master.stop(timeout_s)


def start_roscore(port: int, env: Mapping[str, str], log_path: Path,
                  timeout_s: float = 20.0) -> RosCore:
    """Start a master on `port` and the /rosout aggregator; wait until /rosout listens.

    Like `roscore -p PORT`, with the master's sockets (rosmaster is rospy-based) and rosout's
    bound to loopback when ROS_HOSTNAME is localhost. Logs go to `log_path` (master) and
    `log_path` with a .rosout suffix (aggregator)."""
    uri = f"http://{env.get('ROS_HOSTNAME') or 'localhost'}:{port}"
    env = dict(env, ROS_MASTER_URI=uri)
    log_path = Path(log_path)
    master = ManagedProcess(["rosmaster", "--core", "-p", str(port), "-w", "3"], env, log_path,
                            name="rosmaster").start()
    rosout_script = paths.scripts_dir() / "rosout_node"
    rosout_log = log_path.with_suffix(".rosout.log")
    try:
        master.wait_until(f"the master at {uri}", lambda: master_is_up(uri), timeout_s)
        rosgraph.Master(_CALLER_ID, master_uri=uri).setParam("/run_id", f"ur5bs-{port}-{os.getpid()}")
        rosout = ManagedProcess([sys.executable, str(rosout_script), f"_log_path:={rosout_log}"],
                                env, rosout_log.with_suffix(".out"), name="rosout").start()
    except Exception:
        master.stop()
        raise
    core = RosCore(master, rosout)

    def ready() -> bool:
        try:
            subscribers = rosgraph.Master(_CALLER_ID, master_uri=uri).getSystemState()[1]
        except OSError:
            return False
        return any(topic == ROSOUT for topic, _ in subscribers)

    try:
        rosout.wait_until(ROSOUT, ready, timeout_s)
    except Exception:
        core.stop()
        raise
    return core
