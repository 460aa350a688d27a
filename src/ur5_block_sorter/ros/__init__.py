"""The ROS side of the nodes: message conversions and (as they move out of scripts/) the node
classes. The only subpackage that imports ROS message types; the algorithms know nothing of it."""
