"""Every topic and service name the nodes use, in one place.

The names are RELATIVE, as ROS users expect: a node resolves them in its own namespace and
applies the remappings it is given, so that the whole system can run under a namespace
(`roslaunch ... __ns:=arm2`, `<group ns="arm2">`, ROS_NAMESPACE=arm2) and any one name can be
remapped (`ur5/joint_states:=/other/joint_states`). In the root namespace, without remapping,
each resolves to "/" + the name: exactly the absolute names of docs/interface.md (SPEC.md's).

A few names stay ABSOLUTE because ROS makes them global by convention: /clock (every node's
simulated time), /tf and /tf_static (one transform tree per master) and /rosout, /rosout_agg
(the log aggregator's). GLOBAL_NAMES lists them.

What talks to a default system from outside it (scripts/start_system, ur5_block_sorter.system,
the tests) uses in_root(name): the name as it resolves in the root namespace.

No ROS import here: plain strings, usable without a master.
"""
from __future__ import annotations

# --- topics: the robot and its camera (SPEC.md) -------------------------------------------
#: sensor_msgs/JointState: the 6 arm + 2 finger joints, by name (sim_node or the robot publishes)
JOINT_STATES = "ur5/joint_states"
#: std_msgs/Float64MultiArray: position set-points, 6 arm joints (rad) then 2 fingers (m)
JOINT_COMMAND = "ur5/joint_group_pos_controller/command"
#: trajectory_msgs/JointTrajectory: a path for the arm to follow on its own clock (the joints by name)
JOINT_TRAJECTORY = "ur5/pos_joint_traj_controller/command"
#: sensor_msgs/Image (rgb8): the ZED's left camera image
CAMERA_IMAGE = "ur5/zed_node/left/image_rect_color"
#: sensor_msgs/CameraInfo: the pinhole model of CAMERA_IMAGE
CAMERA_INFO = "ur5/zed_node/left/camera_info"
#: sensor_msgs/PointCloud2: the organised cloud of CAMERA_IMAGE (x, y, z, rgb; the optical frame)
POINT_CLOUD = "ur5/zed_node/point_cloud/cloud_registered"

# --- topics: the project's own -------------------------------------------------------------
#: sensor_msgs/Image (rgb8, latched): vision_node's detections of its last request, drawn
VISION_DEBUG_IMAGE = "vision/debug_image"
#: ur5_block_sorter/Path: every path movement_node served, on any of its services
MOVEMENT_PATHS = "movement/paths"
#: visualization_msgs/MarkerArray (latched): what vision returned on its last /vision and
#: vision/strip answers, the strip's slots and the look-again spots (world frame)
VISION_MARKERS = "vision/markers"
#: nav_msgs/Path (latched): the TCP's way through the last path movement_node served (world frame)
MOVEMENT_TOOL_PATH = "movement/tool_path"

# --- services --------------------------------------------------------------------------------
#: ur5_block_sorter/GetBlocks: the blocks vision returns this round (vision_node)
VISION = "vision"
#: ur5_block_sorter/GetStrip: what stands in each slot of the elevated strip (vision_node)
VISION_STRIP = "vision/strip"
#: ur5_block_sorter/MovementHandler: a block's path to its slot from the latest joint state
MOVEMENT_HANDLER = "movement_handler"
#: ur5_block_sorter/MovementHandlerFrom: the same from given start positions
MOVEMENT_HANDLER_FROM = "movement_handler_from"
#: ur5_block_sorter/MovementHandlerTo: the same, set down at a given place instead of its slot
MOVEMENT_HANDLER_TO = "movement_handler_to"
#: ur5_block_sorter/SimReset: a new scene (sim_node)
SIM_RESET = "sim/reset"
#: ur5_block_sorter/SimGroundTruth: every block's class and pose (tests and evaluation only)
SIM_GROUND_TRUTH = "sim/ground_truth"
#: ur5_block_sorter/SimPushBlock: a knock or a teleport of one block (sim_node)
SIM_PUSH_BLOCK = "sim/push_block"

# --- global by ROS convention: absolute on purpose -------------------------------------------
#: rosgraph_msgs/Clock: simulated time (sim_node publishes; every node with use_sim_time reads)
CLOCK = "/clock"
#: tf2_msgs/TFMessage: the robot's links, parent -> child (sim_node, while someone listens)
TF = "/tf"
#: tf2_msgs/TFMessage (latched): world -> the camera's optical frame and the robot's base_link
TF_STATIC = "/tf_static"
#: rosgraph_msgs/Log: every node's log messages (rospy publishes; rosout_node subscribes)
ROSOUT = "/rosout"
#: rosgraph_msgs/Log: /rosout republished by rosout_node
ROSOUT_AGG = "/rosout_agg"

# ---- parameters ----
#: The robot's URDF, set by sim_node from the model it loads (RViz's RobotModel, robot tools).
ROBOT_DESCRIPTION = "robot_description"

#: The names that stay absolute (ROS conventions), the only absolute ones here.
GLOBAL_NAMES: tuple[str, ...] = (CLOCK, TF, TF_STATIC, ROSOUT, ROSOUT_AGG)

#: Every topic here, and every service (relative ones as written).
TOPICS: tuple[str, ...] = (JOINT_STATES, JOINT_COMMAND, JOINT_TRAJECTORY, CAMERA_IMAGE, CAMERA_INFO, POINT_CLOUD,
                           VISION_DEBUG_IMAGE, MOVEMENT_PATHS, VISION_MARKERS, MOVEMENT_TOOL_PATH, CLOCK, TF, TF_STATIC, ROSOUT, ROSOUT_AGG)
SERVICES: tuple[str, ...] = (VISION, VISION_STRIP, MOVEMENT_HANDLER, MOVEMENT_HANDLER_FROM, MOVEMENT_HANDLER_TO,
                             SIM_RESET, SIM_GROUND_TRUTH, SIM_PUSH_BLOCK)
#: Every parameter on the graph (not a node's private one) set by a node here.
PARAMETERS: tuple[str, ...] = (ROBOT_DESCRIPTION,)


def in_root(name: str) -> str:
    """`name` resolved in the root namespace without remapping ("ur5/joint_states" ->
    "/ur5/joint_states"; a global name stays as it is): how a launcher or a test that talks
    to a default system names it."""
    return name if name.startswith("/") else "/" + name
