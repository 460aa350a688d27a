"""What only the tests and the benchmarks use: synthetic camera frames with an oracle detector
(synthetic), a scripted pick-and-place on the ground truth (oracle), generators of hostile
requests (hostile) and a rostest-style harness of a private roscore and node processes
(ros_harness). Nothing else in the package imports this subpackage: vision, movement and the
client never read the simulation's ground truth."""
