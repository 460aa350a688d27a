"""The client's robot on the ROS graph: joint states in, position commands out, each path
streamed at its own timing (simulation time) with the arrival, grasp and release checks, and
the client's own moves (out of the camera's view, the rise after a failure). The decisions are
the plain functions of ur5_block_sorter.client (joint_moves, rise, camera_view)."""
from __future__ import annotations

import threading
import time

import numpy as np
import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ur5_block_sorter import gripper
from ur5_block_sorter.client import Execution, ExecutionFailed, RobotStopped, camera_view
from ur5_block_sorter.client.joint_moves import (grasp_lift_row, holds_block, joint_move, reached_row,
                                                 segment_starts, view_clear_from)
from ur5_block_sorter.client.rise import rise_path
from ur5_block_sorter.motion.joint_state import JOINT_NAMES
from ur5_block_sorter.path_events import arrived, lifts_after_close, lifts_after_open, opens_fingers, starts_finger_move
from ur5_block_sorter.ros import names

LATE_TOLERANCE = rospy.Duration(0.02)   # s of sim time a set-point may be late before the
                                        # rest of the schedule slides
SEGMENT_POLL_S = 0.05                   # s of sim time: how often a segment's wait looks at the clock
ARRIVAL_POLL_WALL_S = 0.05   # wall s: how often waits wake up when no joint state comes
CLOCK_STALL_WALL_S = 15.0    # wall s without the robot's clock moving while the client waits on
                             # it: the robot (the simulation) has stopped (RobotStopped)
STRIP_LOOK_HOLD_S = 1.5      # s of path time the arm must leave the slots to judge in view after a
                             # strip read is asked: the frame is one stamped after the request,
                             # and while the arm moves the camera sends one a second (sim_node's
                             # ~camera_rate), so it may come up to a second later


class RosRobot:
    """The arm seen through its topics: joint states in, position commands out."""

    def __init__(self, park_q: np.ndarray, arrival_timeout_s: float) -> None:
        self._park_q = park_q
        self._arrival_timeout_s = arrival_timeout_s
        self._cond = threading.Condition()
        self._view_clear_row: int | None = None   # see execute(on_view_clear)
        self._on_view_clear = None
        self._slots_clear: tuple[int, set[int]] | None = None   # see execute(on_slots_clear)
        self._on_slots_clear = None
        self._clock_seen: rospy.Time | None = None   # the clock's last value seen, and when (wall)
        self._clock_seen_wall = time.monotonic()
        self._q: np.ndarray | None = None
        self._v = np.zeros(8)
        self._pub = rospy.Publisher(names.JOINT_COMMAND, Float64MultiArray, queue_size=50)
        self._traj_pub = rospy.Publisher(names.JOINT_TRAJECTORY, JointTrajectory, queue_size=10)
        self._sub = rospy.Subscriber(names.JOINT_STATES, JointState, self._on_joint_states, queue_size=1)

    def _on_joint_states(self, msg: JointState) -> None:
        index = {name: i for i, name in enumerate(msg.name)}
        if not all(name in index for name in JOINT_NAMES):
            return
        q = np.array([msg.position[index[name]] for name in JOINT_NAMES])
        v = (np.array([msg.velocity[index[name]] for name in JOINT_NAMES])
             if len(msg.velocity) == len(msg.name) else np.zeros(8))
        with self._cond:
            self._q, self._v = q, v
            self._cond.notify_all()

    def current_q(self, timeout_s: float = 10.0) -> np.ndarray:
        return self._state(timeout_s)[0]

    def _state(self, timeout_s: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
        """(positions (8,), velocities (8,)) of the latest joint state; ExecutionFailed when
        none came within timeout_s (simulation time)."""
        deadline = rospy.get_rostime() + rospy.Duration(timeout_s)
        with self._cond:
            while not rospy.is_shutdown():
                if self._q is not None:
                    return self._q.copy(), self._v.copy()
                if rospy.get_rostime() > deadline:
                    break
                self._check_clock()
                self._cond.wait(ARRIVAL_POLL_WALL_S)
        raise ExecutionFailed(f"no {self._sub.resolved_name} with joints {list(JOINT_NAMES)} "
                              f"within {timeout_s} s")

    def wait_for_follower(self, timeout_s: float = 30.0) -> None:
        """Block until the robot subscribes to the command topic: messages published before
        the connection is made are lost."""
        deadline = time.monotonic() + timeout_s
        while self._pub.get_num_connections() == 0:
            if rospy.is_shutdown() or time.monotonic() > deadline:
                raise ExecutionFailed(f"nobody subscribes to {self._pub.resolved_name} after {timeout_s} s")
            time.sleep(0.01)

    def clear_view(self, strip: bool = False) -> None:
        """Leave the camera's view of the table (and, with `strip`, of the strip) clear: stay
        where the arm stands when it hides nothing (camera_view), else move to the park
        configuration (the fingers stay as they are). A path ends above the strip, which leaves
        the table clear most of the time, the strip seldom."""
        start = self.current_q()
        clear = camera_view.arm_clear_of_view(start[:6]) and (not strip or camera_view.arm_clear_of_strip(start[:6]))
        if clear:
            rospy.loginfo("client: the arm stands clear of the camera's view%s: no park move",
                          " (the strip too)" if strip else "")
            return
        goal = self._park_q.copy()
        goal[6:] = np.clip(start[6:], 0.0, gripper.FINGER_MAX_M)
        if arrived(start, goal):
            return
        start[6:] = goal[6:]
        positions, times = joint_move(start, goal, speed_fraction=0.8)
        took, _ = self._stream(positions, times)
        rospy.loginfo("client: park move out of the camera's view: %.2f s", took)

    def clear_strip_view(self) -> None:
        """Leave the camera's view of the table and of the strip clear (see clear_view)."""
        self.clear_view(strip=True)

    def hidden_slots(self) -> set[int]:
        """The strip's slots (class indices) the arm hides from the camera where it stands."""
        return camera_view.hidden_slots(self.current_q()[:6])

    def execute(self, path, on_view_clear=None, on_slots_clear=None) -> Execution:
        """Follow the path; on_view_clear (optional) is called once the path has released its
        block and the arm stays clear of the camera's view to its end (the row from which that
        holds is found in a thread beside the stream: some 2 ms of wall time a pose).
        on_slots_clear (optional: (slot indices, callback)) calls callback(hidden slots) once
        the arm leaves those slots of the strip in the camera's view for STRIP_LOOK_HOLD_S, with
        every slot it hides meanwhile or where it stands (camera_view.slots_clear_from)."""
        positions, times = path_arrays(path)
        self._view_clear_row = None
        self._slots_clear = None
        if on_view_clear is not None:
            def find() -> None:
                row = view_clear_from(positions, camera_view.arm_clear_of_view)
                self._view_clear_row = -1 if row is None else row
                rospy.logdebug("client: the arm stays clear of the camera's view from point %s of %d",
                               row, len(positions))
            threading.Thread(target=find, daemon=True).start()
        if on_slots_clear is not None:
            slots = set(on_slots_clear[0])

            def find_slots() -> None:
                found = camera_view.slots_clear_from(positions[:, :6], times, slots, STRIP_LOOK_HOLD_S)
                self._slots_clear = (-1, set()) if found is None else found
            threading.Thread(target=find_slots, daemon=True).start()
        self._on_view_clear = on_view_clear
        self._on_slots_clear = on_slots_clear[1] if on_slots_clear is not None else None
        try:
            took, held = self._stream(positions, times)
        except ExecutionFailed:
            self._let_go()
            self._rise()
            raise
        finally:
            self._on_view_clear = None
            self._on_slots_clear = None
        return Execution(took, held)

    def _let_go(self) -> None:
        """After a failed path: open the fingers where the arm stands, by OPEN_MARGIN_M beyond
        where they are. Fingers that did not arrive have mostly stopped on a block wider than
        the class vision gave (a misclassified one): closed, they would carry it off, and the
        next picks would knock other blocks with it; opened, it stays where it stands."""
        if rospy.is_shutdown():
            return
        try:
            q = self.current_q(timeout_s=1.0)
        except ExecutionFailed:
            return
        goal = q.copy()
        goal[6:] = np.minimum(q[6:] + gripper.OPEN_MARGIN_M, gripper.FINGER_MAX_M)
        self._pub.publish(Float64MultiArray(data=[float(v) for v in goal]))
        rospy.loginfo("client: after the failure the fingers open where the arm stands (%.1f / %.1f mm)",
                      *(1e3 * goal[6:]))
        self._arrives(goal, timeout_s=1.0)

    def _rise(self) -> None:
        """After a failed path (fingers opened): the tool rises straight up to the travel
        height before any other move, so that the next joint-space move (out of the camera's
        view) does not sweep the pads through the blocks beside them (client.rise)."""
        if rospy.is_shutdown():
            return
        try:
            path = rise_path(self.current_q(timeout_s=1.0))
        except (ExecutionFailed, ValueError) as err:
            rospy.logwarn("client: no rise after the failure: %s", err)
            return
        if path is None:
            rospy.loginfo("client: after the failure the tool stands high enough: no rise")
            return
        try:
            took, _ = self._stream(*path)
        except ExecutionFailed as err:
            rospy.logwarn("client: the rise after the failure did not arrive: %s", err)
            return
        rospy.loginfo("client: after the failure the tool rose straight up: %.2f s", took)

    def _stream(self, positions: np.ndarray, times: np.ndarray) -> tuple[float, bool | None]:
        """Follow the path (N x 8 positions at N times, simulation clock); return the simulated
        seconds it took and whether the fingers held a block when the path's last release began
        (None: the path opens no closed fingers).

        Where the robot takes joint trajectories (someone subscribes to JOINT_TRAJECTORY, as
        sim_node does), the path goes out in segments, each a trajectory the robot follows on
        its own clock, cut where the client checks the measured state first (before the lift
        from the grasp, before a release: joint_moves.check_rows); within a segment the robot's
        follower itself waits for the arm at the other points a check needs (path_events.
        hold_rows: a finger move's start, the rise from an opening). However late this process
        runs, the arm moves as the path's times say, and a late check only lengthens the pause
        where the arm stands still. Elsewhere each point is published at its time and every
        check is the client's."""
        if self._traj_pub.get_num_connections() > 0:
            return self._stream_segments(positions, times)
        return self._stream_rows(positions, times)

    def _check_before(self, positions: np.ndarray, i: int, grasp_lift: int | None) -> bool | None:
        """The checks before row i goes out; returns whether a block is held when row i opens
        the fingers (a release), else None."""
        held = None
        if lifts_after_close(positions, i):
            # The fingers must have closed as the block's class says before the arm lifts:
            # stopped wider, the block is another class (or held across a corner), and carried
            # off it would be released in the wrong slot or knock others; at the grasp, closed
            # where they were sent, there is no block between the pads.
            self._wait_grasp(positions[i - 1], must_hold=(i == grasp_lift))
        if lifts_after_open(positions, i):
            # A release: the fingers must stand open (measured) before the tool rises, or a pad
            # still pressed on the block drags it up and off its slot.
            self._wait_arrival(positions[i - 1])
        if i > 0 and starts_finger_move(positions, i):
            # Open or close only where the path puts it: the arm must stand at the point before
            # (a release while the arm is still coming down drops the block off its slot).
            self._wait_arrival(positions[i - 1])
            if opens_fingers(positions, i):   # a release: is there a block between the pads?
                fingers = self.current_q()[6:]
                held = holds_block(fingers, positions[i - 1, 6:])
                rospy.loginfo("client: release: fingers at %.1f / %.1f mm, sent to %.1f / %.1f mm: %s",
                              *(1e3 * fingers), *(1e3 * positions[i - 1, 6:]),
                              "a block is held" if held else "nothing is held")
        return held

    def _stream_segments(self, positions: np.ndarray, times: np.ndarray) -> tuple[float, bool | None]:
        t0 = rospy.get_rostime()
        held: bool | None = None
        grasp_lift = grasp_lift_row(positions)
        cuts = segment_starts(positions)
        waited = rospy.Duration(0)
        for a, b in zip(cuts[:-1], cuts[1:]):
            before = rospy.get_rostime()
            h = self._check_before(positions, a, grasp_lift) if a > 0 else None
            held = h if h is not None else held
            waited += rospy.get_rostime() - before
            base = float(times[a - 1]) if a > 0 else 0.0
            start = rospy.get_rostime()
            self._traj_pub.publish(trajectory_message(positions[a:b], times[a:b] - base))
            # On the simulation's clock until the segment's end (the next checks then wait for
            # the arm itself), telling on_view_clear when the arm passes its row: the row the
            # measured arm stands at, never past the one the path's times give (under load the
            # trajectory starts later than it was sent, and a view asked for on the schedule
            # alone would show the arm still over the table).
            reached = max(a - 1, 0)
            while not rospy.is_shutdown():
                elapsed = (rospy.get_rostime() - start).to_sec()
                row = a + int(np.searchsorted(times[a:b] - base, elapsed, side="right")) - 1
                reached = reached_row(positions, self.current_q(), reached, b)
                row = min(max(row, a - 1), reached)
                self._maybe_view_clear(row)
                self._maybe_slots_clear(row)
                remaining = float(times[b - 1]) - base - elapsed
                if remaining <= 0:
                    break
                self._sleep_sim(min(remaining, SEGMENT_POLL_S))
            if rospy.is_shutdown():
                raise ExecutionFailed("shutting down")
        streamed = rospy.get_rostime()
        self._wait_arrival(positions[-1])
        self._maybe_view_clear(len(positions))
        end = rospy.get_rostime()
        rospy.loginfo("client: path of %.2f s sent in %d trajectories, followed in %.2f s (%.2f s of checks "
                      "between them), arrived %.2f s after its last point", float(times[-1]), len(cuts) - 1,
                      (streamed - t0).to_sec(), waited.to_sec(), (end - streamed).to_sec())
        return (end - t0).to_sec(), held

    def _stream_rows(self, positions: np.ndarray, times: np.ndarray) -> tuple[float, bool | None]:
        """Publish each row at its time (simulation clock), then wait for arrival (the logged
        line tells how late the stream slid and how long the arrival took).

        When this process falls behind the clock (a busy CPU), the rest of the schedule slides
        later instead of catching up in a burst: a burst would make the arm skip the waits the
        path holds, such as the pause while the fingers close on a block."""
        t0 = rospy.get_rostime()
        slide = rospy.Duration(0)
        held: bool | None = None
        grasp_lift = grasp_lift_row(positions)
        for i, (row, t) in enumerate(zip(positions, times)):
            h = self._check_before(positions, i, grasp_lift)
            held = h if h is not None else held
            due = t0 + rospy.Duration(float(t)) + slide
            now = rospy.get_rostime()
            if due > now:
                self._sleep_sim((due - now).to_sec())
            elif now - due > LATE_TOLERANCE:
                slide += now - due
            if rospy.is_shutdown():
                raise ExecutionFailed("shutting down")
            self._pub.publish(Float64MultiArray(data=[float(v) for v in row]))
            self._maybe_view_clear(i)
            self._maybe_slots_clear(i)
        self._maybe_view_clear(len(positions))
        streamed = rospy.get_rostime()
        self._wait_arrival(positions[-1])
        end = rospy.get_rostime()
        rospy.loginfo("client: path of %.2f s streamed in %.2f s (slid %.2f s late), arrived "
                      "%.2f s after its last point", float(times[-1]), (streamed - t0).to_sec(),
                      slide.to_sec(), (end - streamed).to_sec())
        return (end - t0).to_sec(), held

    def _maybe_view_clear(self, i: int) -> None:
        """Call on_view_clear once row i (just published) is at or past the first row from
        which the arm stays clear of the view (known once the finder thread is done)."""
        row, callback = self._view_clear_row, self._on_view_clear
        if callback is None or row is None or row < 0 or i < row:
            return
        self._on_view_clear = None
        rospy.loginfo("client: the arm stays clear of the camera's view from point %d on (now at %d): "
                      "asking vision ahead", row, i)
        callback()

    def _maybe_slots_clear(self, i: int) -> None:
        """Call on_slots_clear's callback once row i (just sent) is at or past the first row from
        which the arm leaves its slots in view (known once the finder thread is done)."""
        found, callback = self._slots_clear, self._on_slots_clear
        if callback is None or found is None or found[0] < 0 or i < found[0]:
            return
        self._on_slots_clear = None
        hidden = set(found[1]) | camera_view.hidden_slots(self.current_q()[:6])
        rospy.loginfo("client: the arm leaves the slots to check in the camera's view from point %d on "
                      "(now at %d): asking for the strip", found[0], i)
        callback(hidden)

    def _wait_grasp(self, closed: np.ndarray, must_hold: bool) -> None:
        """Wait until the fingers stand closed at `closed` (8,: the path's row of the close),
        within the arrival test's tolerance; ExecutionFailed, naming where they stopped, after
        ~arrival_timeout_s, or (must_hold: the grasp's close) when they reached `closed`
        itself: nothing stopped them."""
        if self._arrives(closed, self._arrival_timeout_s):
            fingers = self.current_q()[6:]
            if must_hold and not holds_block(fingers, closed[6:]):
                # Closed to where they were sent: nothing stopped the pads (the block slipped out
                # between them, or a pad went through a hollow block's wall). Lifted so, the block
                # would be dragged along and dropped on the way, beside other blocks.
                raise ExecutionFailed(
                    f"the fingers closed to {1e3 * fingers[0]:.1f} / {1e3 * fingers[1]:.1f} mm, where they were "
                    f"sent ({1e3 * closed[6]:.1f} / {1e3 * closed[7]:.1f} mm): no block between the pads; "
                    "left where it stands")
            return
        q = self.current_q()
        fingers = q[6:]
        if not arrived(q, closed, finger_tol_m=np.inf):   # the arm joints alone
            # the arm itself stopped short of the grasp (the robot's follower waits there for it)
            raise ExecutionFailed(f"arm did not arrive at {np.round(closed, 3).tolist()} within "
                                  f"{self._arrival_timeout_s} s; at {np.round(q, 3).tolist()}")
        raise ExecutionFailed(
            f"the fingers stopped at {1e3 * fingers[0]:.1f} / {1e3 * fingers[1]:.1f} mm closing to "
            f"{1e3 * closed[6]:.1f} / {1e3 * closed[7]:.1f} mm: the block is wider than its class "
            "(or held across a corner); left where it stands")

    def _wait_arrival(self, target: np.ndarray) -> None:
        """Wait until the arm stands at `target`; ExecutionFailed after ~arrival_timeout_s of
        simulation time."""
        if not self._arrives(target, self._arrival_timeout_s):
            raise ExecutionFailed(f"arm did not arrive at {np.round(target, 3).tolist()} within "
                                  f"{self._arrival_timeout_s} s; at {np.round(self.current_q(), 3).tolist()}")

    def _arrives(self, target: np.ndarray, timeout_s: float) -> bool:
        """True once the arm stands at `target` (position and speed small), woken by each joint
        state; False after timeout_s of simulation time (or at shutdown)."""
        deadline = rospy.get_rostime() + rospy.Duration(timeout_s)
        with self._cond:
            while not rospy.is_shutdown():
                if self._q is not None and arrived(self._q, target, velocity=self._v):
                    return True
                if rospy.get_rostime() > deadline:
                    return False
                self._check_clock()
                self._cond.wait(ARRIVAL_POLL_WALL_S)
        return False

    def _sleep_sim(self, duration_s: float) -> None:
        """Sleep duration_s of the robot's clock (simulated time), woken by each joint state;
        RobotStopped when the clock stands still (rospy.sleep would wait for it forever)."""
        until = rospy.get_rostime() + rospy.Duration(max(0.0, duration_s))
        with self._cond:
            while not rospy.is_shutdown() and rospy.get_rostime() < until:
                self._check_clock()
                self._cond.wait(min(ARRIVAL_POLL_WALL_S, max(0.001, duration_s)))

    def _check_clock(self) -> None:
        """RobotStopped when the robot's clock has not moved for CLOCK_STALL_WALL_S of wall time
        (call while waiting on it): a simulation that stopped or broke stops its /clock."""
        now, wall = rospy.get_rostime(), time.monotonic()
        if self._clock_seen is None or now != self._clock_seen:
            self._clock_seen, self._clock_seen_wall = now, wall
        elif wall - self._clock_seen_wall > CLOCK_STALL_WALL_S:
            raise RobotStopped(f"its clock has not moved for {CLOCK_STALL_WALL_S:.0f} s of wall time "
                               f"(t = {now.to_sec():.2f} s): the simulation stopped or broke")


def trajectory_message(positions: np.ndarray, times: np.ndarray) -> JointTrajectory:
    """A JointTrajectory of rows (N x 8, JOINT_NAMES order) at times (N,) from its start (s)."""
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    msg.points = [JointTrajectoryPoint(positions=[float(v) for v in row], time_from_start=rospy.Duration(float(t)))
                  for row, t in zip(positions, times)]
    return msg


def path_arrays(path) -> tuple[np.ndarray, np.ndarray]:
    """A Path message -> (N x 8 positions in JOINT_NAMES order, N times (s)); ExecutionFailed
    for a path that cannot be followed (no points, joints missing, bad numbers or times)."""
    joint_names = list(path.joint_names)
    if not path.points:
        raise ExecutionFailed("the path has no points")
    try:
        order = [joint_names.index(name) for name in JOINT_NAMES]
    except ValueError:
        raise ExecutionFailed(f"path joints {joint_names} do not cover {list(JOINT_NAMES)}") from None
    if any(len(p.positions) != len(joint_names) for p in path.points):
        raise ExecutionFailed(f"a path point does not have {len(joint_names)} positions")
    positions = np.array([[p.positions[i] for i in order] for p in path.points])
    times = np.array([p.time_from_start.to_sec() for p in path.points])
    if not (np.isfinite(positions).all() and np.isfinite(times).all()):
        raise ExecutionFailed("the path has non-finite positions or times")
    if times[0] < 0 or np.any(np.diff(times) <= 0):
        raise ExecutionFailed("the path's times must start at >= 0 and increase")
    return positions, times
