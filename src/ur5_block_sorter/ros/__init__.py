"""The ROS side of the nodes, and the one room where ROS messages are encoded and decoded:
the node servers (sim_server, vision_server, movement_server), the client's robot and service
calls (robot, client_services), the services' messages (messages), camera frames to numpy
(frame_decode), the simulation's cloud layout (cloud_layout) and its one-copy Image and
PointCloud2 (array_msgs), the names of the graph (names), and the nodes' heap setting for
frame-sized buffers (large_buffers). The only subpackage that imports ROS message types; the
algorithms know nothing of it."""
