"""The processes an episode starts (scripts/start_system): each started and remembered, to stop
exactly those; the peak of their summed resident memory; the client's log followed onto the
terminal. No rospy here."""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Callable

from ur5_block_sorter import paths
from ur5_block_sorter.system.processes import ManagedProcess
from ur5_block_sorter.system.report import progress_lines


def param_text(value: object) -> str:
    """A node parameter as rosrun's `_name:=value` takes it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return str(value)


class Launcher:
    """Starts processes and remembers them, to stop exactly those; `say` tells each start/stop."""

    def __init__(self, run_dir: Path, env: dict[str, str], say: Callable[[str], None]) -> None:
        self.run_dir = run_dir
        self.env = env
        self.say = say
        self.started: list[ManagedProcess] = []
        self._unwatched: set[int] = set()   # id() of processes whose end ends nothing (a viewer)

    def node(self, script: str, params: dict[str, object], name: str) -> ManagedProcess:
        """One of the package's node scripts with private parameters (None: left out)."""
        argv = [sys.executable, str(paths.scripts_dir() / script)]
        argv += [f"_{k}:={param_text(v)}" for k, v in params.items() if v is not None]
        return self.process(argv, name)

    def process(self, argv: list[str], name: str, watched: bool = True) -> ManagedProcess:
        """Start argv as `name`, logging to run_dir/<name>.log; an unwatched one (a viewer the
        user may close) is stopped with the rest but never counted among the dead."""
        proc = ManagedProcess(argv, self.env, self.run_dir / f"{name}.log", name=name, cwd=self.run_dir)
        self.started.append(proc.start())
        if not watched:
            self._unwatched.add(id(proc))
        self.say(f"started {name} (pid {proc.pid}), log {proc.log_path}")
        return proc

    def dead(self) -> list[ManagedProcess]:
        """The watched processes that are no longer running."""
        return [p for p in self.started if not p.running() and id(p) not in self._unwatched]

    def stop_all(self) -> None:
        for proc in reversed(self.started):
            if proc.running():
                self.say(f"stopping {proc.name} (pid {proc.pid})")
            proc.stop()


class RssMonitor:
    """Peak of the summed resident memory of every process started (and their children), MB."""

    def __init__(self, launcher: Launcher) -> None:
        self._launcher = launcher
        self.peak_mb = 0.0

    def sample(self) -> None:
        import psutil
        total = 0
        for proc in self._launcher.started:
            if proc.pid is None or not proc.running():
                continue
            try:
                root = psutil.Process(proc.pid)
                for p in [root, *root.children(recursive=True)]:
                    total += p.memory_info().rss
            except psutil.Error:
                continue
        self.peak_mb = max(self.peak_mb, total / 2**20)


def follow(path: Path, offset: int) -> int:
    """Print what was appended to `path` since `offset` (the client's progress lines); the new
    offset."""
    try:
        with open(path, "r", errors="replace") as f:
            f.seek(offset)
            text = f.read()
    except FileNotFoundError:
        return offset
    for line in progress_lines(text):
        print(line, flush=True)
    return offset + len(text.encode())
