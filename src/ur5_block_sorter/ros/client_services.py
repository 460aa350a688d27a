"""The client's calls of the vision and movement services: persistent connections, and the
conversions between their messages and the cascade's types (client.DetectedBlock, VisionAnswer,
places.Place)."""
from __future__ import annotations

import time

import rospy

from ur5_block_sorter import frames
from ur5_block_sorter.client import DetectedBlock, ExecutionFailed, PlanFailed, VisionAnswer, VisionFailed
from ur5_block_sorter.client.places import Obstacle, Place
from ur5_block_sorter.client.strip_check import StripBlockView, StripView
from ur5_block_sorter.ros import names
from ur5_block_sorter.ros.robot import path_arrays
from ur5_block_sorter.srv import GetBlocks, GetStrip, MovementHandler, MovementHandlerFrom, MovementHandlerTo

class PersistentService:
    """A service client that keeps its connection between calls: a new connection per call
    costs a master look-up and a TCP handshake, milliseconds of wall time that the freely
    running simulation turns into tens of milliseconds of its own. After a failure the
    connection is dropped and made again on the next call (the server may have restarted)."""

    def __init__(self, name: str, srv_type) -> None:
        self.name = rospy.resolve_name(name)   # in this node's namespace, remapped
        self._type = srv_type
        self._proxy: rospy.ServiceProxy | None = None

    def __call__(self, **request):
        if self._proxy is None:
            self._proxy = rospy.ServiceProxy(self.name, self._type, persistent=True)
        try:
            return self._proxy(**request)
        except Exception:
            self._proxy.close()
            self._proxy = None
            raise


def _ask_vision(proxy, default_name: str):
    """The response of a vision service call (logged with its simulated time); VisionFailed."""
    started, wall = rospy.get_rostime(), time.monotonic()
    try:
        res = proxy()
    except (rospy.ServiceException, rospy.ROSException) as err:
        raise VisionFailed(str(err)) from err
    rospy.loginfo("client: %s answered in %.2f s (%.0f ms wall)", _name(proxy, default_name),
                  (rospy.get_rostime() - started).to_sec(), 1e3 * (time.monotonic() - wall))
    return res


def call_vision(proxy) -> VisionAnswer:
    res = _ask_vision(proxy, names.VISION)
    blocks = []
    # the fields after the report's may be absent (another vision server) or shorter
    possible = list(getattr(res, "possible_classes", []))
    for k, (pose, name) in enumerate(zip(res.poses, res.blocks_id)):
        q = pose.orientation
        classes = tuple(possible[k].names) if k < len(possible) else ()
        blocks.append(DetectedBlock(name, (pose.position.x, pose.position.y, pose.position.z),
                                    frames.quaternion_to_yaw(q.x, q.y, q.z, q.w), classes))
    radii = list(getattr(res, "object_radii_m", []))
    notes = list(getattr(res, "object_notes", []))
    notes += [""] * (len(radii) - len(notes))          # a vision node that gives no notes
    objects = tuple(Obstacle((p.x, p.y), float(r), str(n))
                    for p, r, n in zip(getattr(res, "objects", []), radii, notes))
    return VisionAnswer(tuple(blocks), bool(res.finished), objects)


def _strip_block(msg) -> StripBlockView:
    p, q = msg.pose.position, msg.pose.orientation
    yaw = frames.quaternion_to_yaw(q.x, q.y, q.z, q.w) if (q.x, q.y, q.z, q.w) != (0, 0, 0, 0) else 0.0
    block = DetectedBlock(msg.class_name, (p.x, p.y, p.z), yaw, tuple(msg.possible_classes))
    return StripBlockView(block, int(msg.nearest_slot), float(msg.offset_m), float(msg.offset_deg),
                          bool(getattr(msg, "fits_slot", False)))


def call_strip(proxy) -> StripView:
    """vision/strip -> a StripView (per slot the block on it or None, then the blocks on none)."""
    res = _ask_vision(proxy, names.VISION_STRIP)
    slots = tuple(_strip_block(s.block) if s.occupied else None for s in res.slots)
    return StripView(slots, tuple(_strip_block(b) for b in res.off_slot))


def call_movement(proxy, block: DetectedBlock):
    from geometry_msgs.msg import Pose

    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = block.position_m
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = frames.yaw_to_quaternion(block.yaw_rad)
    started, wall = rospy.get_rostime(), time.monotonic()
    try:
        path = proxy(pose=pose, block_id=block.class_name).path
    except (rospy.ServiceException, rospy.ROSException) as err:
        raise PlanFailed(str(err)) from err
    rospy.loginfo("client: %s answered in %.2f s (%.0f ms wall)", _name(proxy, names.MOVEMENT_HANDLER),
                  (rospy.get_rostime() - started).to_sec(), 1e3 * (time.monotonic() - wall))
    return path


def call_movement_to(proxy, block: DetectedBlock, place: Place):
    """The plan that sets `block` down at `place` instead of its slot: movement_handler_to,
    from the latest joint state."""
    from geometry_msgs.msg import Pose

    pose, target = Pose(), Pose()
    pose.position.x, pose.position.y, pose.position.z = block.position_m
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = frames.yaw_to_quaternion(block.yaw_rad)
    target.position.x, target.position.y, target.position.z = place.position_m
    (target.orientation.x, target.orientation.y, target.orientation.z,
     target.orientation.w) = frames.yaw_to_quaternion(place.yaw_rad)
    try:
        return proxy(pose=pose, block_id=block.class_name, place=target, start_positions=[],
                     on_blocks=place.on_blocks, place_tool_yaw=_optional(place.tool_yaw_rad),
                     release_above_m=_optional(place.release_above_m),
                     max_pad_tilt_rad=_optional(place.max_pad_tilt_rad)).path
    except (rospy.ServiceException, rospy.ROSException) as err:
        raise PlanFailed(str(err)) from err


def _optional(value: float | None) -> list[float]:
    """An optional request value as its float64[]: empty for None."""
    return [] if value is None else [float(value)]


def call_movement_from(proxy, block: DetectedBlock, after_path):
    """The plan of `block` from where `after_path` (a Path being executed) ends:
    movement_handler_from. Any failure is a PlanFailed (the cascade then plans again)."""
    from geometry_msgs.msg import Pose

    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = block.position_m
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = frames.yaw_to_quaternion(block.yaw_rad)
    wall = time.monotonic()
    try:
        start = path_arrays(after_path)[0][-1]
        path = proxy(pose=pose, block_id=block.class_name,
                     start_positions=[float(v) for v in start]).path
    except (ExecutionFailed, rospy.ServiceException, rospy.ROSException) as err:
        raise PlanFailed(str(err)) from err
    rospy.loginfo("client: %s planned ahead by %s in %.0f ms wall", block.class_name,
                  _name(proxy, names.MOVEMENT_HANDLER_FROM), 1e3 * (time.monotonic() - wall))
    return path


class CascadeServices:
    """The services the cascade calls, connected (names: ros.names, relative): vision and
    movement_handler (waited for), movement_handler_from (plan the next block while the arm
    moves), movement_handler_to (set a block down elsewhere than its slot) and vision/strip (the
    client checks its work) where the servers offer them (None otherwise). Each attribute is the function the Cascade takes."""

    def __init__(self) -> None:
        vision = PersistentService(names.VISION, GetBlocks)
        movement = PersistentService(names.MOVEMENT_HANDLER, MovementHandler)
        for service in (vision, movement):
            rospy.loginfo("client: waiting for %s", service.name)
            rospy.wait_for_service(service.name)
        self.vision = lambda: call_vision(vision)
        self.plan = lambda block: call_movement(movement, block)
        self.plan_after = self.plan_place = self.strip = None
        strip = PersistentService(names.VISION_STRIP, GetStrip)
        if _offered(strip.name):
            self.strip = lambda: call_strip(strip)
        else:
            rospy.logwarn("client: no %s: the client does not check the strip", strip.name)
        movement_from = PersistentService(names.MOVEMENT_HANDLER_FROM, MovementHandlerFrom)
        if _offered(movement_from.name):
            self.plan_after = lambda block, path: call_movement_from(movement_from, block, path)
        else:
            rospy.loginfo("client: no %s: each block is planned when the arm stops", movement_from.name)
        movement_to = PersistentService(names.MOVEMENT_HANDLER_TO, MovementHandlerTo)
        if _offered(movement_to.name):
            self.plan_place = lambda block, place: call_movement_to(movement_to, block, place)
        else:
            rospy.logwarn("client: no %s: a block vision is not sure of stays on the table",
                          movement_to.name)


def _name(proxy, default: str) -> str:
    """The resolved service name of a PersistentService (`default` for another callable)."""
    return getattr(proxy, "name", default)


def _offered(name: str, timeout_s: float = 1.0) -> bool:
    try:
        rospy.wait_for_service(name, timeout=timeout_s)
        return True
    except rospy.ROSException:
        return False
