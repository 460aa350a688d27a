"""ur5_block_sorter: a UR5 arm that sorts building blocks (vision, motion, client, simulation).

Subpackages and modules hold the algorithms and know nothing of rospy; the nodes in
scripts/ are thin wiring over them. `ur5_block_sorter.ur5_motion` is the compiled C++
motion core (pybind11), built into the catkin devel space by scripts/setup.
"""
