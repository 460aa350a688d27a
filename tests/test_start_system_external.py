"""scripts/start_system --robot external (vision, movement and client against a robot that is
already there, here the simulation started apart, as locosim's Gazebo would be) and --record
(a rosbag of the episode), each on a private master."""
from __future__ import annotations

import json
import subprocess
import sys


from ur5_block_sorter.testing.ros_harness import python_node, script
from ur5_block_sorter.system.processes import ManagedProcess, service_is_up


def test_an_episode_on_an_external_robot_is_sorted_and_recorded(private_master, tmp_path):
    robot = ManagedProcess(python_node(script("sim_node"), "_seed:=7", "_blocks:=2"), private_master.env,
                           tmp_path / "robot.log", name="robot").start()
    try:
        robot.wait_until("the robot's services", lambda: service_is_up(private_master.uri, "/sim/reset"), 120)
        bag = tmp_path / "episode.bag"
        run = subprocess.run([sys.executable, str(script("start_system")), "--robot", "external",
                              "--record", str(bag), "--run-dir", str(tmp_path / "run")],
                             env=private_master.env, capture_output=True, text=True, timeout=400)
        assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
        assert "the client placed 2 block(s) in their slots, 0 left" in run.stdout
        assert "simulated time" in run.stdout          # /clock was published: use_sim_time followed it
        report = json.loads((tmp_path / "run" / "report.json").read_text())
        assert report["robot"] == "external" and report["client"]["finished"] is True
        assert robot.running()                          # start_system leaves what it did not start
        info = subprocess.run(["rosbag", "info", "--yaml", str(bag)], capture_output=True, text=True, timeout=60)
        assert info.returncode == 0, info.stderr
        for topic in ("/ur5/joint_states", "/ur5/pos_joint_traj_controller/command", "/clock",
                      "/movement/paths", "/vision/debug_image", "/rosout"):
            assert f"topic: {topic}" in info.stdout, f"{topic} not in the bag"
    finally:
        robot.stop()


def test_a_silent_robot_stops_the_command_naming_its_topics(private_master, tmp_path):
    run = subprocess.run([sys.executable, str(script("start_system")), "--robot", "external",
                          "--robot-timeout", "2", "--run-dir", str(tmp_path / "run")],
                         env=private_master.env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    assert "no message on /ur5/joint_states, /ur5/zed_node/left/image_rect_color, " \
           "/ur5/zed_node/point_cloud/cloud_registered within 2 s" in run.stdout
    assert "wall time" in run.stdout                     # no /clock: a real robot's time


def test_a_robot_timeout_out_of_range_is_refused_before_anything_starts(tmp_path):
    for value in ("0", "-1", "nan", "1e9"):
        run = subprocess.run([sys.executable, str(script("start_system")), "--robot", "external",
                              "--robot-timeout", value, "--run-dir", str(tmp_path / "run")],
                             capture_output=True, text=True, timeout=60)
        assert run.returncode == 2
        assert "--robot-timeout = " in run.stderr and "allowed 0 < seconds <= 600" in run.stderr
        assert not (tmp_path / "run").exists()
