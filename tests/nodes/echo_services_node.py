#!/usr/bin/env python3
"""A test-only node for the harness: serves GetBlocks on /harness/get_blocks with two
fixed blocks, and MovementHandler on /harness/movement that echoes the request into a
one-point Path (positions = x, y, z of the pose, then len(block_id)). A block_id of
"bad" fails the call with a message, as real services must."""
import rospy
from geometry_msgs.msg import Pose
from trajectory_msgs.msg import JointTrajectoryPoint

from ur5_block_sorter.msg import Path
from ur5_block_sorter.srv import (GetBlocks, GetBlocksResponse, MovementHandler,
                                  MovementHandlerResponse)


def get_blocks(_req):
    poses = []
    for x, y in ((0.3, 0.5), (0.7, 0.6)):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = x, y, 0.89
        pose.orientation.w = 1.0
        poses.append(pose)
    return GetBlocksResponse(poses=poses, blocks_id=["X1-Y1-Z2", "X2-Y2-Z2"], n_blocks=2,
                             finished=False)


def movement(req):
    if req.block_id == "bad":
        raise rospy.ServiceException("block_id 'bad' is refused by the harness node")
    point = JointTrajectoryPoint()
    p = req.pose.position
    point.positions = [p.x, p.y, p.z, float(len(req.block_id))]
    point.time_from_start = rospy.Duration(1.5)
    return MovementHandlerResponse(path=Path(joint_names=["x", "y", "z", "n"], points=[point]))


def main():
    rospy.init_node("echo_services")
    rospy.Service("/harness/get_blocks", GetBlocks, get_blocks)
    rospy.Service("/harness/movement", MovementHandler, movement)
    rospy.spin()


if __name__ == "__main__":
    main()
