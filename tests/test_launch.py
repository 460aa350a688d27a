"""launch/sorter.launch with roslaunch, on a private master: the nodes come up with the
simulation's clock, answer `rosservice call` as a user makes it, and all go when it stops."""
from __future__ import annotations

import subprocess

import pytest
import rosgraph
import yaml

from ur5_block_sorter.testing.ros_harness import rosservice_call
from ur5_block_sorter.system.processes import ManagedProcess, service_is_up

SERVICES = ("/sim/reset", "/movement_handler", "/movement_handler_to", "/vision")


def test_roslaunch_brings_up_the_system_and_takes_it_down(private_master, tmp_path):
    argv = ["roslaunch", "--wait", "ur5_block_sorter", "sorter.launch", "client:=false", "seed:=5", "blocks:=3"]
    launch = ManagedProcess(argv, private_master.env, tmp_path / "roslaunch.log", name="roslaunch").start()
    try:
        for service in SERVICES:
            launch.wait_until(f"service {service}", lambda s=service: service_is_up(private_master.uri, s), 180)
        master = rosgraph.Master("/test_launch", master_uri=private_master.uri)
        assert master.getParam("/use_sim_time") is True
        assert master.getParam("/sim_node/seed") == 5 and master.getParam("/sim_node/blocks") == 3
        out = rosservice_call("/vision", "", private_master.env, timeout_s=120)
        assert out.returncode == 0, out.stderr
        answer = yaml.safe_load(out.stdout)
        assert answer["finished"] is False
        assert len(answer["objects"]) == 3                  # all three blocks seen on the table
        assert 1 <= len(answer["blocks_id"]) <= 3
    finally:
        launch.stop()
    nodes = set()
    try:
        state = rosgraph.Master("/test_launch", master_uri=private_master.uri).getSystemState()
        nodes = {n for group in state for _, members in group for n in members}
    except OSError:
        pass
    assert not nodes & {"/sim_node", "/vision_node", "/movement_node"}, nodes


def test_rviz_starts_only_when_asked_and_with_the_shipped_setup(ros_master):
    """roslaunch --nodes / --args read the launch without starting anything."""
    from ur5_block_sorter import paths
    env = ros_master.env
    plain = subprocess.run(["roslaunch", "--nodes", "ur5_block_sorter", "sorter.launch"], env=env,
                           capture_output=True, text=True, timeout=60)
    assert plain.returncode == 0, plain.stderr
    assert "/rviz" not in plain.stdout.split()
    from ur5_block_sorter.system import rviz
    if rviz.missing():          # roslaunch resolves the rviz package to print its command line
        pytest.skip(rviz.missing())
    args = subprocess.run(["roslaunch", "--args", "/rviz", "ur5_block_sorter", "sorter.launch", "rviz:=true"],
                          env=env, capture_output=True, text=True, timeout=60)
    assert args.returncode == 0, args.stderr
    assert f"-d {paths.rviz_config_path()}" in args.stdout


def test_design_goes_to_the_simulation_and_the_client(ros_master):
    """roslaunch --dump-params reads the launch without starting anything."""
    import yaml
    dump = subprocess.run(["roslaunch", "--dump-params", "ur5_block_sorter", "sorter.launch", "design:=castle",
                           "distractors:=3"], env=ros_master.env, capture_output=True, text=True, timeout=60)
    assert dump.returncode == 0, dump.stderr
    params = yaml.safe_load(dump.stdout)
    assert params["/sim_node/design"] == "castle" and params["/sim_node/distractors"] == 3
    assert params["/client/design"] == "castle"
    plain = yaml.safe_load(subprocess.run(["roslaunch", "--dump-params", "ur5_block_sorter", "sorter.launch"],
                                          env=ros_master.env, capture_output=True, text=True, timeout=60).stdout)
    assert plain["/client/design"] == ""       # sorting, as before
