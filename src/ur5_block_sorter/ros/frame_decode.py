"""sensor_msgs/Image and sensor_msgs/PointCloud2 to numpy, with numpy alone (no cv_bridge, no rospy).

The functions take the message objects (anything with the messages' attributes) and raise
ValueError with a message that says what is wrong, which the node turns into a ServiceException.
"""
from __future__ import annotations

import numpy as np

#: PointCloud2 PointField datatypes -> numpy type codes.
_POINTFIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def image_to_rgb(msg) -> np.ndarray:
    """(H, W, 3) uint8 RGB of an rgb8 / bgr8 / rgba8 / bgra8 image message."""
    encoding = str(msg.encoding).lower()
    channels = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}.get(encoding)
    if channels is None:
        raise ValueError(f"image encoding {msg.encoding!r} not supported (rgb8, bgr8, rgba8, bgra8)")
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height <= 0 or width <= 0:
        raise ValueError(f"empty image ({width}x{height})")
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, (bytes, bytearray)) else msg.data,
                         dtype=np.uint8)
    if step < width * channels or data.size < step * height:
        raise ValueError(f"image data too short: {data.size} bytes for {width}x{height} {encoding} "
                         f"with step {step}")
    img = data[:step * height].reshape(height, step)[:, :width * channels].reshape(height, width, channels)
    if encoding.startswith("bgr"):
        img = img[..., [2, 1, 0]]
    else:
        img = img[..., :3]
    return np.ascontiguousarray(img)


def cloud_to_xyz(msg) -> np.ndarray:
    """(H, W, 3) float32 points (message frame, metres) of an organised PointCloud2.

    ValueError if a field x, y or z is missing, the cloud is not organised (height 1), or the
    data does not hold height x row_step bytes."""
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in ("x", "y", "z") if n not in fields]
    if missing:
        raise ValueError(f"point cloud has no field(s) {', '.join(missing)} "
                         f"(fields: {', '.join(fields) or 'none'})")
    height, width = int(msg.height), int(msg.width)
    if height <= 1:
        raise ValueError(f"point cloud is not organised (height {height}, width {width}); "
                         "an organised H x W cloud is needed")
    point_step, row_step = int(msg.point_step), int(msg.row_step)
    data = msg.data if isinstance(msg.data, (bytes, bytearray)) else bytes(msg.data)
    if row_step < width * point_step or len(data) < height * row_step:
        raise ValueError(f"point cloud data too short: {len(data)} bytes for {width}x{height}, "
                         f"point_step {point_step}, row_step {row_step}")
    endian = ">" if msg.is_bigendian else "<"
    view = _float32_xyz_view(data, fields, height, width, point_step, row_step, endian)
    if view is not None:
        return view
    formats = []
    for name in ("x", "y", "z"):
        f = fields[name]
        if f.datatype not in _POINTFIELD_TYPES:
            raise ValueError(f"field {name} has unknown datatype {f.datatype}")
        formats.append(endian + _POINTFIELD_TYPES[f.datatype])
    dtype = np.dtype({"names": ["x", "y", "z"], "formats": formats,
                      "offsets": [fields[n].offset for n in ("x", "y", "z")], "itemsize": point_step})
    raw = np.frombuffer(data, dtype=np.uint8, count=height * row_step).reshape(height, row_step)
    rows = np.ascontiguousarray(raw[:, :width * point_step]).view(dtype).reshape(height, width)
    return np.stack([rows["x"], rows["y"], rows["z"]], axis=-1).astype(np.float32)


def _float32_xyz_view(data: bytes, fields: dict, height: int, width: int, point_step: int,
                      row_step: int, endian: str) -> np.ndarray | None:
    """The common layout (x, y, z float32, consecutive, in the machine's byte order: what a
    ZED and the simulation send) as a read-only (H, W, 3) view into the message's bytes:
    no copy of the 15 MB a 1280 x 720 cloud holds. None for any other layout."""
    x, y, z = fields["x"], fields["y"], fields["z"]
    native = "<" if np.little_endian else ">"
    if endian != native or any(f.datatype != 7 for f in (x, y, z)):
        return None
    if (y.offset, z.offset) != (x.offset + 4, x.offset + 8) or x.offset % 4 or point_step % 4 or row_step % 4:
        return None
    return np.ndarray((height, width, 3), dtype=np.float32, buffer=data, offset=x.offset,
                      strides=(row_step, point_step, 4))
