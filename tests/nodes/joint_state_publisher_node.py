#!/usr/bin/env python3
"""Test-only node: publishes a fixed sensor_msgs/JointState (6 arm + 2 finger joints, in a
shuffled order to exercise matching by name) on ur5/joint_states (relative: /ur5/joint_states
in the root namespace) at 50 Hz (wall time).

argv: q1 .. q6 f_left f_right (rad, m); defaults to world.HOME_Q_RAD with closed fingers."""
import sys

import rospy
from sensor_msgs.msg import JointState

from ur5_block_sorter import world
from ur5_block_sorter.motion.joint_state import JOINT_NAMES
from ur5_block_sorter.ros.names import JOINT_STATES


def main():
    rospy.init_node("test_joint_state_publisher")
    values = [float(v) for v in sys.argv[1:9]] if len(sys.argv) >= 9 else list(world.HOME_Q_RAD) + [0.0, 0.0]
    names = list(JOINT_NAMES)
    order = [7, 2, 0, 5, 1, 6, 4, 3]
    pub = rospy.Publisher(JOINT_STATES, JointState, queue_size=1)
    msg = JointState(name=[names[i] for i in order], position=[values[i] for i in order])
    timer = rospy.Timer(rospy.Duration(0.02), lambda _e: pub.publish(msg))
    rospy.on_shutdown(timer.shutdown)
    rospy.spin()


if __name__ == "__main__":
    main()
