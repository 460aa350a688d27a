"""sensor_msgs Image / PointCloud2 to numpy (ros.frame_decode), on hand-made messages."""
from __future__ import annotations

import numpy as np
import pytest
from sensor_msgs.msg import Image, PointCloud2, PointField

from ur5_block_sorter.ros import frame_decode


def _cloud(points: np.ndarray, names=("x", "y", "z", "rgb"), pad_row: int = 0, big_endian: bool = False):
    h, w = points.shape[:2]
    msg = PointCloud2(height=h, width=w, is_bigendian=big_endian, point_step=16, is_dense=False)
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate(names)]
    msg.row_step = 16 * w + pad_row
    buf = np.zeros((h, 16 * w + pad_row), np.uint8)
    data = np.zeros((h, w, 4), (">f4" if big_endian else "<f4"))
    data[..., :3] = points
    buf[:, :16 * w] = data.view(np.uint8).reshape(h, 16 * w)
    msg.data = buf.tobytes()
    return msg


def test_cloud_fields_are_read_by_offset_with_padded_rows_and_either_endianness():
    pts = np.random.default_rng(0).normal(size=(4, 5, 3)).astype(np.float32)
    pts[1, 2] = np.nan
    for big in (False, True):
        out = frame_decode.cloud_to_xyz(_cloud(pts, pad_row=8, big_endian=big))
        assert out.shape == (4, 5, 3) and out.dtype == np.float32
        np.testing.assert_array_equal(np.isnan(out), np.isnan(pts))
        np.testing.assert_allclose(out[~np.isnan(out)], pts[~np.isnan(pts)])


def test_the_common_layout_is_read_without_a_copy_and_matches_the_general_path():
    pts = np.random.default_rng(2).normal(size=(3, 4, 3)).astype(np.float32)
    msg = _cloud(pts, pad_row=8)
    fast = frame_decode.cloud_to_xyz(msg)
    assert not fast.flags.owndata and not fast.flags.writeable   # a view into msg.data
    np.testing.assert_array_equal(fast, pts)
    swapped = _cloud(pts[..., [1, 0, 2]], names=("y", "x", "z", "rgb"))   # not consecutive x, y, z
    general = frame_decode.cloud_to_xyz(swapped)
    assert general.flags.owndata
    np.testing.assert_array_equal(general, fast)


def test_cloud_with_fields_in_another_order_is_read_by_name():
    pts = np.arange(2 * 3 * 3, dtype=np.float32).reshape(2, 3, 3)
    msg = _cloud(pts[..., [2, 0, 1]], names=("z", "x", "y", "rgb"))
    np.testing.assert_allclose(frame_decode.cloud_to_xyz(msg), pts)


def test_bad_clouds_say_what_is_wrong():
    pts = np.zeros((2, 3, 3), np.float32)
    with pytest.raises(ValueError, match=r"no field\(s\) z"):
        frame_decode.cloud_to_xyz(_cloud(pts, names=("x", "y", "intensity", "rgb")))
    flat = _cloud(pts.reshape(1, 6, 3))
    with pytest.raises(ValueError, match="not organised"):
        frame_decode.cloud_to_xyz(flat)
    short = _cloud(pts)
    short.data = short.data[:-10]
    with pytest.raises(ValueError, match="too short"):
        frame_decode.cloud_to_xyz(short)


def test_images_in_rgb8_and_bgr8_give_rgb_and_others_are_refused():
    rgb = np.random.default_rng(1).integers(0, 255, size=(3, 4, 3), dtype=np.uint8)
    msg = Image(height=3, width=4, encoding="rgb8", step=12 + 4, data=np.pad(rgb.reshape(3, 12), ((0, 0), (0, 4))).tobytes())
    np.testing.assert_array_equal(frame_decode.image_to_rgb(msg), rgb)
    bgr = Image(height=3, width=4, encoding="bgr8", step=12, data=rgb[..., ::-1].tobytes())
    np.testing.assert_array_equal(frame_decode.image_to_rgb(bgr), rgb)
    with pytest.raises(ValueError, match="mono16"):
        frame_decode.image_to_rgb(Image(height=3, width=4, encoding="mono16", step=8, data=bytes(24)))
