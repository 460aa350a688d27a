"""scripts/vision_node under a private roscore, fed by this test on its own topics and clock:
a call with no frames, clouds without x/y/z fields, unorganised or of the wrong size all fail
with a message that says which, and the node keeps serving; from rospy and from the shell. The
camera's calibration: without camera_info SPEC's ZED intrinsics are assumed (said once), a
camera_info of the image's size is used, one of another size or unusable fails the call.
vision/strip, on the same node: it fails as /vision does without frames, says so of a cloud
without the strip, and answers every slot of a strip the simulation rendered."""
from __future__ import annotations

import itertools
import threading
import time

import numpy as np
import pytest
import rosgraph

from ur5_block_sorter.testing.ros_harness import RosoutWatch, python_node, rosservice_call, script
from ur5_block_sorter.camera_model import Intrinsics
from ur5_block_sorter.testing.synthetic import SynthBlock, render

pytestmark = pytest.mark.timeout(180)

IMAGE_TOPIC = "/test_vision/image"
CLOUD_TOPIC = "/test_vision/cloud"
INFO_TOPIC = "/test_vision/camera_info"
NODE_NAME = "/vision_node_fed_by_test"
ASSUMED = "SPEC's ZED intrinsics assumed"
BLOCKS = [SynthBlock("X1-Y2-Z2", 0.35, 0.45, 0.4), SynthBlock("X1-Y4-Z2", 0.6, 0.6, -0.3)]


def _weights_available() -> bool:
    try:
        from ur5_block_sorter.detector import DEFAULT_WEIGHTS
    except Exception:
        return False
    return DEFAULT_WEIGHTS.exists()


class FakeCamera:
    """Publishes /clock (its own simulated time, from 1e6 s on) and the current image/cloud
    messages at 20 Hz of wall time, stamped with that clock, from a plain thread; and, once
    set (`info`), a CameraInfo before each image."""

    def __init__(self, rospy) -> None:
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import CameraInfo, Image, PointCloud2
        self.rospy = rospy
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.image_pub = rospy.Publisher(IMAGE_TOPIC, Image, queue_size=1)
        self.cloud_pub = rospy.Publisher(CLOUD_TOPIC, PointCloud2, queue_size=1)
        self.info_pub = rospy.Publisher(INFO_TOPIC, CameraInfo, queue_size=1)
        self.Clock = Clock
        self.t = 1.0e6
        self.image = None
        self.cloud = None
        self.info = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.t += 0.05
            stamp = self.rospy.Time.from_sec(self.t)
            self.clock_pub.publish(self.Clock(clock=stamp))
            if self.info is not None:
                self.info.header.stamp = stamp
                self.info_pub.publish(self.info)
            if self.image is not None and self.cloud is not None:
                self.image.header.stamp = stamp
                self.cloud.header.stamp = stamp
                self.image_pub.publish(self.image)
                self.cloud_pub.publish(self.cloud)
            time.sleep(0.05)

    def show(self, image, cloud) -> None:
        self.image, self.cloud = image, cloud

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)


def image_msg(rgb: np.ndarray):
    from sensor_msgs.msg import Image
    msg = Image()
    msg.height, msg.width = rgb.shape[:2]
    msg.encoding, msg.step = "rgb8", rgb.shape[1] * 3
    msg.data = np.ascontiguousarray(rgb).tobytes()
    return msg


def cloud_msg(points: np.ndarray, fields=("x", "y", "z"), organised: bool = True):
    from sensor_msgs.msg import PointCloud2, PointField
    h, w = points.shape[:2]
    msg = PointCloud2()
    msg.header.frame_id = "zed_left_camera_optical_frame"
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate(fields)]
    msg.point_step = 4 * len(fields)
    data = np.zeros((h, w, len(fields)), np.float32)
    data[..., :min(3, len(fields))] = points[..., :min(3, len(fields))]
    msg.height, msg.width = (h, w) if organised else (1, h * w)
    msg.row_step = msg.point_step * msg.width
    msg.is_bigendian, msg.is_dense = False, False
    msg.data = data.tobytes()
    return msg


@pytest.fixture(scope="module")
def camera_and_node(ros_master, rospy_node, tmp_path_factory):
    rosgraph.Master("/pytest_vision", master_uri=ros_master.uri).setParam("/use_sim_time", True)
    from ur5_block_sorter.testing.ros_harness import NodeProcess
    camera = FakeCamera(rospy_node)
    log_dir = tmp_path_factory.mktemp("vision_node_logs")
    # Its own node name, so that its private parameters (kept by the master) reach no other test.
    node = NodeProcess(python_node(script("vision_node"), f"__name:={NODE_NAME[1:]}",
                                   f"_image_topic:={IMAGE_TOPIC}", f"_camera_info_topic:={INFO_TOPIC}",
                                   f"_cloud_topic:={CLOUD_TOPIC}", "_timeout_s:=1.5",
                                   f"_debug_dir:={log_dir / 'debug'}"),
                       ros_master.env, log_dir / "vision_node.log", name="vision_node").start()
    try:
        node.wait_for_service("/vision", 120)
        yield camera, node, log_dir
    finally:
        node.stop()
        camera.stop()
        rosgraph.Master("/pytest_vision", master_uri=ros_master.uri).setParam("/use_sim_time", False)


def _call(rospy):
    from ur5_block_sorter.srv import GetBlocks
    return rospy.ServiceProxy("/vision", GetBlocks)()


@pytest.fixture(scope="module")
def good_frame():
    frame = render(BLOCKS, noise_sigma_m=0.002, rng=np.random.default_rng(7))
    return frame


def test_call_without_frames_fails_naming_both_topics(rospy_node, camera_and_node):
    camera, _, _ = camera_and_node
    camera.show(None, None)
    with pytest.raises(rospy_node.ServiceException) as info:
        _call(rospy_node)
    text = str(info.value)
    assert f"no camera image on {IMAGE_TOPIC}" in text and f"no point cloud on {CLOUD_TOPIC}" in text
    assert "stamped after the request" in text


def test_cloud_without_xyz_fields_fails_and_says_so(rospy_node, camera_and_node, good_frame):
    camera, _, _ = camera_and_node
    camera.show(image_msg(good_frame.rgb), cloud_msg(good_frame.points_cam, fields=("rgb",)))
    with pytest.raises(rospy_node.ServiceException, match=r"no field\(s\) x, y, z"):
        _call(rospy_node)


def test_unorganised_cloud_fails_and_says_so(rospy_node, camera_and_node, good_frame):
    camera, _, _ = camera_and_node
    camera.show(image_msg(good_frame.rgb), cloud_msg(good_frame.points_cam, organised=False))
    with pytest.raises(rospy_node.ServiceException, match="not organised"):
        _call(rospy_node)


def test_cloud_of_another_size_than_the_image_fails(rospy_node, camera_and_node, good_frame):
    camera, _, _ = camera_and_node
    camera.show(image_msg(good_frame.rgb[:, :640]), cloud_msg(good_frame.points_cam))
    with pytest.raises(rospy_node.ServiceException, match="1280x720 but the image is 640x720"):
        _call(rospy_node)


def test_node_keeps_serving_a_good_frame_after_bad_calls(rospy_node, camera_and_node, good_frame):
    camera, node, log_dir = camera_and_node
    camera.show(image_msg(good_frame.rgb), cloud_msg(good_frame.points_cam))
    assert node.running(), node.log()
    if not _weights_available():
        with pytest.raises(rospy_node.ServiceException, match="detector not available"):
            _call(rospy_node)
        return
    res = _call(rospy_node)
    assert not res.finished
    assert res.n_blocks == len(res.poses) == len(res.blocks_id)
    for pose, name in zip(res.poses, res.blocks_id):
        d = [np.hypot(pose.position.x - b.x_m, pose.position.y - b.y_m) for b in BLOCKS]
        assert min(d) < 0.005 and name == BLOCKS[int(np.argmin(d))].class_name
    # after the report's fields: each block's possible classes (its own first) and every object
    assert [list(c.names)[0] for c in res.possible_classes] == list(res.blocks_id)
    assert len(res.objects) == len(res.object_radii_m) >= len(BLOCKS)
    for b in BLOCKS:
        d = [np.hypot(o.x - b.x_m, o.y - b.y_m) for o in res.objects]
        k = int(np.argmin(d))
        assert d[k] < 0.5 * res.object_radii_m[k] and 0.01 < res.object_radii_m[k] < 0.09   # its circle holds it
    # per object why it was not returned: nothing for the objects that are the returned blocks
    assert len(res.object_notes) == len(res.objects)
    for pose in res.poses:
        k = int(np.argmin([np.hypot(o.x - pose.position.x, o.y - pose.position.y) for o in res.objects]))
        assert res.object_notes[k] == ""
    deadline = time.monotonic() + 20.0  # the debug pictures are drawn after the answer
    while not any(p.name.endswith("_slice.png") for p in (log_dir / "debug").iterdir()):
        assert time.monotonic() < deadline, "no slice plot saved in ~debug_dir"
        time.sleep(0.2)


def _camera_subscribers(master_uri: str) -> set[str]:
    _, subscribers, _ = rosgraph.Master("/pytest_vision", master_uri=master_uri).getSystemState()
    return {node for topic, nodes in subscribers if topic in (IMAGE_TOPIC, CLOUD_TOPIC) for node in nodes}


def test_node_listens_to_the_camera_only_while_a_request_waits(ros_master, rospy_node, camera_and_node, good_frame):
    # Lazy by default: between requests the camera (the simulation) has no one to render for.
    camera, _, _ = camera_and_node
    camera.show(image_msg(good_frame.rgb), cloud_msg(good_frame.points_cam, fields=("rgb",)))
    assert "/vision_node_fed_by_test" not in _camera_subscribers(ros_master.uri)
    seen: set[str] = set()
    connected = threading.Event()
    stop = threading.Event()

    def watch() -> None:
        # The camera's own publishers tell at once when the node connects to them (its frames
        # come only that way); the master's list, some ms behind, can miss a short call.
        for k in itertools.count():
            if stop.is_set():
                break
            if camera.image_pub.get_num_connections() or camera.cloud_pub.get_num_connections():
                connected.set()
            if k % 10 == 0:
                seen.update(_camera_subscribers(ros_master.uri))
            time.sleep(0.002)
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        with pytest.raises(rospy_node.ServiceException):  # the rgb-only cloud keeps the call short
            _call(rospy_node)
    finally:
        stop.set()
        watcher.join(timeout=2)
    assert connected.is_set() or "/vision_node_fed_by_test" in seen
    # The node unsubscribes in a thread after the answer (the caller need not wait on the
    # master's unregistering), so the subscription goes away soon after the call, not at once.
    deadline = time.monotonic() + 10.0
    while "/vision_node_fed_by_test" in _camera_subscribers(ros_master.uri):
        assert time.monotonic() < deadline, "vision_node still listens to the camera 10 s after the call"
        time.sleep(0.05)


def test_rosservice_call_from_the_shell_reports_the_failure(ros_master, camera_and_node):
    camera, _, _ = camera_and_node
    camera.show(None, None)
    out = rosservice_call("/vision", "", ros_master.env, timeout_s=60)
    assert out.returncode != 0
    assert "no camera image" in (out.stdout + out.stderr)


def _check_blocks(res) -> None:
    assert not res.finished and res.n_blocks == len(BLOCKS)
    for pose, name in zip(res.poses, res.blocks_id):
        d = [np.hypot(pose.position.x - b.x_m, pose.position.y - b.y_m) for b in BLOCKS]
        assert min(d) < 0.005 and name == BLOCKS[int(np.argmin(d))].class_name


def test_without_camera_info_specs_zed_intrinsics_are_assumed_and_said_once(ros_master, rospy_node,
                                                                            camera_and_node, good_frame):
    if not _weights_available():
        pytest.skip("no detector weights: a call fails before the intrinsics are chosen")
    camera, node, _ = camera_and_node
    assert camera.info is None      # the camera of this module sends none until the tests below
    camera.show(image_msg(good_frame.rgb), cloud_msg(good_frame.points_cam))
    watch = RosoutWatch(rospy_node, NODE_NAME, ros_master.uri).wait_connected()
    try:
        for _ in range(2):
            _check_blocks(_call(rospy_node))
        assert watch.wait_for("intrinsics SPEC's ZED (assumed)") is not None
    finally:
        watch.close()
    # stderr (the warning's) is not buffered: the log file holds every one said so far
    assert node.log(10 ** 7).count(ASSUMED) == 1, node.log()


def _show_with_info(camera, frame, info) -> None:
    camera.info = info
    camera.show(image_msg(frame.rgb), cloud_msg(frame.points_cam))
    time.sleep(0.3)   # a few of the camera's ticks: the node holds this camera_info, not the last


def test_a_camera_info_of_another_size_fails_the_call_naming_field_value_and_expected(rospy_node, camera_and_node,
                                                                                     good_frame):
    from ur5_block_sorter.ros.messages import camera_info
    if not _weights_available():
        pytest.skip("no detector weights: a call fails before the intrinsics are chosen")
    camera, node, _ = camera_and_node
    _show_with_info(camera, good_frame, camera_info(Intrinsics.zed_left(640, 360), rospy_node.Time(0)))
    with pytest.raises(rospy_node.ServiceException) as info:
        _call(rospy_node)
    assert (f"bad camera data: camera_info on {INFO_TOPIC} width is 640 px, expected the image's 1280 px"
            in str(info.value)), str(info.value)
    assert node.running(), node.log()


def test_an_unusable_camera_info_fails_the_call_and_says_why(rospy_node, camera_and_node, good_frame):
    from ur5_block_sorter.ros.messages import camera_info
    if not _weights_available():
        pytest.skip("no detector weights: a call fails before the intrinsics are chosen")
    camera, _, _ = camera_and_node
    uncalibrated = camera_info(Intrinsics.zed_left(1280, 720), rospy_node.Time(0))
    uncalibrated.K = [0.0] * 9
    _show_with_info(camera, good_frame, uncalibrated)
    with pytest.raises(rospy_node.ServiceException,
                       match=f"camera_info on {INFO_TOPIC} refused: K is all zeros .the camera is not calibrated"):
        _call(rospy_node)


def test_a_camera_info_of_the_images_size_is_used(ros_master, rospy_node, camera_and_node, good_frame):
    from ur5_block_sorter.ros.messages import camera_info
    if not _weights_available():
        pytest.skip("no detector weights: a call fails before the intrinsics are chosen")
    camera, _, _ = camera_and_node
    own = good_frame.intrinsics   # the synthetic camera's: cx = W/2, not SPEC's W/2 - 1/2
    assert own != Intrinsics.zed_left(1280, 720)
    watch = RosoutWatch(rospy_node, NODE_NAME, ros_master.uri).wait_connected()
    try:
        _show_with_info(camera, good_frame, camera_info(own, rospy_node.Time(0)))
        _check_blocks(_call(rospy_node))
        used = watch.wait_for(f"intrinsics from camera_info on {INFO_TOPIC}: ")
        assert used is not None and used.msg.endswith(f"1280 x 720, fx {own.fx:.2f}, fy {own.fy:.2f}, "
                                                      f"cx 640.00, cy 360.00 px"), used
        assert watch.wait_for(f"; intrinsics from camera_info on {INFO_TOPIC}") is not None
    finally:
        watch.close()


@pytest.mark.parametrize("param, reason", [
    ("_method:=bogus", "~method = 'bogus' is not allowed; allowed: fit | report"),
    # a request would wait for its frames this long, holding the node
    ("_timeout_s:=1000000000", "~timeout_s = 1000000000 is not allowed; allowed: 0 < seconds <= 60"),
    ("_confidence_threshold:=2", "~confidence_threshold = 2 is not allowed; allowed: a number 0 .. 1"),
])
def test_a_bad_parameter_stops_the_node_with_the_reason(ros_master, tmp_path, param, reason):
    from ur5_block_sorter.testing.ros_harness import NodeProcess
    node = NodeProcess(python_node(script("vision_node"), "__name:=vision_node_bad_param", param),
                       ros_master.env, tmp_path / "bad.log", name="vision_node_bad").start()
    try:
        deadline = time.monotonic() + 60
        while node.running():
            assert time.monotonic() < deadline, f"vision_node kept running with {param}"
            time.sleep(0.2)
        assert node.returncode == 1          # ros.node_start.START_FAILED_EXIT
        assert reason in node.log()
    finally:
        node.stop()


# --- vision/strip: the same node, frames and checks; the strip rendered by the simulation ---

def _call_strip(rospy):
    from ur5_block_sorter.srv import GetStrip
    return rospy.ServiceProxy("/vision/strip", GetStrip)()


@pytest.fixture(scope="module")
def strip_frame():
    from strip_scene import render_strip_scene
    return render_strip_scene(0.002)


def test_strip_call_without_frames_fails_naming_both_topics(rospy_node, camera_and_node):
    camera, _, _ = camera_and_node
    camera.show(None, None)
    with pytest.raises(rospy_node.ServiceException) as info:
        _call_strip(rospy_node)
    assert f"no camera image on {IMAGE_TOPIC}" in str(info.value) and "stamped after the request" in str(info.value)


def test_strip_call_on_a_cloud_without_the_strip_fails_saying_so(rospy_node, camera_and_node, good_frame):
    if not _weights_available():
        pytest.skip("no detector weights: a call fails before the strip is read")
    from ur5_block_sorter.ros.messages import camera_info
    camera, node, _ = camera_and_node
    camera.info = camera_info(good_frame.intrinsics, rospy_node.Time(0))
    camera.show(image_msg(good_frame.rgb), cloud_msg(np.full_like(good_frame.points_cam, np.nan)))
    time.sleep(0.3)   # the node holds this camera_info, not an earlier test's
    with pytest.raises(rospy_node.ServiceException, match="too little of the strip"):
        _call_strip(rospy_node)
    assert node.running(), node.log()


def test_strip_service_answers_every_slot_from_a_rendered_frame(rospy_node, camera_and_node, strip_frame):
    from strip_scene import BETWEEN, MOVED, MOVED_DX_M
    from ur5_block_sorter import block_classes, world
    from ur5_block_sorter.frames import quaternion_to_yaw
    from ur5_block_sorter.ros.messages import camera_info
    camera, node, _ = camera_and_node
    frame, truth = strip_frame
    _show_with_info(camera, frame, camera_info(frame.intrinsics, rospy_node.Time(0)))
    if not _weights_available():
        with pytest.raises(rospy_node.ServiceException, match="detector not available"):
            _call_strip(rospy_node)
        return
    res = _call_strip(rospy_node)
    assert [s.expected_class for s in res.slots] == list(block_classes.CLASS_NAMES)
    for slot in res.slots:
        if slot.expected_class == BETWEEN:
            assert not slot.occupied
            continue
        b = slot.block
        assert slot.occupied and b.class_name == slot.expected_class and b.possible_classes[0] == b.class_name
        _, position, yaw = next(t for t in truth if t[0] == b.class_name)
        assert np.hypot(b.pose.position.x - position[0], b.pose.position.y - position[1]) < 0.004
        cls = block_classes.block_class(b.class_name)
        assert b.pose.position.z == pytest.approx(world.STRIP_TOP_Z_M + cls.height_m / 2)
        o = b.pose.orientation
        assert np.degrees(block_classes.yaw_error_rad(quaternion_to_yaw(o.x, o.y, o.z, o.w), yaw,
                                                      cls.yaw_symmetry_rad)) < 3.0
        assert b.offset_m == pytest.approx(MOVED_DX_M if b.class_name == MOVED else 0.0, abs=0.004)
    assert [b.class_name for b in res.off_slot] == [BETWEEN]
    assert node.running(), node.log()
