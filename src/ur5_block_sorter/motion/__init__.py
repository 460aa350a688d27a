"""Python helpers around the C++ motion core (`ur5_block_sorter.ur5_motion`); no rospy.

`request` turns a world-frame block pose (as GetBlocks returns it) into the planner's base-frame
request and validates it; `planning` calls the C++ planner and measures a planned path
(tracking error, joint speeds, tool heights); `joint_state` picks the arm and finger joints out
of a JointState by name.
"""
