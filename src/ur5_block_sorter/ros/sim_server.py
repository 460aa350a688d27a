"""The simulation node's server (scripts/sim_node is its wiring): the PyBullet world on the ROS
graph of SPEC.md, its topics, sim/ services (names: ros.names) and main loop. Its decisions
about time (rest, camera frames, pacing) are sim.pacing's, tested with fake clocks; its
messages ros.messages'.

A block that leaves the table is logged (a warning naming it, its class and where it is) and
stays in sim/ground_truth with its state. A broken physics state (SimWorld.broken_reason) is
logged once as an error and stops the simulation where it is: no step, no clock, joint states
or camera frames (nothing made up), commands and pushes refused, sim/ground_truth answering
with the reason; sim/reset starts a new scene in a rebuilt world. It never resets by itself."""
from __future__ import annotations

import queue
import threading
import time
import warnings


import numpy as np
import rospy
from geometry_msgs.msg import Point, Pose, Quaternion
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState, PointCloud2, PointField
from std_msgs.msg import Float64MultiArray

from tf2_msgs.msg import TFMessage
from trajectory_msgs.msg import JointTrajectory

from ur5_block_sorter import block_pose, frames
from ur5_block_sorter.motion.joint_state import JOINT_NAMES
from ur5_block_sorter.ros import names
from ur5_block_sorter.params import read_all
from ur5_block_sorter.ros.node_params import SIM_PARAMS
from ur5_block_sorter.ros.messages import (CAMERA_FRAME_ID, WORLD_FRAME_ID, camera_info, transform_stamped,
                                           world_t_camera)
from ur5_block_sorter.ros.array_msgs import array_cloud, array_image
from ur5_block_sorter.sim import CommandError, SimConfig, SimWorld
from ur5_block_sorter.sim.pacing import CameraSchedule, Pacer, RestTracker
from ur5_block_sorter.sim.trajectory import MAX_POINTS as MAX_TRAJECTORY_POINTS, make_trajectory
from ur5_block_sorter.ros.cloud_layout import CLOUD_FIELDS, CLOUD_POINT_STEP
from ur5_block_sorter.srv import (SimGroundTruth, SimGroundTruthResponse, SimPushBlock,
                                  SimPushBlockResponse, SimReset, SimResetResponse)

REPORT_EVERY_S = 30.0          # s of sim time between the node's timing reports in its log
STILL_SPEED = 0.02             # rad/s (and m/s for the fingers): below this a joint stands still
BROKEN_IDLE_S = 0.01           # wall s between two looks at the services while the world is broken


def parse_classes(value) -> list[str] | None:
    """~classes as a list, a comma/space separated string, or empty/None (random)."""
    if value is None or value == "" or value == []:
        return None
    if isinstance(value, str):
        items = [s for s in value.replace(",", " ").replace("[", " ").replace("]", " ").split() if s]
    else:
        items = [str(s) for s in value]
    return items or None


def keep_clear_rectangles(values_m) -> list[tuple[float, float, float, float]]:
    """SimReset.keep_clear_xy_m (flat, 4 values a rectangle: x_min y_min x_max y_max, world
    metres) as 4-tuples for SimWorld.reset, which checks each rectangle. ValueError naming the
    field, its length and what is allowed when the length is not a multiple of 4."""
    flat = [float(v) for v in values_m]
    if len(flat) % 4:
        raise ValueError(f"keep_clear_xy_m: a length of {len(flat)} is not allowed; allowed: a multiple of 4 "
                         "(x_min y_min x_max y_max per rectangle, metres; empty: none)")
    return [tuple(flat[i:i + 4]) for i in range(0, len(flat), 4)]


def design_scene(name_or_path: str, distractors: int, seed: int) -> tuple[list[str], tuple[float, float, float, float]]:
    """The classes of a scene to build a design in (its bill of materials and the distractors,
    design.bill.scene_classes) and its site to keep clear; ValueError naming ~design for a design
    the loader refuses."""
    from ur5_block_sorter.design import DesignError, design_path, load_design, site_rectangle_m
    from ur5_block_sorter.design.bill import scene_classes
    try:
        design = load_design(design_path(name_or_path))
    except DesignError as exc:
        raise ValueError(f"~design: {exc}") from None
    return scene_classes(design, distractors, seed), site_rectangle_m(design)


class NewListeners(rospy.SubscribeListener):
    """Counts the subscribers that connect to a publisher (rospy calls peer_subscribe from its
    connection threads)."""

    def __init__(self) -> None:
        super().__init__()
        self._lock = threading.Lock()
        self._count = 0

    @property
    def count(self) -> int:
        return self._count

    def peer_subscribe(self, topic_name, topic_publish, peer_publish) -> None:
        with self._lock:
            self._count += 1


class SimNode:
    """The simulation on the graph (rospy must be initialised); its private parameters are
    ros.node_params.SIM_PARAMS (docs/nodes.md). A bad parameter raises ValueError."""

    def __init__(self) -> None:
        p = read_all(SIM_PARAMS, rospy.get_param)     # checked before any work (ros.node_params)
        self.seed, self.blocks = p["seed"], p["blocks"]
        self.classes = parse_classes(p["classes"])
        self.poses = p["poses"]
        try:
            self.keep_clear = keep_clear_rectangles(p["keep_clear_xy_m"] or [])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"~keep_clear_xy_m: {exc}") from None
        if p["design"]:
            self.classes, site = design_scene(p["design"], p["distractors"], self.seed)
            self.keep_clear = self.keep_clear + [site]
        self.realtime = p["realtime"]
        # A frame costs the loop ~70 ms of wall time (render, cloud, serialization): at a
        # real-time factor of 30 a 1 Hz camera would take most of it, and a listener that waits
        # for one frame (the vision node) would receive three or four while its first is on
        # the way. Frames at the camera rate come at most this often in wall time.
        self.camera = CameraSchedule(period_s=1.0 / p["camera_rate"], min_wall_s=1.0 / p["camera_max_wall_hz"])
        self.rest = RestTracker()
        self.rest_realtime = p["rest_realtime"]
        # At rest the next frame is rendered ahead, once (not sent): the robot rests when it
        # waits for vision, and a request then gets a frame of the unchanged scene with fresh
        # noise in ~15 ms instead of a 50-100 ms render (the render cache re-renders whatever
        # moved since).
        self.prepare_at_rest = p["prepare_frame_at_rest"]
        self._prepared_this_rest = False
        cfg = SimConfig(image_width=p["image_width"], image_height=p["image_height"],
                        depth_noise_sigma_m=p["noise"], renderer=p["renderer"],
                        block_meshes=p["block_meshes"] or None, block_mesh_cache=p["block_mesh_cache"] or None)
        self.world = SimWorld(cfg)
        # the robot model it loads, for RViz's RobotModel and other robot tools (TF gives the links)
        if self.world.arm is not None:
            rospy.set_param(names.ROBOT_DESCRIPTION, self.world.arm.urdf_path.read_text())
        self.world.reset(self.seed, self.blocks, self.classes, self.poses, keep_clear=self.keep_clear)
        self.broken: str | None = None   # why the physics broke, until sim/reset
        self.publish_period = 1.0 / p["publish_rate"]
        self.tf_period = 1.0 / p["tf_rate"]
        if self.world.renderer.reason:
            rospy.logwarn("sim_node: EGL renderer unavailable (%s); using the slower tiny renderer",
                          self.world.renderer.reason)
        rospy.loginfo("sim_node: %d blocks (seed %d), renderer %s, %dx%d, noise %.4f m, camera %.2f Hz, "
                      "%s", self.world.n_blocks, self.seed, self.world.renderer_name, cfg.image_width,
                      cfg.image_height, cfg.depth_noise_sigma_m, 1.0 / self.camera.period_s,
                      "real time" if self.realtime else
                      "as fast as possible, real time at rest" if self.rest_realtime else "as fast as possible")
        self._jobs: "queue.Queue[tuple]" = queue.Queue()
        # New listeners of the image and of the cloud, counted as they connect (a count of
        # connections misses a listener that comes back before its last connection is closed)
        self._image_listeners, self._cloud_listeners = NewListeners(), NewListeners()
        self._clock_msg = Clock()
        self._js_msg = JointState(name=list(JOINT_NAMES), effort=[0.0] * len(JOINT_NAMES))
        # Small, frequent messages are written synchronously (queue_size=None): no hand-off
        # to a writer thread per message, which costs more than the write itself here.
        with warnings.catch_warnings():   # rospy warns about queue_size=None, which is meant
            warnings.simplefilter("ignore", SyntaxWarning)
            self.clock_pub = rospy.Publisher(names.CLOCK, Clock, queue_size=None)
            self.joint_pub = rospy.Publisher(names.JOINT_STATES, JointState, queue_size=None)
        self.image_pub = rospy.Publisher(names.CAMERA_IMAGE, Image, queue_size=1,
                                         subscriber_listener=self._image_listeners)
        self.cloud_pub = rospy.Publisher(names.POINT_CLOUD, PointCloud2,
                                         subscriber_listener=self._cloud_listeners,
                                         queue_size=1)
        self.info_pub = rospy.Publisher(names.CAMERA_INFO, CameraInfo, queue_size=1)
        self.tf_pub = rospy.Publisher(names.TF, TFMessage, queue_size=10)
        self.tf_static_pub = rospy.Publisher(names.TF_STATIC, TFMessage, queue_size=1, latch=True)
        self._publish_static_frames()
        rospy.Subscriber(names.JOINT_COMMAND, Float64MultiArray, self._on_command, queue_size=10)
        rospy.Subscriber(names.JOINT_TRAJECTORY, JointTrajectory, self._on_trajectory, queue_size=10)
        rospy.Service(names.SIM_GROUND_TRUTH, SimGroundTruth, self._srv_ground_truth)
        rospy.Service(names.SIM_PUSH_BLOCK, SimPushBlock, self._srv_push_block)
        rospy.Service(names.SIM_RESET, SimReset, self._srv_reset)

    # --- callbacks (other threads): validate, then queue for the main loop -------------------
    def _in_loop(self, fn, timeout_s: float = 30.0):
        done = threading.Event()
        box: dict = {}

        def job() -> None:
            try:
                box["value"] = fn()
            except Exception as exc:  # reported to the caller, never kills the loop
                box["error"] = exc
            done.set()
        self._jobs.put(job)
        if not done.wait(timeout_s):
            raise RuntimeError("simulation loop did not answer in time")
        if "error" in box:
            raise box["error"]
        return box.get("value")

    def _on_command(self, msg: Float64MultiArray) -> None:
        if self.broken is not None:
            rospy.logwarn_throttle(5.0, "sim_node: refused command: the simulation is broken (%s)",
                                   self.broken)
            return
        values = list(msg.data)
        if len(values) != 8:
            rospy.logwarn("sim_node: refused command: expected 8 values (6 arm joints + 2 fingers), got %d",
                          len(values))
            return
        try:
            target = self.world.arm.validate(values[:6], values[6:])   # pure numpy, thread-safe
        except CommandError as exc:
            rospy.logwarn("sim_node: refused command: %s", exc)
            return
        self._jobs.put(lambda: self._command(target))

    def _on_trajectory(self, msg) -> None:
        """A trajectory_msgs/JointTrajectory: its points, reordered from its joint names to
        JOINT_NAMES, followed from when the main loop takes it (the arm starts from its present
        target). Refused, with a warning saying why, when the simulation is broken, a joint is
        missing or a point is bad (sim.trajectory)."""
        if self.broken is not None:
            rospy.logwarn_throttle(5.0, "sim_node: refused trajectory: the simulation is broken (%s)", self.broken)
            return
        names_in = list(msg.joint_names)
        missing = [n for n in JOINT_NAMES if n not in names_in]
        if missing:
            rospy.logwarn("sim_node: refused trajectory: joint_names lack %s", missing)
            return
        order = [names_in.index(n) for n in JOINT_NAMES]
        try:
            if len(msg.points) > MAX_TRAJECTORY_POINTS:
                raise ValueError(f"{len(msg.points)} points is out of range: allowed 1 .. {MAX_TRAJECTORY_POINTS}")
            if any(len(p.positions) != len(names_in) for p in msg.points):
                raise ValueError(f"a point does not have {len(names_in)} positions (one per joint name)")
            positions = np.array([[p.positions[i] for i in order] for p in msg.points], dtype=float).reshape(-1, 8)
            times = np.array([p.time_from_start.to_sec() for p in msg.points], dtype=float)
            # checked here, in this thread, before the loop takes it (pure numpy)
            make_trajectory(np.zeros(8), positions, times,
                            lambda row: self.world.arm.validate(row[:6], row[6:]))
        except ValueError as exc:
            rospy.logwarn("sim_node: refused trajectory: %s", exc)
            return
        self._jobs.put(lambda: self._follow(positions, times))

    def _follow(self, positions: np.ndarray, times: np.ndarray) -> None:
        """Main loop: the arm follows the trajectory from now on; the full publishing rate is back."""
        self.world.set_arm_trajectory(positions, times)
        self.rest.command(self.world.time_s)

    def _command(self, target: np.ndarray) -> None:
        """Main loop: the arm follows a new set-point; the full publishing rate is back."""
        self.world.set_arm_command(target[:6], target[6:])
        self.rest.command(self.world.time_s)

    def _srv_reset(self, req) -> SimResetResponse:
        seed = None if req.seed < 0 else int(req.seed)
        classes = list(req.classes) or None
        try:
            poses = block_pose.check_poses(req.poses or self.poses)   # before anything changes
        except ValueError as exc:
            rospy.logwarn("sim_node: %s refused: %s", rospy.resolve_name(names.SIM_RESET), exc)
            return SimResetResponse(ok=False, message=f"{exc} (or empty: the node's ~poses)")
        try:
            keep_clear = keep_clear_rectangles(req.keep_clear_xy_m)
        except ValueError as exc:
            rospy.logwarn("sim_node: %s refused: %s", rospy.resolve_name(names.SIM_RESET), exc)
            return SimResetResponse(ok=False, message=str(exc))

        def do():
            # rebuilds a broken world; bad rectangles are refused before anything changes
            states = self.world.reset(seed, int(req.n_blocks), classes, poses, keep_clear)
            if self.broken is not None:
                rospy.loginfo("sim_node: the world broken earlier (%s) was rebuilt for the new scene",
                              self.broken)
                self.broken = None
            self.camera.reset(self.world.time_s)
            if self.prepare_at_rest:
                # The new scene lies still (the world's reset lets it settle): its view is
                # rendered before the answer, as a streaming camera would already have it.
                self.world.prepare_render()
            return states
        try:
            states = self._in_loop(do)
        except ValueError as exc:
            rospy.logwarn("sim_node: %s refused: %s", rospy.resolve_name(names.SIM_RESET), exc)
            return SimResetResponse(ok=False, message=str(exc))
        msg = f"{len(states)} blocks ({poses}): {', '.join(f'{s.class_name} on its {s.face}' for s in states)}"
        rospy.loginfo("sim_node: reset (seed %s): %s", seed, msg)
        return SimResetResponse(ok=True, message=msg)

    def _srv_ground_truth(self, _req) -> SimGroundTruthResponse:
        states, grasped, stamp, broken, knocks = self._in_loop(
            lambda: (self.world.ground_truth(), self.world.grasped_block(), self.world.time_s, self.broken,
                     self.world.knocks))
        poses = [Pose(Point(*map(float, s.position_m)), Quaternion(*map(float, s.orientation_xyzw)))
                 for s in states]
        return SimGroundTruthResponse(class_names=[s.class_name for s in states], poses=poses,
                                      tilt_rad=[float(s.tilt_rad) for s in states],
                                      grasped_index=-1 if grasped is None else grasped, stamp=stamp,
                                      states=[s.state for s in states], broken_reason=broken or "",
                                      knocks=[k.describe() for k in knocks], faces=[s.face for s in states])

    def _srv_push_block(self, req) -> SimPushBlockResponse:
        mode = req.mode or "velocity"
        try:
            if self.broken is not None:
                raise ValueError(f"the simulation is broken ({self.broken}); sim/reset starts a new scene")
            if mode == "velocity":
                v = (req.velocity.x, req.velocity.y, req.velocity.z)
                self._in_loop(lambda: self.world.push_block(int(req.index), v))
            elif mode == "place":
                if self._in_loop(lambda: self.world.place_block(int(req.index), req.x, req.y, req.yaw)):
                    mode = "place, taken out of the gripper"
            else:
                shown = repr(mode) if len(mode) <= 40 else f"{mode[:40]!r}... ({len(mode)} characters)"
                raise ValueError(f"mode must be 'velocity' or 'place', got {shown}")
        except ValueError as exc:
            rospy.logwarn("sim_node: %s refused: %s", rospy.resolve_name(names.SIM_PUSH_BLOCK), exc)
            return SimPushBlockResponse(ok=False, message=str(exc))
        return SimPushBlockResponse(ok=True, message=f"block {req.index} {mode}")

    # --- the main loop ------------------------------------------------------------------------
    def _publish_static_frames(self) -> None:
        """/tf_static (latched): world -> the camera's optical frame (SPEC.md's R, t) and
        world -> the robot's base_link (frames.WORLD_T_BASE)."""
        stamp = rospy.Time.from_sec(self.world.time_s)
        self.tf_static_pub.publish(TFMessage(transforms=[
            transform_stamped(WORLD_FRAME_ID, CAMERA_FRAME_ID, world_t_camera(), stamp),
            transform_stamped(WORLD_FRAME_ID, self.world.arm.base_link_name, frames.WORLD_T_BASE, stamp)]))

    def _publish_links(self, stamp: rospy.Time) -> None:
        """/tf: every joint's parent link -> child link, when someone listens (a query of
        every link's pose each time: not paid for nothing)."""
        if self.tf_pub.get_num_connections() == 0:
            return
        self.tf_pub.publish(TFMessage(transforms=[
            transform_stamped(parent, child, t, stamp) for parent, child, t in self.world.arm.link_transforms()]))

    def _publish_state(self, stamp: rospy.Time) -> None:
        self._clock_msg.clock = stamp
        self.clock_pub.publish(self._clock_msg)
        q, v = self.world.arm.positions_velocities()
        js = self._js_msg
        js.header.stamp = stamp
        js.position = q.tolist()
        js.velocity = v.tolist()
        self.joint_pub.publish(js)

    def _camera_due(self) -> bool:
        """A frame is due (sim.pacing.CameraSchedule: at the camera rate, once per rest, and at
        once for a new listener of both the image and the cloud)."""
        counts = (self._image_listeners.count, self._cloud_listeners.count)
        return self.camera.due(counts, self._at_rest(), self.world.time_s, time.perf_counter())

    def _update_still(self) -> None:
        """Once per physics step: does the arm (set-point at its target, joint and finger speeds
        below STILL_SPEED) stand still?"""
        still = not self.world.arm_moving() and \
            float(np.abs(self.world.arm.positions_velocities()[1]).max()) < STILL_SPEED
        if not still:
            self.camera.moved()
            self._prepared_this_rest = False   # once per rest
        self.rest.update(still, self.world.time_s)

    def _at_rest(self) -> bool:
        return self.rest.at_rest(self.world.time_s)

    def _publish_frame(self) -> None:
        if self.image_pub.get_num_connections() + self.cloud_pub.get_num_connections() == 0:
            self.camera.skipped(self.world.time_s)
            if self.info_pub.get_num_connections():
                # As a ZED driver does, camera_info goes to its own subscribers at the camera's
                # rate; the intrinsics need no rendered frame.
                self.info_pub.publish(camera_info(self.world.intrinsics, rospy.Time.from_sec(self.world.time_s)))
            return
        frame = self.world.capture(segmentation=False)
        self.camera.sent(frame.stamp_s, time.perf_counter())
        stamp = rospy.Time.from_sec(frame.stamp_s)
        h, w, _ = frame.rgb.shape
        # The Array* messages write the arrays straight into the serialized message (standard
        # types on the wire; ros.array_msgs), some 40 ms less of this loop per 1280 x 720 frame.
        img = array_image(frame.rgb, height=h, width=w, encoding="rgb8", is_bigendian=0, step=3 * w)
        img.header.stamp = stamp
        img.header.frame_id = CAMERA_FRAME_ID
        self.image_pub.publish(img)
        cloud = array_cloud(frame.cloud_xyzrgb, height=h, width=w, is_bigendian=False,
                            point_step=CLOUD_POINT_STEP, row_step=CLOUD_POINT_STEP * w, is_dense=False,
                            fields=[PointField(name=n, offset=o, datatype=PointField.FLOAT32, count=1)
                                    for n, o in CLOUD_FIELDS])
        cloud.header.stamp = stamp
        cloud.header.frame_id = CAMERA_FRAME_ID
        self.cloud_pub.publish(cloud)
        self.info_pub.publish(camera_info(self.world.intrinsics, stamp))

    def _run_jobs(self) -> None:
        """The services' and commands' work queued for the main loop."""
        while True:
            try:
                job = self._jobs.get_nowait()
            except queue.Empty:
                return
            job()

    def _world_broke(self) -> bool:
        """Is the physics broken now? Said once, at error level: the episode cannot go on (a
        scene reset here would hide that, and undo every block the client had placed)."""
        reason = self.world.broken_reason()
        if reason is not None:
            self.broken = reason
            rospy.logerr("sim_node: the physics is broken: %s; the simulation stops here (no clock, joint "
                         "states or frames) until %s starts a new scene", reason,
                         rospy.resolve_name(names.SIM_RESET))
        return reason is not None

    def _report_block_news(self) -> None:
        """A warning for each block that left the table, was lost past the floor or came back."""
        for news in self.world.take_block_news():
            rospy.logwarn("sim_node: %s; it stays in the scene (%s reports it)", news.describe(),
                          rospy.resolve_name(names.SIM_GROUND_TRUTH))

    def spin(self) -> None:
        wall0, sim0 = time.monotonic(), self.world.time_s
        steps = 0
        next_state_s = next_tf_s = self.world.time_s
        cost = {"physics": 0.0, "state": 0.0, "camera": 0.0, "frames": 0}
        report_sim, report_wall = sim0, wall0
        clock = time.perf_counter
        pacer = Pacer(self.realtime, self.rest_realtime, sim0, wall0)
        while not rospy.is_shutdown():
            self._run_jobs()
            if self.broken is not None:
                # Broken: only the services are served, until sim/reset; real time then starts
                # afresh (not a catch-up of the time spent here).
                time.sleep(BROKEN_IDLE_S)
                pacer = Pacer(self.realtime, self.rest_realtime, self.world.time_s, time.monotonic())
                continue
            t0 = clock()
            self.world.step(1)
            t1 = clock()
            cost["physics"] += t1 - t0
            steps += 1
            self._update_still()
            if self.world.time_s >= next_state_s - 1e-9:
                next_state_s += self.publish_period
                if self._world_broke():
                    continue          # a broken state is never published
                self._report_block_news()
                self._publish_state(rospy.Time.from_sec(self.world.time_s))
            if self.world.time_s >= next_tf_s - 1e-9:
                next_tf_s += self.tf_period
                self._publish_links(rospy.Time.from_sec(self.world.time_s))
            t2 = clock()
            cost["state"] += t2 - t1
            if self._camera_due():
                self._publish_frame()
                cost["frames"] += 1
            elif self.prepare_at_rest and not self._prepared_this_rest and self._at_rest():
                self._prepared_this_rest = True
                self.world.prepare_render()
            cost["camera"] += clock() - t2
            pause = pacer.sleep_s(self._at_rest(), self.world.time_s, time.monotonic())
            if pause:
                time.sleep(pause)
            if self.world.time_s - report_sim >= REPORT_EVERY_S:
                wall = time.monotonic()
                span = self.world.time_s - report_sim
                rospy.loginfo("sim_node: real-time factor %.2f; per simulated second: physics %.0f ms, "
                              "joint states + clock %.0f ms, camera %.0f ms (%d frames)",
                              span / max(wall - report_wall, 1e-9), 1e3 * cost["physics"] / span,
                              1e3 * cost["state"] / span, 1e3 * cost["camera"] / span, cost["frames"])
                cost = dict.fromkeys(cost, 0.0)
                cost["frames"] = 0
                report_sim, report_wall = self.world.time_s, wall
        self.world.close()
