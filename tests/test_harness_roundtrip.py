"""The harness and the generated msg/srv classes, through a real private roscore."""
from __future__ import annotations

import yaml
import pytest
import rosgraph

from ur5_block_sorter.testing.ros_harness import REPO_ROOT, python_node, rosservice_call

ECHO_NODE = REPO_ROOT / "tests" / "nodes" / "echo_services_node.py"


@pytest.fixture
def echo_node(start_node):
    node = start_node(python_node(ECHO_NODE), name="echo_services")
    node.wait_for_service("/harness/get_blocks").wait_for_service("/harness/movement")
    return node


def test_private_master_is_on_its_own_port(ros_master):
    assert ros_master.is_up()
    assert ros_master.port != 11311
    assert rosgraph.Master("/t", master_uri=ros_master.uri).getUri().endswith(f":{ros_master.port}/")


def test_get_blocks_round_trip_from_rospy(rospy_node, echo_node):
    from ur5_block_sorter.srv import GetBlocks

    rospy_node.wait_for_service("/harness/get_blocks", timeout=10)
    res = rospy_node.ServiceProxy("/harness/get_blocks", GetBlocks)()
    assert res.n_blocks == 2 and not res.finished
    assert list(res.blocks_id) == ["X1-Y1-Z2", "X2-Y2-Z2"]
    assert res.poses[1].position.x == pytest.approx(0.7)


def test_movement_round_trip_and_failure_from_rospy(rospy_node, echo_node):
    from geometry_msgs.msg import Pose
    from ur5_block_sorter.srv import MovementHandler

    call = rospy_node.ServiceProxy("/harness/movement", MovementHandler)
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = 0.1, 0.2, 0.9
    pose.orientation.w = 1.0
    res = call(pose=pose, block_id="X1-Y2-Z1")
    assert list(res.path.joint_names) == ["x", "y", "z", "n"]
    assert list(res.path.points[0].positions) == pytest.approx([0.1, 0.2, 0.9, 8.0])
    assert res.path.points[0].time_from_start.to_sec() == pytest.approx(1.5)
    with pytest.raises(rospy_node.ServiceException, match="refused by the harness"):
        call(pose=pose, block_id="bad")


def test_rosservice_call_from_the_shell(ros_master, echo_node):
    out = rosservice_call("/harness/get_blocks", "", ros_master.env)
    assert out.returncode == 0, out.stderr
    answer = yaml.safe_load(out.stdout)
    assert answer["n_blocks"] == 2
    assert answer["blocks_id"] == ["X1-Y1-Z2", "X2-Y2-Z2"]

    req = "{pose: {position: {x: 0.4, y: 0.5, z: 0.9}, orientation: {w: 1.0}}, block_id: X1-Y1-Z2}"
    out = rosservice_call("/harness/movement", req, ros_master.env)
    assert out.returncode == 0, out.stderr
    answer = yaml.safe_load(out.stdout)
    assert answer["path"]["points"][0]["positions"] == pytest.approx([0.4, 0.5, 0.9, 8.0])


def test_rosservice_call_reports_a_service_failure(ros_master, echo_node):
    req = "{pose: {orientation: {w: 1.0}}, block_id: bad}"
    out = rosservice_call("/harness/movement", req, ros_master.env)
    assert out.returncode != 0
    assert "refused by the harness" in (out.stdout + out.stderr)


def test_stop_ends_only_the_node_it_started(ros_master, start_node):
    first = start_node(python_node(ECHO_NODE), name="echo_a").wait_for_service("/harness/get_blocks")
    first.stop()
    assert not first.running()
    assert ros_master.is_up(), "stopping a node must not stop the master"


def test_wait_failure_names_the_node_and_shows_its_log(start_node):
    node = start_node(python_node(REPO_ROOT / "tests" / "nodes" / "does_not_exist.py"), name="ghost")
    with pytest.raises(RuntimeError, match="ghost.*exited.*log"):
        node.wait_for_service("/never", timeout_s=10)
