"""numpy <-> ROS message payloads for the simulation node, without importing rospy.

Only byte layouts live here (the node fills the message classes): the organised
PointCloud2 of SPEC.md has fields x, y, z, rgb (float32 each, 16 bytes per point, rgb packed
as 0x00RRGGBB in the float's bits), NaN where nothing is seen.
"""
from __future__ import annotations

import numpy as np

CLOUD_POINT_STEP = 16
#: (name, byte offset) of the cloud's float32 fields (sensor_msgs/PointField.FLOAT32 = 7).
CLOUD_FIELDS = (("x", 0), ("y", 4), ("z", 8), ("rgb", 12))


def cloud_from_bytes(data: bytes, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """An organised x, y, z, rgb float32 cloud's row-major bytes (CLOUD_FIELDS) -> ((H, W, 3)
    float32 points, (H, W, 3) uint8 rgb)."""
    buf = np.frombuffer(data, np.float32).reshape(height, width, 4)
    packed = buf[..., 3].copy().view(np.uint32)
    rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], -1).astype(np.uint8)
    return buf[..., :3].copy(), rgb
