"""Names are remappable, as ROS users expect (ur5_block_sorter.ros.names): on a private roscore,
scripts/movement_node under `__ns:=arm2` with `ur5/joint_states:=/other/joint_states` serves
/arm2/movement_handler (and nothing at /movement_handler), listens on /other/joint_states and
plans from what comes there; and launch/sorter.launch goes whole into a namespace."""
from __future__ import annotations

import subprocess

import pytest
import rosgraph
import yaml

from ur5_block_sorter.testing.ros_harness import REPO_ROOT, NodeProcess, python_node, rosservice_call, script

from ur5_block_sorter import world
from ur5_block_sorter.ros import names

PUBLISHER = REPO_ROOT / "tests" / "nodes" / "joint_state_publisher_node.py"
FINGERS = ("0.012", "0.012")


@pytest.fixture
def remapped_movement(private_master, tmp_path):
    """The movement node in /arm2, its joint states remapped to /other/joint_states, and a
    joint-state publisher remapped there too (HOME, fingers at 12 mm)."""
    pub = NodeProcess(python_node(PUBLISHER, *map(str, world.HOME_Q_RAD), *FINGERS,
                                  f"{names.JOINT_STATES}:=/other/joint_states"),
                      private_master.env, tmp_path / "joint_states.log", name="joint_states").start()
    node = NodeProcess(python_node(script("movement_node"), "__ns:=arm2",
                                   f"{names.JOINT_STATES}:=/other/joint_states"),
                       private_master.env, tmp_path / "movement_node.log", name="movement_arm2").start()
    try:
        pub.wait_for_topic("/other/joint_states")
        node.wait_for_service("/arm2/movement_handler")
        yield node
    finally:
        node.stop()
        pub.stop()


def test_movement_node_under_a_namespace_and_a_remap(private_master, remapped_movement):
    publishers, subscribers, services = rosgraph.Master("/test_names", master_uri=private_master.uri).getSystemState()
    served = {name: nodes for name, nodes in services}
    for service in (names.MOVEMENT_HANDLER, names.MOVEMENT_HANDLER_FROM, names.MOVEMENT_HANDLER_TO):
        assert served.get(f"/arm2/{service}") == ["/arm2/movement_node"]
        assert names.in_root(service) not in served                 # not where a default run has it
    listened = {topic: nodes for topic, nodes in subscribers}
    assert "/arm2/movement_node" in listened.get("/other/joint_states", [])
    assert not any("/arm2/movement_node" in nodes for topic, nodes in subscribers
                   if topic.endswith(names.JOINT_STATES))        # neither /ur5/... nor /arm2/ur5/...
    published = {topic: nodes for topic, nodes in publishers}
    assert published.get(f"/arm2/{names.MOVEMENT_PATHS}") == ["/arm2/movement_node"]

    # and it plans from the joint states of the remapped topic (the fingers' 12 mm)
    req = "{pose: {position: {x: 0.3, y: 0.6, z: 0.889}, orientation: {w: 1.0}}, block_id: X1-Y2-Z2}"
    out = rosservice_call("/arm2/movement_handler", req, private_master.env)
    assert out.returncode == 0, out.stdout + out.stderr
    first = yaml.safe_load(out.stdout)["path"]["points"][0]["positions"]
    assert first == pytest.approx(list(world.HOME_Q_RAD) + [0.012, 0.012])
    assert rosservice_call("/movement_handler", req, private_master.env).returncode != 0


def _roslaunch(*argv: str, env=None) -> str:
    out = subprocess.run(["roslaunch", *argv], capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def test_the_launch_goes_whole_into_a_namespace():
    """`roslaunch ... __ns:=arm2`: every node in /arm2 (their names, hence every relative topic
    and service name they resolve), the nodes' parameters with them; /use_sim_time stays global,
    where rospy reads it. No master needed: roslaunch's --nodes and --dump-params."""
    nodes = _roslaunch("--nodes", "ur5_block_sorter", "sorter.launch", "__ns:=arm2").split()
    assert sorted(nodes) == ["/arm2/client", "/arm2/movement_node", "/arm2/sim_node", "/arm2/vision_node"]
    params = yaml.safe_load(_roslaunch("--dump-params", "ur5_block_sorter", "sorter.launch", "__ns:=arm2"))
    assert params["/use_sim_time"] is True
    assert params["/arm2/sim_node/seed"] == 0
    assert not any(k.startswith("/sim_node") for k in params)
