"""The movement node's server (scripts/movement_node is its wiring): movement_handler,
movement_handler_from and movement_handler_to (ros.names) over the C++ planner, the latest
joint state kept for the plans that start where the arm stands, and the listen backlog
widened for bursts. The decisions that need no ROS (how fresh a joint state must be, which
backlog is allowed) are plain functions here, tested without a master."""
from __future__ import annotations

import queue
import threading
import time
from typing import Callable

import numpy as np
import rospy
from nav_msgs.msg import Path as NavPath
from sensor_msgs.msg import JointState

from ur5_block_sorter import ur5_motion
from ur5_block_sorter.motion import joint_state, planning, request, tool_path
from ur5_block_sorter.msg import Path
from ur5_block_sorter.params import read_all
from ur5_block_sorter.ros import names, node_params, viz_msgs
from ur5_block_sorter.ros.node_params import MOVEMENT_PARAMS
from ur5_block_sorter.ros.messages import path_message
from ur5_block_sorter.srv import (MovementHandler, MovementHandlerFrom, MovementHandlerFromResponse,
                                  MovementHandlerResponse, MovementHandlerTo, MovementHandlerToResponse)

START_VALUES = 8   # a start configuration: 6 arm joints (rad), 2 fingers (m)


class JointStateCache:
    """The latest joint state (any object) and the time it arrived by `clock` (wall seconds by
    default); waits for a fresh one."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._cond = threading.Condition()
        self._msg = None
        self._stamp = 0.0

    def callback(self, msg) -> None:
        with self._cond:
            self._msg, self._stamp = msg, self._clock()
            self._cond.notify_all()

    def fresh(self, max_age_s: float, timeout_s: float):
        """The latest message if it arrived within max_age_s, waiting up to timeout_s for one
        (the clock's seconds); None when none comes."""
        deadline = self._clock() + timeout_s
        with self._cond:
            while self._msg is None or self._clock() - self._stamp > max_age_s:
                left = deadline - self._clock()
                if left <= 0:
                    return None
                self._cond.wait(min(left, 0.05))
            return self._msg


class MovementServer:
    """The three movement services of this node (rospy must be initialised); private parameters
    as scripts/movement_node's docstring lists them."""

    def __init__(self) -> None:
        p = read_all(MOVEMENT_PARAMS, rospy.get_param)     # ros.node_params
        self.model = ur5_motion.Ur5Model.by_name(p["model"])
        self.params = ur5_motion.PlannerParams()
        self.timeout_s = p["joint_state_timeout_s"]
        self.max_age_s = p["joint_state_max_age_s"]
        self.listen_backlog = p["listen_backlog"]
        self.states = JointStateCache()
        # relative names (ros.names): in the root namespace /ur5/joint_states, /movement_handler ...
        # as SPEC.md fixes them; elsewhere as the namespace and the remappings say
        self.sub = rospy.Subscriber(names.JOINT_STATES, JointState, self.states.callback, queue_size=1)
        self.srv = rospy.Service(names.MOVEMENT_HANDLER, MovementHandler, self.handle)
        self.srv_from = rospy.Service(names.MOVEMENT_HANDLER_FROM, MovementHandlerFrom, self.handle_from)
        self.srv_to = rospy.Service(names.MOVEMENT_HANDLER_TO, MovementHandlerTo, self.handle_to)
        # every path served, for whoever records or draws them (a rosbag, a viewer)
        self.paths_pub = rospy.Publisher(names.MOVEMENT_PATHS, Path, queue_size=10)
        # the TCP's way through the last path served, for a viewer; worked out off the service's
        # thread (a forward kinematics per point), the latest path only
        self._tool_paths: "queue.Queue[tuple]" = queue.Queue(maxsize=1)
        self.tool_path_pub = None
        if p["publish_tool_path"]:
            self.tool_path_pub = rospy.Publisher(names.MOVEMENT_TOOL_PATH, NavPath, queue_size=1, latch=True)
            threading.Thread(target=self._tool_path_loop, name="tool_path", daemon=True).start()
        rospy.loginfo("movement node: serving %s, %s and %s (model %s, joint states on %s)",
                      self.srv.resolved_name, self.srv_from.resolved_name, self.srv_to.resolved_name,
                      self.model.name, self.sub.resolved_name)

    def shutdown(self, reason: str) -> None:
        for srv in (self.srv, self.srv_from, self.srv_to):
            srv.shutdown(reason)

    def handle(self, req) -> MovementHandlerResponse:
        q_arm, fingers = self._current()
        return MovementHandlerResponse(path=self._plan(req, q_arm, fingers))

    def _current(self):
        """(6 arm joints, 2 fingers) of the latest fresh joint state; ServiceException if none."""
        msg = self.states.fresh(self.max_age_s, self.timeout_s)
        if msg is None:
            raise rospy.ServiceException(
                f"no joint states: nothing fresh on {self.sub.name} within {self.timeout_s:.1f} s")
        try:
            q_arm, fingers = joint_state.arm_and_fingers(msg.name, msg.position)
        except ValueError as exc:
            rospy.logwarn("movement_handler: bad joint states: %s", exc)
            raise rospy.ServiceException(f"bad joint states: {exc}") from None
        return q_arm, fingers

    @staticmethod
    def _start(start_positions) -> tuple[list, list]:
        start = list(start_positions)
        if len(start) != START_VALUES:
            raise rospy.ServiceException(
                f"bad request: start_positions holds {len(start)} values; expected {START_VALUES} "
                "(6 arm joints in rad, then 2 fingers in m)")
        return start[:6], start[6:]

    def handle_from(self, req) -> MovementHandlerFromResponse:
        return MovementHandlerFromResponse(path=self._plan(req, *self._start(req.start_positions)))

    def handle_to(self, req) -> MovementHandlerToResponse:
        pp, po = req.place.position, req.place.orientation
        try:
            place = request.place_from_world((pp.x, pp.y, pp.z), (po.x, po.y, po.z, po.w), req.block_id,
                                             on_blocks=bool(req.on_blocks))
            tool_yaw = _optional_one(req.place_tool_yaw, "place_tool_yaw")
            release_above = _optional_one(req.release_above_m, "release_above_m")
            pad_tilt = _optional_one(req.max_pad_tilt_rad, "max_pad_tilt_rad")
        except ValueError as exc:
            rospy.logwarn("movement_handler_to: bad request: %s", exc)
            raise rospy.ServiceException(f"bad request: {exc}") from None
        q_arm, fingers = self._start(req.start_positions) if len(req.start_positions) else self._current()
        return MovementHandlerToResponse(path=self._plan(req, q_arm, fingers, place, tool_yaw, release_above,
                                                         pad_tilt))

    def _plan(self, req, q_arm, fingers, place_world=None, place_tool_yaw_world=None,
              release_above_m=None, max_pad_tilt_rad=None) -> Path:
        """The Path for req (pose, block_id) from q_arm / fingers, to its slot or to place_world
        (x, y, z, yaw; world), with the optional tool yaw there, release height and pad limit
        (planning.plan_for_world_pose); ServiceException saying why not."""
        p, o = req.pose.position, req.pose.orientation
        try:
            t0 = time.perf_counter()
            path = planning.plan_for_world_pose(q_arm, fingers, (p.x, p.y, p.z),
                                                (o.x, o.y, o.z, o.w), req.block_id,
                                                self.model, self.params, place_world=place_world,
                                                place_tool_yaw_world=place_tool_yaw_world,
                                                release_above_m=release_above_m,
                                                max_pad_tilt_rad=max_pad_tilt_rad)
        except ValueError as exc:
            rospy.logwarn("movement_handler: bad request: %s", exc)
            raise rospy.ServiceException(f"bad request: {exc}") from None
        except ur5_motion.PlanningError as exc:
            rospy.logwarn("movement_handler: %s", exc)
            raise rospy.ServiceException(str(exc)) from None
        rospy.loginfo("movement_handler: %s at (%.3f, %.3f, %.3f): %d points, %.2f s, planned in "
                      "%.1f ms", req.block_id, p.x, p.y, p.z, len(path.times), path.times[-1],
                      1000 * (time.perf_counter() - t0))
        msg = path_message(path)
        self.paths_pub.publish(msg)
        self._queue_tool_path(path, rospy.get_rostime())
        return msg

    def _queue_tool_path(self, path, stamp) -> None:
        """Hand the path to the tool-path thread, dropping one it has not started on."""
        if self.tool_path_pub is None:
            return
        job = (np.asarray(path.positions), np.asarray(path.times), stamp)
        try:
            self._tool_paths.get_nowait()
        except queue.Empty:
            pass
        try:
            self._tool_paths.put_nowait(job)
        except queue.Full:
            pass

    def _tool_path_loop(self) -> None:
        while not rospy.is_shutdown():
            try:
                positions, times, stamp = self._tool_paths.get(timeout=0.5)
            except queue.Empty:
                continue
            try:
                way = tool_path.tool_path_world(positions, times, self.model)
                self.tool_path_pub.publish(viz_msgs.tool_path_message(way, stamp))
            except Exception as exc:  # a viewer's path must never stop the node
                rospy.logwarn("movement node: tool path not published: %s", exc)


#: The kernel caps a listen backlog at net.core.somaxconn (4096 here) anyway.
MAX_LISTEN_BACKLOG = node_params.MAX_LISTEN_BACKLOG


def _optional_one(values, field: str) -> float | None:
    """An optional request value sent as a float64[]: None when empty, its one value, else
    ValueError naming the field."""
    values = list(values)
    if not values:
        return None
    if len(values) != 1:
        raise ValueError(f"{field} holds {len(values)} values; allowed: none or one")
    return float(values[0])


def widen_listen_backlog(backlog: int) -> bool:
    """Raise the listen backlog of this process's rospy server socket (services and topics
    share it); False when rospy has none yet."""
    from rospy.impl import tcpros_base
    server = tcpros_base._tcpros_server and tcpros_base._tcpros_server.tcp_ros_server
    if server is None or server.server_sock is None:
        return False
    server.server_sock.listen(backlog)
    return True
