"""The client's cascade vision -> movement -> robot, free of ROS (scripts/client_node wires it)."""
from ur5_block_sorter.client.cascade import (BlockRecord, Cascade, CascadeConfig, DetectedBlock,
                                             EpisodeResult, Execution, ExecutionFailed, PlanFailed,
                                             RobotStopped, VisionAnswer, VisionFailed)

__all__ = ["BlockRecord", "Cascade", "CascadeConfig", "DetectedBlock", "EpisodeResult", "Execution",
           "ExecutionFailed", "PlanFailed", "RobotStopped", "VisionAnswer", "VisionFailed"]
