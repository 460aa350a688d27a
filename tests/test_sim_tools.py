"""scripts/save_camera_view: a PNG of a fresh scene, and of a running sim_node's image topic."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
from PIL import Image

from ur5_block_sorter.testing.ros_harness import python_node, script


def test_save_camera_view_renders_a_fresh_scene_without_ros(tmp_path):
    out = tmp_path / "view.png"
    res = subprocess.run([sys.executable, str(script("save_camera_view")), str(out), "--seed", "2",
                          "--width", "320", "--height", "180"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    img = np.asarray(Image.open(out))
    assert img.shape == (180, 320, 3) and img.std() > 10


def test_save_camera_view_refuses_an_unknown_class(tmp_path):
    res = subprocess.run([sys.executable, str(script("save_camera_view")), str(tmp_path / "x.png"),
                          "--seed", "1", "--classes", "X5-Y5-Z5"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "unknown block class" in res.stderr


def test_save_camera_view_saves_the_image_topic_of_a_running_system(ros_master, start_node, tmp_path):
    node = start_node(python_node(script("sim_node"), "_image_width:=320", "_image_height:=180"),
                      name="sim_node")
    node.wait_for_topic("/ur5/zed_node/left/image_rect_color", timeout_s=60)
    out = tmp_path / "topic.png"
    res = subprocess.run([sys.executable, str(script("save_camera_view")), str(out), "--timeout", "60"],
                         capture_output=True, text=True, timeout=120, env=ros_master.env)
    assert res.returncode == 0, res.stderr + res.stdout
    assert np.asarray(Image.open(out)).shape == (180, 320, 3)
