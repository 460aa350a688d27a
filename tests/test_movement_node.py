"""scripts/movement_node under a private roscore: /movement_handler from rospy and from
`rosservice call`, with every bad request failing with a message while the node keeps serving."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from ur5_block_sorter.testing.ros_harness import REPO_ROOT, NodeProcess, python_node, rosservice_call, script

from ur5_block_sorter import block_classes, frames, ur5_motion, world
from ur5_block_sorter.motion.joint_state import JOINT_NAMES

PUBLISHER = REPO_ROOT / "tests" / "nodes" / "joint_state_publisher_node.py"


@pytest.fixture(scope="module")
def movement(ros_master, tmp_path_factory):
    """The movement node and a joint-state publisher at HOME with the fingers half open, shared
    by the tests of this module (each start costs seconds on 2 cores); stopped at its end."""
    logs = tmp_path_factory.mktemp("movement_logs")
    pub = NodeProcess(python_node(PUBLISHER, *map(str, world.HOME_Q_RAD), "0.01", "0.01"),
                      ros_master.env, logs / "joint_states.log", name="joint_states").start()
    node = NodeProcess(python_node(script("movement_node")), ros_master.env,
                       logs / "movement_node.log", name="movement_node").start()
    try:
        pub.wait_for_topic("/ur5/joint_states")
        node.wait_for_service("/movement_handler")
        node.wait_for_service("/movement_handler_from")
        yield node
    finally:
        node.stop()
        pub.stop()


def request(rospy_node, x, y, z, quat, block_id, service="/movement_handler"):
    from geometry_msgs.msg import Pose
    from ur5_block_sorter.srv import MovementHandler

    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = x, y, z
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = quat
    call = rospy_node.ServiceProxy(service, MovementHandler)
    return call(pose=pose, block_id=block_id)


def test_plan_from_rospy_starts_at_the_joint_states_and_reaches_the_block(rospy_node, movement):
    cls = block_classes.block_class("X1-Y2-Z2")
    res = request(rospy_node, 0.3, 0.6, cls.rest_centre_z_m, frames.yaw_to_quaternion(0.5), cls.name)
    path = res.path
    assert list(path.joint_names) == list(JOINT_NAMES)
    q = np.array([p.positions for p in path.points])
    t = np.array([p.time_from_start.to_sec() for p in path.points])
    assert q.shape[1] == 8 and len(q) > 50
    assert q[0] == pytest.approx(list(world.HOME_Q_RAD) + [0.01, 0.01])  # matched by name
    assert np.all(np.diff(t) > 0) and t[-1] < 10.0
    tcp = [frames.base_to_world(ur5_motion.tool_pose(row[:6])[0]) for row in q]
    assert min(np.linalg.norm(np.array(tcp)[:, :2] - [0.3, 0.6], axis=1)) < 1e-3


def test_rosservice_call_from_the_shell(ros_master, movement):
    req = ("{pose: {position: {x: 0.7, y: 0.55, z: 0.889}, orientation: {z: 0.0, w: 1.0}}, "
           "block_id: X1-Y1-Z2}")
    out = rosservice_call("/movement_handler", req, ros_master.env)
    assert out.returncode == 0, out.stderr
    answer = yaml.safe_load(out.stdout)
    points = answer["path"]["points"]
    assert len(answer["path"]["joint_names"]) == 8 and len(points[0]["positions"]) == 8
    last = points[-1]["time_from_start"]
    assert 2.0 < last["secs"] + last["nsecs"] * 1e-9 < 10.0


@pytest.mark.parametrize("pose,block_id,message", [
    ((0.3, 0.6, 0.889, (0, 0, 0, 1)), "X7-Y7-Z7", "unknown block class"),
    ((0.3, 0.6, 0.889, (0, 0, 0, 1)), "nonsense", "block class"),
    ((math.nan, 0.6, 0.889, (0, 0, 0, 1)), "X1-Y2-Z2", "position must be finite"),
    ((0.3, math.inf, 0.889, (0, 0, 0, 1)), "X1-Y2-Z2", "position must be finite"),
    ((0.3, 0.6, 0.889, (0, 0, 0, 0)), "X1-Y2-Z2", "zero quaternion"),
    ((0.3, 0.6, 0.889, (0, 0, 0.5, 0.5)), "X1-Y2-Z2", "not a unit quaternion"),
    ((2.5, 0.4, 0.889, (0, 0, 0, 1)), "X1-Y2-Z2", "pose.position.x = 2.5 m is out of range"),
    ((100.0, 100.0, 100.0, (0, 0, 0, 1)), "X1-Y2-Z2", "pose.position.x = 100 m is out of range"),
    ((0.3, 0.6, 1.5, (0, 0, 0, 1)), "X1-Y2-Z2", "pose.position.z = 1.5 m is out of range"),
    ((0.5, 0.36, 0.889, (0, 0, 0, 1)), "X1-Y2-Z2", "unreachable"),
])
def test_bad_requests_fail_with_a_message_and_the_node_keeps_serving(rospy_node, movement, pose,
                                                                     block_id, message):
    x, y, z, quat = pose
    with pytest.raises(rospy_node.ServiceException, match=message):
        request(rospy_node, x, y, z, quat, block_id)
    assert movement.running()
    ok = request(rospy_node, 0.3, 0.6, 0.889, (0, 0, 0, 1), "X1-Y2-Z2")
    assert len(ok.path.points) > 50


def test_bad_request_from_the_shell_prints_the_reason(ros_master, movement):
    req = "{pose: {position: {x: 0.3, y: 0.6, z: 0.889}, orientation: {w: 1.0}}, block_id: X9}"
    out = rosservice_call("/movement_handler", req, ros_master.env)
    assert out.returncode != 0
    assert "unknown block class" in out.stdout + out.stderr


def test_no_joint_states_fails_within_the_timeout(rospy_node, start_node, movement):
    """A second movement node, in namespace /silent, that listens where nobody publishes (its
    relative ur5/joint_states remapped to /nobody/joint_states)."""
    node = start_node(python_node(script("movement_node"), "ur5/joint_states:=/nobody/joint_states",
                                  "__ns:=/silent"), name="movement_silent")
    node.wait_for_service("/silent/movement_handler")
    import time
    t0 = time.monotonic()
    with pytest.raises(rospy_node.ServiceException, match="no joint states"):
        request(rospy_node, 0.3, 0.6, 0.889, (0, 0, 0, 1), "X1-Y2-Z2", "/silent/movement_handler")
    assert 1.5 < time.monotonic() - t0 < 6.0
    assert node.running()


def test_serves_under_use_sim_time_without_a_clock(ros_master, rospy_node, start_node, movement):
    """With /use_sim_time set and nobody on /clock, ROS time stands at zero: the node's waits are
    wall-clock and the plan's times durations, so it still answers."""
    import rosgraph

    master = rosgraph.Master("/pytest_sim_time", master_uri=ros_master.uri)
    master.setParam("/use_sim_time", True)
    try:
        # in /simtime, its joint states remapped to the root's publisher
        node = start_node(python_node(script("movement_node"), "__ns:=/simtime",
                                      "ur5/joint_states:=/ur5/joint_states"), name="movement_simtime")
        node.wait_for_service("/simtime/movement_handler")
        res = request(rospy_node, 0.3, 0.6, 0.889, (0, 0, 0, 1), "X1-Y2-Z2", "/simtime/movement_handler")
        assert len(res.path.points) > 50
        assert res.path.points[-1].time_from_start.to_sec() > 2.0
    finally:
        master.deleteParam("/use_sim_time")


def test_a_burst_of_200_concurrent_calls_is_answered_whole(rospy_node, movement):
    # rospy listens with a backlog of 5: without the node's wider backlog the kernel dropped
    # hundreds of connection attempts of such a burst and some calls never got an answer.
    import threading
    import time

    cls = block_classes.block_class("X1-Y2-Z2")
    answers: dict[int, str] = {}
    lock = threading.Lock()
    start = threading.Barrier(200)

    def call(i):
        valid = i % 2 == 0
        start.wait()               # all 200 connect at once
        try:
            res = request(rospy_node, 0.3 + 0.001 * (i % 50), 0.6, cls.rest_centre_z_m if valid else 1.5,
                          (0, 0, 0, 1), cls.name)
            out = "path" if len(res.path.points) > 0 else "empty"
        except Exception as exc:  # noqa: BLE001 - a refusal is an answer too
            out = "refused: " + str(exc)
        with lock:
            answers[i] = out

    threads = [threading.Thread(target=call, args=(i,)) for i in range(200)]
    t0 = time.monotonic()
    for t in threads:
        t.start()
    # A connection the kernel dropped is retried by TCP after 1, 3, 7 s: with rospy's backlog of
    # 5 this burst took 8 s here, with the node's 1024 under 1 s. 5 s tells the two apart.
    for t in threads:
        t.join(timeout=max(0.1, 5 - (time.monotonic() - t0)))
    assert len(answers) == 200, f"{200 - len(answers)} of 200 calls unanswered after 5 s"
    assert all(answers[i] == "path" for i in range(0, 200, 2))
    assert all("pose.position.z = 1.5 m is out of range" in answers[i] for i in range(1, 200, 2))


@pytest.mark.parametrize("value", ["0", "100000", "lots"])
def test_a_listen_backlog_out_of_range_stops_the_node_with_the_reason(start_node, value):
    import time
    node = start_node(python_node(script("movement_node"), "__name:=movement_node_bad_backlog",
                                  f"_listen_backlog:={value}"), name="movement_node_bad_backlog")
    deadline = time.monotonic() + 60
    while node.running():
        assert time.monotonic() < deadline, f"movement_node kept running with ~listen_backlog:={value}"
        time.sleep(0.2)
    assert node.returncode == 1
    assert "~listen_backlog = " in node.log() and "is not allowed; allowed: an integer 1 .. 65535" in node.log()


def test_an_unbounded_joint_state_timeout_stops_the_node_with_the_reason(start_node):
    import time
    node = start_node(python_node(script("movement_node"), "__name:=movement_node_bad_timeout",
                                  "_joint_state_timeout_s:=0"), name="movement_node_bad_timeout")
    deadline = time.monotonic() + 60
    while node.running():
        assert time.monotonic() < deadline, "movement_node kept running with ~joint_state_timeout_s:=0"
        time.sleep(0.2)
    assert node.returncode == 1
    assert "~joint_state_timeout_s = 0 is not allowed; allowed: 0 < seconds <= 60" in node.log()


def request_from(rospy_node, start, block_id="X1-Y2-Z2", x=0.3, y=0.6):
    from geometry_msgs.msg import Pose
    from ur5_block_sorter.srv import MovementHandlerFrom

    pose = Pose()
    pose.position.x, pose.position.y = x, y
    pose.position.z = block_classes.block_class(block_id).rest_centre_z_m
    pose.orientation.w = 1.0
    call = rospy_node.ServiceProxy("/movement_handler_from", MovementHandlerFrom)
    return call(pose=pose, block_id=block_id, start_positions=list(start))


def test_a_plan_from_a_given_start_starts_there_not_at_the_joint_states(rospy_node, movement):
    # where a path to the X1-Y2-Z2 slot ends: the next block is planned from there
    first = request(rospy_node, 0.3, 0.6, 0.889, (0, 0, 0, 1), "X1-Y2-Z2").path
    end = list(first.points[-1].positions)
    assert np.abs(np.array(end[:6]) - world.HOME_Q_RAD).max() > 0.1   # not where the arm stands
    path = request_from(rospy_node, end, "X1-Y1-Z2", 0.7, 0.55).path
    assert list(path.points[0].positions) == pytest.approx(end)
    assert len(path.points) > 50


@pytest.mark.parametrize("start, message", [
    ([0.0] * 6, "start_positions holds 6 values; expected 8"),
    ([], "start_positions holds 0 values"),
    (list(world.HOME_Q_RAD) + [math.nan, 0.0], "finite"),
    ([9.0] + list(world.HOME_Q_RAD[1:]) + [0.0, 0.0], "outside the joint limits"),
])
def test_a_bad_start_fails_with_what_is_wrong_and_the_node_keeps_serving(rospy_node, movement, start,
                                                                       message):
    with pytest.raises(rospy_node.ServiceException, match=message):
        request_from(rospy_node, start)
    assert movement.running()
    assert len(request_from(rospy_node, list(world.HOME_Q_RAD) + [0.01, 0.01]).path.points) > 50


def request_to(rospy_node, place_xyz, place_yaw, block_id="X1-Y2-Z2", block_xy=(0.7, 0.5), start=(),
               place_quat=None, **building):
    from geometry_msgs.msg import Pose
    from ur5_block_sorter.srv import MovementHandlerTo

    cls = block_classes.block_class(block_id)
    pose, place = Pose(), Pose()
    pose.position.x, pose.position.y, pose.position.z = block_xy[0], block_xy[1], cls.rest_centre_z_m
    pose.orientation.w = 1.0
    place.position.x, place.position.y, place.position.z = place_xyz
    (place.orientation.x, place.orientation.y, place.orientation.z,
     place.orientation.w) = place_quat or frames.yaw_to_quaternion(place_yaw)
    return rospy_node.ServiceProxy("/movement_handler_to", MovementHandlerTo)(
        pose=pose, block_id=block_id, place=place, start_positions=list(start), **building)


@pytest.mark.parametrize("place", [(0.13, 0.59), world.REJECT_SPOTS_XY_M[0]])
def test_movement_handler_to_sets_the_block_down_at_the_place(rospy_node, movement, place):
    movement.wait_for_service("/movement_handler_to")
    z = block_classes.block_class("X1-Y2-Z2").rest_centre_z_m
    path = request_to(rospy_node, (place[0], place[1], z), 0.7).path
    q = np.array([p.positions for p in path.points])
    assert q[0] == pytest.approx(list(world.HOME_Q_RAD) + [0.01, 0.01])
    # the fingers open last where the block is released: the TCP is over the place then
    opening = int(np.flatnonzero(np.diff(q[:, 6]) > 0)[-1])
    tcp = frames.base_to_world(ur5_motion.tool_pose(q[opening, :6])[0])
    assert math.hypot(tcp[0] - place[0], tcp[1] - place[1]) < 0.003
    slot = block_classes.block_class("X1-Y2-Z2").slot_position_m()
    assert math.hypot(tcp[0] - slot[0], tcp[1] - slot[1]) > 0.2


@pytest.mark.parametrize("xyz, quat, message", [
    ((1.5, 0.5, 0.889), None, "neither over the table"),
    ((0.2, 0.5, 1.2), None, "place.position.z = 1.2 m is out of range"),
    ((math.nan, 0.5, 0.889), None, "finite"),
    ((0.2, 0.5, 0.889), (0.3, 0.0, 0.0, 0.954), "tilts the block"),
    ((0.2, 0.5, 0.889), (0.0, 0.0, 0.0, 0.0), "unit quaternion"),
])
def test_a_bad_place_fails_with_what_is_wrong_and_the_node_keeps_serving(rospy_node, movement, xyz, quat,
                                                                       message):
    movement.wait_for_service("/movement_handler_to")
    with pytest.raises(rospy_node.ServiceException, match=message):
        request_to(rospy_node, xyz, 0.0, place_quat=quat)
    assert movement.running()


def test_a_place_on_blocks_is_served_with_its_tool_yaw_and_release_height(rospy_node, movement):
    # a structure's second level: a square on a Z2 body, the tool turned a quarter from the
    # block's yaw (its other pair of sides between the fingers), let go 1.5 mm up
    movement.wait_for_service("/movement_handler_to")
    z = block_classes.block_class("X1-Y1-Z2").rest_centre_z_m + 0.0375
    path = request_to(rospy_node, (0.25, 0.55, z), 0.0, block_id="X1-Y1-Z2", on_blocks=True,
                      place_tool_yaw=[math.pi / 2], release_above_m=[0.0015]).path
    q = np.array([p.positions for p in path.points])
    opening = int(np.flatnonzero(np.diff(q[:, 6]) > 0)[-1])
    tcp, quat = ur5_motion.tool_pose(q[opening, :6])
    tcp = frames.base_to_world(tcp)
    assert math.hypot(tcp[0] - 0.25, tcp[1] - 0.55) < 0.003
    assert tcp[2] == pytest.approx(z + 0.0015, abs=0.002)    # the TCP holds the block at its centre
    flange_x_world = frames.WORLD_T_BASE[:3, :3] @ (frames.rotation_from_quaternion(*quat) @ [1.0, 0.0, 0.0])
    assert abs(math.remainder(math.atan2(flange_x_world[1], flange_x_world[0]) - math.pi / 2, math.pi)) < 0.02


@pytest.mark.parametrize("z_above_rest, building, message", [
    (0.0375, {}, "place.position.z = .* is out of range"),                      # on blocks, not said
    (0.30, {"on_blocks": True}, "resting on blocks, on_blocks true"),           # above any design
    (0.0, {"on_blocks": True}, "resting on blocks, on_blocks true"),            # on the table
    (0.0375, {"on_blocks": True, "release_above_m": [0.001, 0.002]}, "release_above_m holds 2 values"),
    (0.0375, {"on_blocks": True, "release_above_m": [0.05]}, "release_above_m = 0.05 m is out of range"),
    (0.0375, {"on_blocks": True, "place_tool_yaw": [0.3]}, "place_tool_yaw .* is not allowed"),
    (0.0375, {"on_blocks": True, "max_pad_tilt_rad": [0.005, 0.01]}, "max_pad_tilt_rad holds 2 values"),
    (0.0375, {"on_blocks": True, "max_pad_tilt_rad": [0.2]}, "max_pad_tilt_rad = 0.2 rad is out of range"),
])
def test_a_bad_place_on_blocks_fails_saying_which_field_and_the_node_keeps_serving(rospy_node, movement, z_above_rest,
                                                                                  building, message):
    movement.wait_for_service("/movement_handler_to")
    z = block_classes.block_class("X1-Y2-Z2").rest_centre_z_m + z_above_rest
    with pytest.raises(rospy_node.ServiceException, match=message):
        request_to(rospy_node, (0.25, 0.55, z), 0.0, **building)
    assert movement.running()


def test_an_unreachable_place_is_refused_saying_so(rospy_node, movement):
    movement.wait_for_service("/movement_handler_to")
    with pytest.raises(rospy_node.ServiceException, match="unreachable"):
        request_to(rospy_node, (world.BASE_AXIS_XY_M[0], world.BASE_AXIS_XY_M[1], 0.889), 0.0)
