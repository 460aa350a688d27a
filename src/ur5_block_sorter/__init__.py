"""ur5_block_sorter: a UR5 arm that sorts building blocks (vision, motion, client, simulation).

Subpackages and modules hold the algorithms and know nothing of rospy, except `ros/`, which
holds the nodes' servers, the client's robot and every message conversion; the nodes in
scripts/ are argument parsing and wiring over it. `ur5_block_sorter.ur5_motion` is the compiled C++
motion core (pybind11), built into the catkin devel space by scripts/setup.
"""
