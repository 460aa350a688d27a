# A joint-space path for the arm and the gripper.
string[] joint_names                              # the 6 arm joints, then the gripper finger joint(s)
trajectory_msgs/JointTrajectoryPoint[] points     # positions for every joint, time_from_start
