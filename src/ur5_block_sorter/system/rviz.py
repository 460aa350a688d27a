"""RViz beside a running system: its command line with the shipped set-up (rviz/sorter.rviz), a
virtual X display to run it headless (Debian's Xvfb), a capture of that display, and a check
that a capture shows the robot and vision's markers. No rospy here; RViz itself is optional
(`scripts/setup --rviz` installs Debian's rviz and xvfb) and nothing else needs it.

    python -m ur5_block_sorter.system.rviz OUT.png [--wait S]

captures RViz with the shipped set-up on the system running at ROS_MASTER_URI, headless."""
from __future__ import annotations

import argparse
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ur5_block_sorter import paths
from ur5_block_sorter.vision.markers import CLASS_COLOURS_RGB

#: The robot model's links (models/ur5: the arm's light blue) and the tool path's yellow as
#: rviz/sorter.rviz draws it, 0-255.
ROBOT_BLUE_RGB: tuple[int, int, int] = (140, 178, 217)
TOOL_PATH_RGB: tuple[int, int, int] = (255, 255, 0)
#: What installs RViz when it is missing.
INSTALL_HINT = "scripts/setup --rviz installs Debian's rviz and xvfb"


def missing() -> str:
    """Why RViz cannot run headless here ("" when it can): the programs not on PATH."""
    absent = [p for p in ("rviz", "Xvfb") if shutil.which(p) is None]
    return f"{' and '.join(absent)} not installed ({INSTALL_HINT})" if absent else ""


def rviz_command(config: Path | None = None) -> list[str]:
    """RViz's command line with the shipped set-up (or `config`)."""
    return ["rviz", "-d", str(config or paths.rviz_config_path())]


class VirtualDisplay:
    """An X display of its own (Xvfb), width x height x 24 bits; `name` (":N") once started.
    Xvfb picks a free display number itself (-displayfd) and writes it to a pipe."""

    def __init__(self, width: int = 1280, height: int = 800) -> None:
        self.size = (width, height)
        self.name = ""
        self._proc: subprocess.Popen | None = None

    def start(self, timeout_s: float = 20.0) -> "VirtualDisplay":
        read_fd, write_fd = os.pipe()
        self._proc = subprocess.Popen(
            ["Xvfb", "-displayfd", str(write_fd), "-screen", "0", f"{self.size[0]}x{self.size[1]}x24", "-nolisten", "tcp"],
            pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(write_fd)
        number = _read_line(read_fd, timeout_s)
        if not number.isdigit():
            self.stop()
            raise RuntimeError(f"Xvfb gave no display number within {timeout_s:.0f} s")
        self.name = f":{number}"
        return self

    def stop(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
        self._proc = None

    def __enter__(self) -> "VirtualDisplay":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def _read_line(fd: int, timeout_s: float) -> str:
    """What a child writes to fd up to its first newline, within timeout_s (then what came)."""
    out = b""
    deadline = time.monotonic() + timeout_s
    try:
        while b"\n" not in out and (left := deadline - time.monotonic()) > 0:
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                break
            chunk = os.read(fd, 64)
            if not chunk:
                break
            out += chunk
    finally:
        os.close(fd)
    return out.decode(errors="replace").strip()


def capture(display: str) -> np.ndarray:
    """The X display's whole screen (H x W x 3 uint8 RGB)."""
    from PIL import ImageGrab
    return np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB"))


def near_colour(image_rgb: np.ndarray, rgb: tuple[int, int, int], tol: int) -> int:
    """Pixels of the image within `tol` of `rgb` in every channel."""
    return int(np.all(np.abs(image_rgb.astype(np.int16) - np.array(rgb, np.int16)) <= tol, axis=-1).sum())


@dataclass(frozen=True)
class ViewCheck:
    """What a capture shows: pixels of the robot's shaded blue, of the tool path's yellow, and
    how many classes' marker colours appear (at least min_class_pixels each); distinct colours
    (a blank or an error window has a few dozen)."""

    robot_pixels: int
    tool_path_pixels: int
    class_colours_seen: int
    distinct_colours: int

    def problems(self, min_robot: int = 2000, min_tool_path: int = 200, min_classes: int = 6,
                 min_distinct: int = 1000) -> list[str]:
        """What the capture lacks, in words ([] when it shows the robot, the path and markers)."""
        out = []
        if self.robot_pixels < min_robot:
            out.append(f"robot: {self.robot_pixels} px of its blue (< {min_robot})")
        if self.tool_path_pixels < min_tool_path:
            out.append(f"tool path: {self.tool_path_pixels} px of its yellow (< {min_tool_path})")
        if self.class_colours_seen < min_classes:
            out.append(f"markers: {self.class_colours_seen} class colours seen (< {min_classes})")
        if self.distinct_colours < min_distinct:
            out.append(f"{self.distinct_colours} distinct colours (< {min_distinct}): a blank or an error window")
        return out


def check_view(image_rgb: np.ndarray, min_class_pixels: int = 15) -> ViewCheck:
    """The ViewCheck of a capture of rviz/sorter.rviz. The robot's links are lit, so their blue
    is matched loosely (its hue: blue well above red, green between); the markers are drawn
    unlit, so their class colours are matched closely."""
    img = image_rgb.astype(np.int16)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    robot = int(((b - r > 45) & (g - r > 15) & (b - g > 15) & (b > 110)).sum())
    classes = sum(near_colour(image_rgb, tuple(int(255 * c) for c in rgb), 12) >= min_class_pixels
                  for rgb in CLASS_COLOURS_RGB)
    flat = image_rgb.reshape(-1, 3)
    distinct = len(np.unique(flat[:: max(1, len(flat) // 200_000)], axis=0))
    return ViewCheck(robot, near_colour(image_rgb, TOOL_PATH_RGB, 12), int(classes), distinct)


def capture_rviz(out_png: Path, wait_s: float, env: dict[str, str] | None = None,
                 config: Path | None = None) -> np.ndarray:
    """Run RViz headless with the shipped set-up on the master of `env` (os.environ by default),
    wait `wait_s`, capture its window to out_png and return the capture. RuntimeError when RViz
    is missing or stops before the capture (with the end of its log)."""
    reason = missing()
    if reason:
        raise RuntimeError(reason)
    env = dict(os.environ if env is None else env)
    with VirtualDisplay() as display, tempfile.TemporaryFile("w+") as log:
        env["DISPLAY"] = display.name
        proc = subprocess.Popen(rviz_command(config), env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + wait_s
            while time.monotonic() < deadline:
                if proc.poll() is not None:
                    log.seek(0)
                    raise RuntimeError(f"rviz stopped (status {proc.returncode}): {log.read()[-1500:]}")
                time.sleep(0.5)
            image = capture(display.name)
        finally:
            proc.terminate()
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
    from PIL import Image
    Image.fromarray(image).save(out_png)
    return image


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path, help="the PNG to write")
    p.add_argument("--wait", type=float, default=20.0, help="seconds RViz runs before the capture (default 20)")
    args = p.parse_args(argv)
    try:
        image = capture_rviz(args.out, args.wait)
    except RuntimeError as exc:
        print(f"capture failed: {exc}", file=sys.stderr)
        return 1
    problems = check_view(image).problems()
    print(f"wrote {args.out}" + (f"; it lacks: {'; '.join(problems)}" if problems else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
