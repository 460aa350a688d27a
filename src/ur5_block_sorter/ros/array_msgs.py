"""sensor_msgs Image and PointCloud2 whose `data` is a numpy array, serialized with one copy.

genpy serializes a `uint8[]` field given as bytes by packing it with struct (a copy) into the
buffer (another copy), and the caller first makes the bytes from its array (a third). For the
simulation's 1280 x 720 frames (a 14.7 MB cloud, a 2.8 MB image) those copies took about 50 ms
of the simulation loop per frame; written straight from the array's memory they take about 12.
The messages are the standard types (same _type and md5sum, byte for byte the same on the wire);
only the publisher's side differs. No rospy here: sim_node publishes them.
"""
from __future__ import annotations

import io
import struct

import numpy as np
from sensor_msgs.msg import Image, PointCloud2


def _serialize_with_array(msg, buff, tail_bytes: int) -> None:
    """Serialize `msg` (its fields, `data` left empty) with msg.array as the data field, which
    is followed by `tail_bytes` bytes of other fields in the message's layout."""
    array = np.ascontiguousarray(msg.array)
    msg.data = b""
    head = io.BytesIO()
    type(msg).__mro__[1].serialize(msg, head)   # the standard message's serializer
    raw = head.getvalue()
    cut = len(raw) - 4 - tail_bytes               # where the empty data's uint32 length starts
    buff.write(raw[:cut])
    buff.write(struct.pack("<I", array.nbytes))
    buff.write(memoryview(array).cast("B"))
    buff.write(raw[len(raw) - tail_bytes:])


class ArrayImage(Image):
    """An Image whose pixels are `array` (uint8, C order, `height` x `step` bytes)."""

    def serialize(self, buff) -> None:
        _serialize_with_array(self, buff, tail_bytes=0)       # data is the last field


class ArrayPointCloud2(PointCloud2):
    """A PointCloud2 whose points are `array` (C order, `row_step` x `height` bytes)."""

    def serialize(self, buff) -> None:
        _serialize_with_array(self, buff, tail_bytes=1)       # is_dense (bool) follows data


def array_image(array: np.ndarray, **fields) -> ArrayImage:
    """An ArrayImage of `array` with the given Image fields (height, width, encoding, step, ...)."""
    msg = ArrayImage(**fields)
    msg.array = array
    return msg


def array_cloud(array: np.ndarray, **fields) -> ArrayPointCloud2:
    """An ArrayPointCloud2 of `array` with the given PointCloud2 fields."""
    msg = ArrayPointCloud2(**fields)
    msg.array = array
    return msg
