"""numpy <-> ROS messages: the camera's sensor_msgs/CameraInfo (to and from
camera_model.Intrinsics) and tf2 transforms (geometry_msgs/TransformStamped) the simulation
publishes beside its image and cloud, and the planner's path as a ur5_block_sorter/Path.

Frame names: WORLD_FRAME_ID (the table frame of SPEC.md), CAMERA_FRAME_ID (the ZED left camera's
optical frame: x right, y down, z forward; the image's and the cloud's frame_id)."""
from __future__ import annotations

import numpy as np
import rospy
from geometry_msgs.msg import Point, Pose, TransformStamped
from sensor_msgs.msg import CameraInfo
from trajectory_msgs.msg import JointTrajectoryPoint

from ur5_block_sorter import block_classes, frames
from ur5_block_sorter.camera_model import Intrinsics
from ur5_block_sorter.msg import BlockClasses, Path, StripBlock, StripSlot
from ur5_block_sorter.srv import GetBlocksResponse, GetStripResponse

WORLD_FRAME_ID = "world"
CAMERA_FRAME_ID = "zed_left_camera_optical_frame"


def transform_stamped(parent: str, child: str, parent_t_child: np.ndarray, stamp) -> TransformStamped:
    """The tf2 transform parent <- child (4 x 4 homogeneous, metres) stamped `stamp`."""
    t = np.asarray(parent_t_child, dtype=float)
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = (
        float(v) for v in t[:3, 3])
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = frames.quaternion_from_rotation(t[:3, :3])
    return msg


def world_t_camera() -> np.ndarray:
    """4 x 4 world <- camera optical frame (SPEC.md's R, t)."""
    t = np.eye(4)
    t[:3, :3] = frames.WORLD_R_CAMERA
    t[:3, 3] = frames.WORLD_P_CAMERA
    return t


def camera_info(intrinsics: Intrinsics, stamp, frame_id: str = CAMERA_FRAME_ID) -> CameraInfo:
    """CameraInfo of a rectified pinhole image without distortion (K, P; R the identity)."""
    k = intrinsics
    msg = CameraInfo()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = int(k.width), int(k.height)
    msg.distortion_model = "plumb_bob"
    msg.D = [0.0] * 5
    msg.K = k.k()
    msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.P = [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def intrinsics_from_camera_info(msg: CameraInfo) -> Intrinsics:
    """The Intrinsics of a CameraInfo: its width, height and K (camera_model.Intrinsics.from_k).
    ValueError naming the field, its value and what is expected for one that cannot be used:
    K not [fx 0 cx; 0 fy cy; 0 0 1] (all zeros: an uncalibrated camera) or with numbers
    out of range, or binning or a region of interest (the image would not be the one K
    describes; neither is supported)."""
    for name in ("binning_x", "binning_y"):
        value = int(getattr(msg, name))
        if value not in (0, 1):
            raise ValueError(f"{name} is {value}, expected 0 or 1 (binning is not supported)")
    roi = msg.roi
    full = (roi.x_offset, roi.y_offset, roi.width, roi.height) in ((0, 0, 0, 0), (0, 0, msg.width, msg.height))
    if not full:
        raise ValueError(f"roi is x_offset {roi.x_offset}, y_offset {roi.y_offset}, width {roi.width}, "
                         f"height {roi.height}, expected the full image (all 0; a region of interest "
                         f"is not supported)")
    return Intrinsics.from_k(int(msg.width), int(msg.height), msg.K)


def path_message(path):
    """ur5_motion.JointPath (joint_names, positions N x 8, times N s) -> ur5_block_sorter/Path."""
    points = []
    for row, t in zip(path.positions, path.times):
        point = JointTrajectoryPoint()
        point.positions = [float(v) for v in row]
        point.time_from_start = rospy.Duration.from_sec(float(t))
        points.append(point)
    return Path(joint_names=list(path.joint_names), points=points)


def blocks_response(result):
    """The GetBlocks answer of a vision result (pipeline.VisionResult): the report's fields
    (poses in the world frame, yaw as a quaternion about z; class names; their number;
    finished), then each block's possible classes and every object seen."""
    response = GetBlocksResponse()
    for block in result.blocks:
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = block.position_m
        q = frames.yaw_to_quaternion(block.yaw_rad)
        pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = q
        response.poses.append(pose)
        response.blocks_id.append(block.class_name)
        response.possible_classes.append(BlockClasses(names=list(block.possible_classes or (block.class_name,))))
    response.n_blocks = len(result.blocks)
    response.finished = result.finished
    for obj in result.objects():
        response.objects.append(Point(*obj.centre_m))
        response.object_radii_m.append(obj.radius_m)
        response.object_notes.append(obj.note)
    return response


def _pose(position_m, yaw_rad: float) -> Pose:
    """A world pose: position (metres), orientation the yaw (rad) about world z."""
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position_m)
    q = frames.yaw_to_quaternion(float(yaw_rad))
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = q
    return pose


def strip_block_message(block) -> StripBlock:
    """A ur5_block_sorter/StripBlock of a vision.strip.StripBlock (offset yaw in degrees)."""
    return StripBlock(class_name=block.class_name, possible_classes=list(block.possible_classes),
                      pose=_pose(block.position_m, block.yaw_rad), fit_residual_m=float(block.fit_rms_m),
                      confidence=float(block.confidence), rule=block.rule, nearest_slot=int(block.nearest_slot),
                      offset_m=float(block.offset_m), offset_deg=float(np.degrees(block.offset_rad)),
                      fits_slot=bool(block.fits_slot))


def strip_response(result):
    """The GetStrip answer of a vision.strip.StripResult: the 11 slots in slot order (the class
    each is for, whether a block stands on it and that block), then the blocks on no slot."""
    response = GetStripResponse()
    for name, block in zip(block_classes.CLASS_NAMES, result.slots):
        response.slots.append(StripSlot(expected_class=name, occupied=block is not None,
                                        block=StripBlock() if block is None else strip_block_message(block)))
    response.off_slot = [strip_block_message(b) for b in result.off_slot]
    return response
