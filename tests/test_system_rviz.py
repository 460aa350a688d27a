"""system.rviz without a display: the check of a capture tells a blank or an error window from
one that shows the robot, the tool path and vision's markers; the shipped set-up shows every
display the docs promise, on the topics the nodes publish; the command line and the reason
RViz cannot run when it is missing."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from ur5_block_sorter import paths
from ur5_block_sorter.ros import names
from ur5_block_sorter.system import rviz
from ur5_block_sorter.vision.markers import CLASS_COLOURS_RGB


def _scene(with_robot=True, with_path=True, classes=len(CLASS_COLOURS_RGB)) -> np.ndarray:
    rng = np.random.default_rng(0)
    img = np.full((400, 600, 3), 48, np.uint8)
    img[...] = np.clip(48 + rng.normal(0, 20, img.shape), 0, 255).astype(np.uint8)   # a grey, textured view
    if with_robot:
        shade = np.linspace(0.7, 1.1, 80)[:, None, None]
        img[20:100, 20:120] = np.clip(np.array(rviz.ROBOT_BLUE_RGB) * shade, 0, 255).astype(np.uint8)
    if with_path:
        img[150:160, 20:300] = rviz.TOOL_PATH_RGB
    for k, rgb in enumerate(CLASS_COLOURS_RGB[:classes]):
        img[200 + 10 * k:204 + 10 * k, 300:320] = [int(255 * c) for c in rgb]
    return img


def test_a_view_of_robot_path_and_markers_passes():
    check = rviz.check_view(_scene())
    assert check.problems() == [], check


@pytest.mark.parametrize("scene, lacks", [
    (dict(with_robot=False), "robot"), (dict(with_path=False), "tool path"), (dict(classes=3), "markers")])
def test_a_view_without_one_of_them_says_which(scene, lacks):
    problems = rviz.check_view(_scene(**scene)).problems()
    assert len(problems) == 1 and problems[0].startswith(lacks), problems


def test_a_blank_window_fails_every_check():
    problems = rviz.check_view(np.full((400, 600, 3), 48, np.uint8)).problems()
    assert len(problems) == 4 and "a blank or an error window" in problems[-1]


def test_the_shipped_setup_shows_each_display_on_the_nodes_topics():
    config = yaml.safe_load(paths.rviz_config_path().read_text())
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "world"
    displays = {d["Class"]: d for d in manager["Displays"]}
    assert displays["rviz/RobotModel"]["Robot Description"] == names.ROBOT_DESCRIPTION
    assert displays["rviz/PointCloud2"]["Topic"] == names.in_root(names.POINT_CLOUD)
    assert displays["rviz/Image"]["Image Topic"] == names.in_root(names.VISION_DEBUG_IMAGE)
    assert displays["rviz/MarkerArray"]["Marker Topic"] == names.in_root(names.VISION_MARKERS)
    assert displays["rviz/Path"]["Topic"] == names.in_root(names.MOVEMENT_TOOL_PATH)
    assert "rviz/TF" in displays
    # rospy publishers speak TCP only: a display that asks for UDP alone would get nothing
    assert not any(d.get("Unreliable") for d in displays.values())
    shown = {c for c, d in displays.items() if d["Enabled"]}
    assert {"rviz/RobotModel", "rviz/PointCloud2", "rviz/Image", "rviz/MarkerArray", "rviz/Path"} <= shown


def test_the_command_line_and_what_is_missing(monkeypatch):
    assert rviz.rviz_command() == ["rviz", "-d", str(paths.rviz_config_path())]
    monkeypatch.setenv("PATH", "/nonexistent")
    assert rviz.missing() == f"rviz and Xvfb not installed ({rviz.INSTALL_HINT})"


def test_start_system_rviz_without_a_display_is_refused_before_anything_starts(tmp_path):
    import os
    import subprocess
    import sys
    from ur5_block_sorter.testing.ros_harness import script
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    run = subprocess.run([sys.executable, str(script("start_system")), "--rviz", "--run-dir", str(tmp_path / "run")],
                         env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert ("--rviz: DISPLAY is not set" in run.stderr) or ("--rviz: rviz is not installed" in run.stderr), run.stderr
    assert not (tmp_path / "run").exists()
