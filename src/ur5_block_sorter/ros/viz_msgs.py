"""What the nodes publish for a viewer (RViz): vision's shapes (vision.markers) as a
visualization_msgs/MarkerArray, and a plan's TCP way (motion.tool_path) as a nav_msgs/Path. Both
in the world frame (messages.WORLD_FRAME_ID)."""
from __future__ import annotations

from typing import Iterable

import rospy
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path as NavPath
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ur5_block_sorter import frames
from ur5_block_sorter.motion.tool_path import ToolPath
from ur5_block_sorter.ros.messages import WORLD_FRAME_ID
from ur5_block_sorter.vision.markers import Shape

_KINDS = {"line_strip": Marker.LINE_STRIP, "text": Marker.TEXT_VIEW_FACING}


def delete_all_marker(stamp, frame_id: str = WORLD_FRAME_ID) -> Marker:
    """A Marker that deletes every marker the display holds (sent first in each array, so that
    nothing of an older answer stays drawn)."""
    marker = Marker(action=Marker.DELETEALL)
    marker.header.stamp, marker.header.frame_id = stamp, frame_id
    return marker


def shape_marker(shape: Shape, stamp, frame_id: str = WORLD_FRAME_ID) -> Marker:
    """The Marker of one vision.markers.Shape (ADD; it stays until deleted)."""
    marker = Marker(ns=shape.ns, id=shape.id, type=_KINDS[shape.kind], action=Marker.ADD)
    marker.header.stamp, marker.header.frame_id = stamp, frame_id
    p = marker.pose.position
    p.x, p.y, p.z = (float(v) for v in shape.position_m)
    o = marker.pose.orientation
    o.x, o.y, o.z, o.w = frames.yaw_to_quaternion(shape.yaw_rad)
    marker.color = ColorRGBA(*(float(c) for c in shape.rgba))
    if shape.kind == "text":
        marker.text = shape.text
        marker.scale.z = shape.size_m        # a text marker's height
    else:
        marker.scale.x = shape.size_m        # a line strip's width
        marker.points = [Point(*(float(v) for v in pt)) for pt in shape.points_m]
    return marker


def marker_array(shapes: Iterable[Shape], stamp, frame_id: str = WORLD_FRAME_ID) -> MarkerArray:
    """A MarkerArray that replaces whatever the display held by `shapes`: DELETEALL, then each."""
    return MarkerArray(markers=[delete_all_marker(stamp, frame_id)]
                       + [shape_marker(s, stamp, frame_id) for s in shapes])


def tool_path_message(path: ToolPath, stamp, frame_id: str = WORLD_FRAME_ID) -> NavPath:
    """The nav_msgs/Path of a plan's TCP poses; each pose stamped when the TCP is due there if
    the path starts at `stamp`."""
    msg = NavPath()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    for t, pos, quat in zip(path.times_s, path.positions_m, path.quaternions_xyzw):
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = stamp + rospy.Duration.from_sec(float(t)), frame_id
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in pos)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        msg.poses.append(pose)
    return msg
