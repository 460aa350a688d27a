"""Image and PointCloud2 serialized from numpy arrays: the same bytes as the standard messages."""
from __future__ import annotations

import io

import numpy as np
import pytest

sensor_msgs = pytest.importorskip("sensor_msgs.msg")

from ur5_block_sorter.ros.array_msgs import array_cloud, array_image  # noqa: E402


def _bytes(msg) -> bytes:
    buff = io.BytesIO()
    msg.serialize(buff)
    return buff.getvalue()


def test_array_image_serializes_like_the_standard_image():
    rgb = np.random.default_rng(0).integers(0, 255, size=(6, 5, 3), dtype=np.uint8)
    fields = dict(height=6, width=5, encoding="rgb8", is_bigendian=0, step=15)
    fast = array_image(rgb, **fields)
    fast.header.frame_id = "cam"
    ref = sensor_msgs.Image(data=rgb.tobytes(), **fields)
    ref.header.frame_id = "cam"
    assert _bytes(fast) == _bytes(ref)
    back = sensor_msgs.Image()
    back.deserialize(_bytes(fast))
    assert back.data == rgb.tobytes() and back.header.frame_id == "cam"
    assert fast._type == "sensor_msgs/Image" and fast._md5sum == ref._md5sum


@pytest.mark.parametrize("is_dense", [False, True])
def test_array_cloud_serializes_like_the_standard_cloud(is_dense):
    pts = np.random.default_rng(1).normal(size=(4, 3, 4)).astype(np.float32)
    pf = [sensor_msgs.PointField(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
    fields = dict(height=4, width=3, is_bigendian=False, point_step=16, row_step=48, is_dense=is_dense, fields=pf)
    fast = array_cloud(pts, **fields)
    ref = sensor_msgs.PointCloud2(data=pts.tobytes(), **fields)
    assert _bytes(fast) == _bytes(ref)
    back = sensor_msgs.PointCloud2()
    back.deserialize(_bytes(fast))
    assert back.is_dense is is_dense
    assert np.array_equal(np.frombuffer(back.data, np.float32).reshape(4, 3, 4), pts)


def test_a_non_contiguous_array_is_written_in_c_order():
    pts = np.arange(2 * 3 * 4, dtype=np.float32).reshape(3, 2, 4).transpose(1, 0, 2)
    fast = array_cloud(pts, height=2, width=3, point_step=16, row_step=48)
    ref = sensor_msgs.PointCloud2(height=2, width=3, point_step=16, row_step=48, data=np.ascontiguousarray(pts).tobytes())
    assert _bytes(fast) == _bytes(ref)
