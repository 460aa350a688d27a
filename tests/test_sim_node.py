"""scripts/sim_node over a private roscore: topics, the command interface, the /sim services."""
from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from ur5_block_sorter.testing.ros_harness import RosoutWatch, python_node, script

from ur5_block_sorter import block_classes, block_shapes, frames, ur5_motion, world
from ur5_block_sorter.motion.joint_state import JOINT_NAMES
from ur5_block_sorter.ros.cloud_layout import cloud_from_bytes

TOPICS = ("/clock", "/ur5/joint_states", "/ur5/zed_node/left/image_rect_color",
          "/ur5/zed_node/point_cloud/cloud_registered")
COMMAND = "/ur5/joint_group_pos_controller/command"


class Latest:
    """Keeps the messages of one topic (the last `keep`)."""

    def __init__(self, rospy, topic, msg_type, keep=400):
        self.msgs = []
        self.keep = keep
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, msg_type, self._on, queue_size=50)

    def _on(self, msg):
        with self.lock:
            self.msgs.append(msg)
            del self.msgs[:-self.keep]

    def wait(self, pred=lambda m: True, timeout_s=30.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                for m in reversed(self.msgs):
                    if pred(m):
                        return m
            time.sleep(0.02)
        raise TimeoutError(f"no matching message on {self.sub.name} in {timeout_s} s")

    def close(self):
        self.sub.unregister()


def _start_sim(start_node, *params):
    node = start_node(python_node(script("sim_node"), *params), name="sim_node")
    node.wait_for_service("/sim/reset", timeout_s=60)
    return node


def _arm(js):
    return np.array(js.position[:6]), np.array(js.position[6:8])


def test_node_publishes_every_topic_with_sim_time_and_a_cloud_that_fits_the_world(rospy_node, start_node):
    rospy = rospy_node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image, JointState, PointCloud2
    from ur5_block_sorter.srv import SimGroundTruth
    node = _start_sim(start_node, "_seed:=4", "_blocks:=6")
    for topic in TOPICS:
        node.wait_for_topic(topic)
    subs = [Latest(rospy, "/clock", Clock), Latest(rospy, "/ur5/joint_states", JointState),
            Latest(rospy, TOPICS[2], Image, keep=2), Latest(rospy, TOPICS[3], PointCloud2, keep=2)]
    try:
        cloud = subs[3].wait(timeout_s=60)
        img = subs[2].wait(lambda m: m.header.stamp == cloud.header.stamp, timeout_s=30)
        js = subs[1].wait()
        assert js.name == list(JOINT_NAMES)
        clock = subs[0].wait()
        assert clock.clock.to_sec() > 0
        # Joint states at >= 100 Hz of simulation time.
        time.sleep(0.5)
        with subs[1].lock:
            stamps = np.array([m.header.stamp.to_sec() for m in subs[1].msgs])
        assert len(stamps) > 20 and np.median(np.diff(stamps)) <= 0.01 + 1e-9
        assert (img.height, img.width, img.encoding, img.step) == (720, 1280, "rgb8", 3 * 1280)
        assert cloud.header.frame_id == img.header.frame_id != ""
        assert (cloud.height, cloud.width, cloud.point_step) == (720, 1280, 16)
        assert [f.name for f in cloud.fields] == ["x", "y", "z", "rgb"]
        pts, rgb = cloud_from_bytes(cloud.data, cloud.height, cloud.width)
        assert np.array_equal(rgb, np.frombuffer(img.data, np.uint8).reshape(720, 1280, 3))
        truth = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)()
        assert len(truth.class_names) == 6 and truth.grasped_index == -1
        p = frames.camera_to_world(pts.astype(np.float64))
        ok = ~np.isnan(p[..., 2])
        table = ok & (np.abs(p[..., 2] - 0.87) < 0.01) & (p[..., 0] > 0.02) & (p[..., 0] < 0.98) \
            & (p[..., 1] > 0.2) & (p[..., 1] < 0.78)
        assert np.median(p[table][:, 2]) == pytest.approx(0.87, abs=0.002)
        for name, pose in zip(truth.class_names, truth.poses):
            cls = block_classes.block_class(name)
            c = np.array([pose.position.x, pose.position.y, pose.position.z])
            yaw = 2 * math.atan2(pose.orientation.z, pose.orientation.w)
            rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
            studs = [c[:2] + rot @ np.array(xy) for xy in block_shapes.stud_centres_m(cls)]
            near = ok & (p[..., 2] > 0.87 + 0.5 * cls.height_m) & np.any(
                [np.linalg.norm(p[..., :2] - s, axis=-1) < 0.25 * cls.width_m for s in studs], axis=0)
            assert near.sum() > 5, f"no cloud points on top of {name}"
            # the top of the body or of a stud (stud tops 19.5 mm above it)
            top = np.median(p[near][:, 2])
            assert c[2] + cls.height_m / 2 - 0.006 <= top <= c[2] - cls.height_m / 2 + cls.top_of_studs_m + 0.006
    finally:
        for s in subs:
            s.close()


def test_commanded_configuration_is_reached_and_malformed_commands_are_refused(rospy_node, start_node):
    rospy = rospy_node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    node = _start_sim(start_node, "_seed:=1", "_blocks:=2", "_image_width:=320", "_image_height:=180")
    states = Latest(rospy, "/ur5/joint_states", JointState)
    pub = rospy.Publisher(COMMAND, Float64MultiArray, queue_size=10)
    try:
        deadline = time.monotonic() + 20
        while pub.get_num_connections() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        home, _ = _arm(states.wait())
        assert home == pytest.approx(world.HOME_Q_RAD, abs=1e-3)
        bad = [[0.0] * 7, [0.0] * 9, [0.1, -1.0, float("nan"), 0, 0, 0, 0.01, 0.01],
               [0.1, 0.4, -1.0, 0, 0, 0, 0.01, 0.01], [0.1, -1.0, -1.0, 0, 0, 0, 0.01, 0.5]]
        for values in bad:
            pub.publish(Float64MultiArray(data=values))
        reasons = ("expected 8 values", "non-finite", "shoulder_lift_joint", "finger_right_joint")
        deadline = time.monotonic() + 20
        while not all(r in node.log() for r in reasons) and time.monotonic() < deadline:
            time.sleep(0.1)
        missing = [r for r in reasons if r not in node.log()]
        assert not missing, f"refusals not logged: {missing}"
        t_bad = states.wait().header.stamp.to_sec()
        js = states.wait(lambda m: m.header.stamp.to_sec() > t_bad + 1.0)
        q, _ = _arm(js)
        assert q == pytest.approx(world.HOME_Q_RAD, abs=1e-3), "a refused command moved the arm"
        target = [0.2, -1.3, -1.8, -1.5, -1.6, 2.9, 0.03, 0.02]
        pub.publish(Float64MultiArray(data=target))
        js = states.wait(lambda m: np.abs(np.array(m.position) - target).max() < 1e-3, timeout_s=30)
        assert node.running()
        assert np.abs(np.array(js.position[:6]) - target[:6]).max() < 1e-3
    finally:
        states.close()
        pub.unregister()


def test_at_rest_time_runs_at_real_time_and_a_command_brings_full_speed_back(rospy_node, start_node):
    rospy = rospy_node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    _start_sim(start_node, "_seed:=1", "_blocks:=2", "_image_width:=320", "_image_height:=180")
    clock = Latest(rospy, "/clock", Clock, keep=5)
    states = Latest(rospy, "/ur5/joint_states", JointState, keep=3000)
    pub = rospy.Publisher(COMMAND, Float64MultiArray, queue_size=10)
    try:
        deadline = time.monotonic() + 20
        while pub.get_num_connections() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        states.wait()
        time.sleep(1.0)   # the arm has stood at home for more than 0.25 s of sim time
        t_sim0, t_wall0 = clock.wait().clock.to_sec(), time.monotonic()
        time.sleep(2.0)
        rate = (clock.wait().clock.to_sec() - t_sim0) / (time.monotonic() - t_wall0)
        assert 0.7 <= rate <= 1.3, f"at rest the clock ran at {rate:.2f} x real time"
        with states.lock:
            rest = [m.header.stamp.to_sec() for m in states.msgs if m.header.stamp.to_sec() > t_sim0]
        assert len(rest) > 50 and np.median(np.diff(rest)) <= 0.01 + 1e-9   # still 100 Hz of sim time
        target = [0.2, -1.3, -1.8, -1.5, -1.6, 2.9, 0.03, 0.02]
        t_cmd, wall_cmd = clock.wait().clock.to_sec(), time.monotonic()
        pub.publish(Float64MultiArray(data=target))
        js = states.wait(lambda m: np.abs(np.array(m.position) - target).max() < 1e-3, timeout_s=30)
        moved_sim, moved_wall = js.header.stamp.to_sec() - t_cmd, time.monotonic() - wall_cmd
        # the move (0.3-0.45 s of sim time: 0.76 rad at 3.14 rad/s and the ramps) ran faster than
        # real time; on a loaded 2-core machine the loop still makes several times real time
        assert moved_sim > 0.2 and moved_sim / moved_wall > 1.5, (moved_sim, moved_wall)
    finally:
        clock.close()
        states.close()
        pub.unregister()


def test_sim_services_reset_report_and_push_and_a_frame_follows_the_arm_stop(rospy_node, start_node):
    rospy = rospy_node
    from sensor_msgs.msg import Image, JointState
    from std_msgs.msg import Float64MultiArray
    from geometry_msgs.msg import Vector3
    from ur5_block_sorter.srv import SimGroundTruth, SimPushBlock, SimReset
    _start_sim(start_node, "_seed:=0", "_image_width:=320", "_image_height:=180", "_camera_rate:=0.2")
    reset = rospy.ServiceProxy("/sim/reset", SimReset)
    truth = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)
    push = rospy.ServiceProxy("/sim/push_block", SimPushBlock)
    res = reset(seed=9, n_blocks=5, classes=[])
    assert res.ok, res.message
    a = truth()
    assert reset(seed=9, n_blocks=5, classes=[]).ok
    b = truth()
    assert a.class_names == b.class_names and len(a.class_names) == 5
    for pa, pb_ in zip(a.poses, b.poses):
        assert (pa.position.x, pa.position.y) == pytest.approx((pb_.position.x, pb_.position.y), abs=1e-3)
    bad = reset(seed=9, n_blocks=0, classes=["X7-Y1-Z1"])
    assert not bad.ok and "unknown block class" in bad.message
    assert reset(seed=2, n_blocks=0, classes=["X1-Y1-Z2", "X2-Y2-Z2"]).ok
    assert truth().class_names == ["X1-Y1-Z2", "X2-Y2-Z2"]
    # (a free spot: the scene's X1-Y1-Z2 stands at (0.32, 0.66), and a block placed over it was
    # pushed off by the physics before ground truth was read, when the machine was busy)
    assert push(index=1, mode="place", x=0.3, y=0.45, yaw=0.2).ok
    p = truth().poses[1].position
    assert (p.x, p.y) == pytest.approx((0.3, 0.45), abs=2e-3)
    assert push(index=0, mode="velocity", velocity=Vector3(0.0, 0.5, 0.0)).ok
    refused = push(index=5, mode="place", x=0.3, y=0.65, yaw=0.0)
    assert not refused.ok and "out of range" in refused.message
    # A frame stamped after the arm stops comes soon, even at a slow camera rate (0.2 Hz).
    states = Latest(rospy, "/ur5/joint_states", JointState)
    images = Latest(rospy, "/ur5/zed_node/left/image_rect_color", Image, keep=5)
    pub = rospy.Publisher(COMMAND, Float64MultiArray, queue_size=10)
    try:
        deadline = time.monotonic() + 20
        while pub.get_num_connections() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        images.wait(timeout_s=30)
        target = [0.0, -1.2, -2.0, -1.5, -1.57, 3.0, 0.05, 0.05]
        pub.publish(Float64MultiArray(data=target))
        js = states.wait(lambda m: np.abs(np.array(m.position) - target).max() < 2e-3, timeout_s=30)
        t_stop = js.header.stamp.to_sec()
        img = images.wait(lambda m: m.header.stamp.to_sec() >= t_stop - 0.2, timeout_s=30)
        assert img.header.stamp.to_sec() - t_stop < 1.0
    finally:
        states.close()
        images.close()
        pub.unregister()


def test_reset_with_poses_any_reports_each_blocks_face_and_bad_poses_are_refused(rospy_node, start_node):
    rospy = rospy_node
    from ur5_block_sorter.srv import SimGroundTruth, SimReset
    _start_sim(start_node, "_seed:=0", "_blocks:=2", "_poses:=any", "_image_width:=320", "_image_height:=180")
    reset = rospy.ServiceProxy("/sim/reset", SimReset)
    truth = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)
    assert reset(seed=3, n_blocks=8, classes=[], poses="any").ok
    lying = truth()
    assert len(lying.faces) == len(lying.class_names) == 8
    assert set(lying.faces) <= {"bottom", "side", "top"} and {"side", "top"} <= set(lying.faces)
    for face, pose, tilt in zip(lying.faces, lying.poses, lying.tilt_rad):
        q = pose.orientation     # the full attitude: a block on a side or its top is tilted
        assert (face == "bottom") == (tilt < 0.5) and abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1) < 1e-6
    # "" takes the node's ~poses (any here): the same scene again
    assert reset(seed=3, n_blocks=8, classes=[], poses="").ok and truth().faces == lying.faces
    # repeated classes, each its own block
    assert reset(seed=3, n_blocks=0, classes=["X1-Y1-Z2"] * 3, poses="upright").ok
    upright = truth()
    assert upright.class_names == ["X1-Y1-Z2"] * 3 and upright.faces == ["bottom"] * 3
    bad = reset(seed=3, n_blocks=8, classes=[], poses="sideways")
    assert not bad.ok and "poses = 'sideways'" in bad.message and "upright | any" in bad.message
    assert truth().class_names == upright.class_names        # nothing changed
    assert reset(seed=1, n_blocks=2, classes=[], poses="upright").ok   # and the node keeps serving


def _over_the_rectangle(truth, rect) -> list[str]:
    """The blocks of a ground truth (upright) whose footprint overlaps rect, shrunk by 2 mm on
    every side for what settling moves a block."""
    from ur5_block_sorter.sim import spawner
    x0, y0, x1, y1 = rect[0] + 0.002, rect[1] + 0.002, rect[2] - 0.002, rect[3] - 0.002
    inner = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    over = []
    for name, pose in zip(truth.class_names, truth.poses):
        cls = block_classes.block_class(name)
        q = pose.orientation
        yaw = frames.quaternion_to_yaw(q.x, q.y, q.z, q.w)
        corners = spawner.footprint_corners(cls.length_m, cls.width_m, pose.position.x, pose.position.y, yaw)
        if not spawner.rectangles_apart(corners, inner, 0.0):
            over.append(name)
    return over


def test_reset_keeps_a_keep_clear_rectangle_free_and_a_bad_length_is_refused(rospy_node, start_node):
    rospy = rospy_node
    from ur5_block_sorter import design
    from ur5_block_sorter.srv import SimGroundTruth, SimReset
    _start_sim(start_node, "_seed:=0", "_blocks:=2", "_image_width:=320", "_image_height:=180")
    reset = rospy.ServiceProxy("/sim/reset", SimReset)
    truth = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)
    site = design.site_rectangle_m(design.load_design(design.design_path("castle")))
    assert reset(seed=1, n_blocks=8, classes=[], poses="upright").ok
    assert _over_the_rectangle(truth(), site)          # seed 1 puts blocks on the castle's site ...
    res = reset(seed=1, n_blocks=8, classes=[], poses="upright", keep_clear_xy_m=list(site))
    assert res.ok, res.message
    kept = truth()
    assert len(kept.class_names) == 8 and _over_the_rectangle(kept, site) == []   # ... unless kept clear
    bad = reset(seed=2, n_blocks=3, classes=[], poses="upright", keep_clear_xy_m=list(site) + [0.5])
    assert not bad.ok and "keep_clear_xy_m" in bad.message and "length of 5" in bad.message
    assert "multiple of 4" in bad.message
    upside_down = reset(seed=2, n_blocks=3, classes=[], poses="upright", keep_clear_xy_m=[0.4, 0.5, 0.3, 0.6])
    assert not upside_down.ok and "keep_clear[0]" in upside_down.message and "x_min < x_max" in upside_down.message
    assert truth().class_names == kept.class_names          # nothing changed


def test_a_block_knocked_off_the_table_is_reported_and_the_scene_goes_on(rospy_node, start_node, ros_master):
    # The simulation never resets a scene by itself: a block on the floor is a fact of the
    # episode (a warning, its state in ground truth), and the clock and every other block go on.
    rospy = rospy_node
    from rosgraph_msgs.msg import Clock
    from geometry_msgs.msg import Vector3
    from ur5_block_sorter.srv import SimGroundTruth, SimPushBlock, SimReset
    _start_sim(start_node, "_seed:=0", "_image_width:=320", "_image_height:=180")
    watch = RosoutWatch(rospy, "/sim_node", ros_master.uri).wait_connected()
    truth = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)
    push = rospy.ServiceProxy("/sim/push_block", SimPushBlock)
    assert rospy.ServiceProxy("/sim/reset", SimReset)(seed=2, n_blocks=0, classes=["X1-Y1-Z2", "X2-Y2-Z2"]).ok
    assert push(index=1, mode="place", x=0.95, y=0.45, yaw=0.0).ok      # at the table's edge
    before = truth()
    assert before.states == ["in_play", "in_play"] and before.broken_reason == ""
    assert push(index=1, mode="velocity", velocity=Vector3(1.0, 0.0, 0.0)).ok   # off the edge
    warning = watch.wait_for("block 1 (X2-Y2-Z2) left the table", timeout_s=30)
    assert warning is not None and warning.level == warning.WARN
    clock = Latest(rospy, "/clock", Clock, keep=5)
    try:
        t = clock.wait(timeout_s=30).clock.to_sec()
        clock.wait(lambda m: m.clock.to_sec() > t + 1.0, timeout_s=30)     # time goes on
    finally:
        clock.close()
    after = truth()
    assert after.states[1] == "off_table" and after.poses[1].position.z < 0.1 and after.broken_reason == ""
    p0, q0 = before.poses[0].position, after.poses[0].position
    assert (q0.x, q0.y, q0.z) == pytest.approx((p0.x, p0.y, p0.z), abs=1e-3)   # not reset
    assert watch.wait_for("rebuilt", timeout_s=0.1) is None
    assert watch.wait_for("broken", timeout_s=0.1) is None


def test_a_broken_world_stops_the_node_loudly_until_a_reset(monkeypatch):
    # No service can break the physics (pushes and places are bounded), so the node's handling
    # is driven here on a world broken by hand: an error said once, the reason in ground truth,
    # pushes refused, and sim/reset rebuilding the world (never a reset of its own).
    import types
    import pybullet as pb
    from ur5_block_sorter.ros import sim_server
    from ur5_block_sorter.sim import SimConfig, SimWorld
    from ur5_block_sorter.sim.pacing import CameraSchedule
    said = []
    for level in ("logerr", "logwarn", "loginfo"):
        monkeypatch.setattr(sim_server.rospy, level, lambda fmt, *a, _l=level: said.append((_l, fmt % a)))
    world = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    try:
        node = sim_server.SimNode.__new__(sim_server.SimNode)   # the node's logic, not its graph
        node.world, node.broken, node.prepare_at_rest, node.poses = world, None, False, "upright"
        node.camera = CameraSchedule(period_s=1.0, min_wall_s=0.5)
        node._in_loop = lambda fn, timeout_s=30.0: fn()
        world.reset(seed=4, n_blocks=3)
        assert not node._world_broke() and said == []
        pb.resetBaseVelocity(world.ground_truth()[1].body_id, [1e308, 0, 0], [0, 0, 0],
                             physicsClientId=world.client)
        world.step(240)
        assert node._world_broke() and node.broken == world.broken_reason()
        assert [level for level, _ in said] == ["logerr"]
        assert node.broken in said[0][1] and "until /sim/reset starts a new scene" in said[0][1]
        gt = node._srv_ground_truth(None)
        assert gt.broken_reason == node.broken and len(gt.states) == 3
        pushed = node._srv_push_block(types.SimpleNamespace(index=0, mode="velocity", velocity=None))
        assert not pushed.ok and "the simulation is broken" in pushed.message
        assert node._srv_reset(types.SimpleNamespace(seed=4, n_blocks=3, classes=[], poses="",
                                                     keep_clear_xy_m=[])).ok
        assert node.broken is None and world.broken_reason() is None
        assert node._srv_ground_truth(None).broken_reason == ""
    finally:
        world.close()


def test_a_new_listener_of_image_and_cloud_gets_a_frame_at_once(rospy_node, start_node):
    # The vision node listens only while a request waits: the next tick of a slow camera rate
    # (0.01 Hz: 100 s of simulated time) must not be what it waits for. (The subscription's own
    # hand-shake lasts a few tens of ms; the world rests, so simulated time runs at real time.)
    rospy = rospy_node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image, PointCloud2
    _start_sim(start_node, "_seed:=0", "_image_width:=320", "_image_height:=180", "_camera_rate:=0.01")
    clock = Latest(rospy, "/clock", Clock, keep=5)
    try:
        for _ in range(2):  # twice: the second listener comes after the first one left
            t_subscribe = clock.wait(timeout_s=30).clock.to_sec()
            images = Latest(rospy, TOPICS[2], Image, keep=2)
            clouds = Latest(rospy, TOPICS[3], PointCloud2, keep=2)
            try:
                img = images.wait(lambda m: m.header.stamp.to_sec() > t_subscribe, timeout_s=30)
                cloud = clouds.wait(lambda m: m.header.stamp == img.header.stamp, timeout_s=30)
                assert cloud.header.stamp.to_sec() - t_subscribe < 20.0
            finally:
                images.close()
                clouds.close()
            time.sleep(0.5)
    finally:
        clock.close()


def test_a_subscriber_of_camera_info_alone_gets_it(rospy_node, start_node):
    """As from a ZED driver: camera_info comes to its own subscribers, with no image or cloud
    subscribed (the intrinsics need no rendered frame)."""
    from sensor_msgs.msg import CameraInfo
    node = _start_sim(start_node, "_seed:=2", "_blocks:=1")
    node.wait_for_topic("/ur5/zed_node/left/camera_info")
    info_sub = Latest(rospy_node, "/ur5/zed_node/left/camera_info", CameraInfo, keep=2)
    try:
        info = info_sub.wait(timeout_s=20)
        assert (info.width, info.height) == (1280, 720) and info.K[0] > 0
    finally:
        info_sub.close()


def test_node_publishes_the_camera_info_and_the_tf_frames_of_spec(rospy_node, start_node):
    rospy = rospy_node
    import tf2_ros
    from sensor_msgs.msg import CameraInfo, PointCloud2
    from ur5_block_sorter.ros.messages import CAMERA_FRAME_ID, WORLD_FRAME_ID
    node = _start_sim(start_node, "_seed:=2", "_blocks:=1")
    node.wait_for_topic(TOPICS[3])
    info_sub = Latest(rospy, "/ur5/zed_node/left/camera_info", CameraInfo, keep=2)
    cloud_sub = Latest(rospy, TOPICS[3], PointCloud2, keep=1)
    buffer = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(buffer)
    try:
        info = info_sub.wait(timeout_s=60)
        cloud = cloud_sub.wait(timeout_s=30)
        assert info.header.frame_id == cloud.header.frame_id == CAMERA_FRAME_ID
        assert (info.width, info.height) == (1280, 720)
        focal = frames.camera_focal_px(1280)
        assert info.K[0] == pytest.approx(focal) and info.K[4] == pytest.approx(focal)
        assert (info.K[2], info.K[5], info.K[8]) == pytest.approx((639.5, 359.5, 1.0), abs=0.6)
        # the camera's pose as any ROS tool reads it: SPEC.md's p_world = R p_cam + t
        t = buffer.lookup_transform(WORLD_FRAME_ID, CAMERA_FRAME_ID, rospy.Time(0), rospy.Duration(30)).transform
        r = frames.rotation_from_quaternion(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w)
        spec_r = np.array([[0, -0.49948, 0.86632], [-1, 0, 0], [0, -0.86632, -0.49948]])
        np.testing.assert_allclose(r, spec_r, atol=1e-4)
        assert (t.translation.x, t.translation.y, t.translation.z) == pytest.approx((-0.4, 0.59, 1.4))
        # the robot's links: base_link where SPEC puts it; the chain of joints to tool0 where
        # the C++ core's kinematics put the TCP at home (where the arm starts)
        base = buffer.lookup_transform(WORLD_FRAME_ID, "base_link", rospy.Time(0), rospy.Duration(30)).transform
        assert (base.translation.x, base.translation.y, base.translation.z) == pytest.approx((0.5, 0.35, 1.75))
        tool = buffer.lookup_transform(WORLD_FRAME_ID, "tool0", rospy.Time(0), rospy.Duration(30)).transform
        tcp_base, _ = ur5_motion.tool_pose(np.asarray(world.HOME_Q_RAD))
        tcp_world = frames.WORLD_T_BASE[:3, :3] @ tcp_base + frames.WORLD_T_BASE[:3, 3]
        np.testing.assert_allclose([tool.translation.x, tool.translation.y, tool.translation.z], tcp_world, atol=0.002)
        # robot_description: the model it loads, every link of which TF gives (RViz's RobotModel)
        import xml.etree.ElementTree as ET
        urdf = ET.fromstring(rospy.get_param("/robot_description"))
        links = [link.get("name") for link in urdf.findall("link")]
        assert "base_link" in links and "tool0" in links
        for link in links:
            buffer.lookup_transform(WORLD_FRAME_ID, link, rospy.Time(0), rospy.Duration(10))
    finally:
        listener.unregister()
        info_sub.close()
        cloud_sub.close()


def test_a_design_scene_is_its_bill_of_materials_and_distractors_clear_of_its_site():
    from collections import Counter

    from ur5_block_sorter.design import bill_of_materials, design_path, load_design, site_rectangle_m
    from ur5_block_sorter.ros.sim_server import design_scene
    castle = load_design(design_path("castle"))
    classes, site = design_scene("castle", 2, seed=5)
    assert Counter(classes[:-2]) == bill_of_materials(castle) and len(classes) == 14
    assert site == site_rectangle_m(castle)
    with pytest.raises(ValueError, match="~design: "):
        design_scene("no-such-design", 2, seed=5)
