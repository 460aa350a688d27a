"""The camera's intrinsics, one type for every part of the project (no ROS here).

`Intrinsics(width, height, fx, fy, cx, cy)`: the image size and the pinhole in pixels, the
model every producer and consumer of camera frames shares (the simulation, the synthetic ray
caster, the vision pipeline, sensor_msgs/CameraInfo through ros.messages).

`intrinsics_for_image` is the vision node's decision of which intrinsics go with an image: the
camera's own calibration (its latest CameraInfo) when it matches the image, SPEC's ZED camera
when the camera never sent one, a refusal naming what is wrong otherwise.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ur5_block_sorter import frames

#: The largest image side (pixels) taken as a camera's; 1 is the smallest.
MAX_SIZE_PX: int = 10000


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera's image size (pixels) and intrinsics (pixels; square or not).

    A point (x, y, z) of the camera optical frame (x right, y down, z forward, metres) is seen
    at u = fx x / z + cx, v = fy y / z + cy. u, v are in whatever pixel coordinates the frame's
    producer uses, the same for its image and its cloud (points_cam[v, u] belongs to the
    pixel of index (u, v)):

    - the simulation (sim.camera, `zed_left`) and sensor_msgs/CameraInfo (ROS, OpenCV) put a
      pixel's centre at its integer index: cx = W/2 - 1/2 for a centred principal point;
    - the synthetic ray caster (testing.synthetic) puts it at index + 1/2: cx = W/2.

    The consumers (fusion, possible_classes, debug_draw) use the formula as it is, so a frame
    and its intrinsics must come from the same producer.

    The constructor takes any numbers; `problem()` says whether they are usable, and the
    readers of outside data (`from_k`, ros.messages.intrinsics_from_camera_info) refuse what
    is not.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, numbers.Integral) and not isinstance(value, bool):
                object.__setattr__(self, name, int(value))
        for name in ("fx", "fy", "cx", "cy"):
            value = getattr(self, name)
            if isinstance(value, numbers.Real) and not isinstance(value, bool):
                object.__setattr__(self, name, float(value))

    @classmethod
    def zed_left(cls, width: int, height: int) -> "Intrinsics":
        """SPEC.md's ZED left camera rendered width x height: fx = fy =
        frames.camera_focal_px(width), the principal point at the image centre with pixel
        centres at integer indices (cx = W/2 - 1/2, cy = H/2 - 1/2)."""
        f = frames.camera_focal_px(width)
        return cls(width, height, f, f, width / 2 - 0.5, height / 2 - 0.5)

    @classmethod
    def from_k(cls, width: int, height: int, k: Sequence[float]) -> "Intrinsics":
        """The intrinsics of a camera matrix K given as the 9 numbers of a row-major 3 x 3
        (sensor_msgs/CameraInfo's K) for an image width x height. ValueError, with a message
        naming the entry, its value and what is expected, unless K is
        [fx 0 cx; 0 fy cy; 0 0 1] with usable numbers (`problem`)."""
        try:
            values = np.asarray(k, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"K must be 9 numbers (row-major 3 x 3), got {k!r}") from None
        if values.size != 9:
            raise ValueError(f"K must be 9 numbers (row-major 3 x 3), got {values.size}")
        if not np.all(np.isfinite(values)):
            bad = int(np.flatnonzero(~np.isfinite(values))[0])
            raise ValueError(f"K[{bad // 3}][{bad % 3}] is {values[bad]}, expected a finite number")
        if not np.any(values):
            raise ValueError("K is all zeros (the camera is not calibrated), expected "
                             "[fx 0 cx; 0 fy cy; 0 0 1]")
        for index, expected, what in ((1, 0.0, "skew"), (3, 0.0, ""), (6, 0.0, ""), (7, 0.0, ""), (8, 1.0, "")):
            if abs(values[index] - expected) > 1e-9:
                label = f"K[{index // 3}][{index % 3}]" + (f" ({what})" if what else "")
                raise ValueError(f"{label} is {values[index]:g}, expected {expected:g} "
                                 f"(K must be [fx 0 cx; 0 fy cy; 0 0 1])")
        intrinsics = cls(width, height, float(values[0]), float(values[4]), float(values[2]), float(values[5]))
        problem = intrinsics.problem()
        if problem is not None:
            raise ValueError(problem)
        return intrinsics

    def k(self) -> list[float]:
        """The camera matrix K as 9 numbers, row-major (sensor_msgs/CameraInfo's K)."""
        return [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Pixel coordinates (..., 2) = (u, v) of points (..., 3) of the camera optical frame."""
        p = np.asarray(points_cam, dtype=float)
        return np.stack([self.fx * p[..., 0] / p[..., 2] + self.cx,
                         self.fy * p[..., 1] / p[..., 2] + self.cy], axis=-1)

    def problem(self) -> str | None:
        """None when the numbers are usable; else a message naming the field, its value and
        the allowed range: width and height integers in 1 .. MAX_SIZE_PX, fx and fy finite and
        > 0, the principal point finite and outside the image by at most the image's size
        (cx in [-W, 2W], cy in [-H, 2H])."""
        for name in ("width", "height"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or not 1 <= value <= MAX_SIZE_PX:
                return f"image {name} {value!r} px is not usable (allowed: an integer 1 to {MAX_SIZE_PX})"
        for name in ("fx", "fy"):
            value = getattr(self, name)
            if not isinstance(value, float) or not math.isfinite(value) or value <= 0:
                return f"focal length {name} {value!r} px is not usable (allowed: finite and > 0)"
        for name, size, side in (("cx", self.width, "width"), ("cy", self.height, "height")):
            value = getattr(self, name)
            if not isinstance(value, float) or not math.isfinite(value) or not -size <= value <= 2 * size:
                return (f"principal point {name} {value!r} px is not usable (allowed: finite, "
                        f"{-size} to {2 * size}: outside the image by at most its {side} {size} px)")
        return None


def intrinsics_for_image(latest: Intrinsics | str | None, width: int, height: int,
                         source: str = "camera_info") -> tuple[Intrinsics, bool]:
    """The intrinsics of an image width x height, and whether they are assumed.

    latest: the camera's latest calibration (the last CameraInfo received, as Intrinsics), or
    the reason that last one was refused (a str: ros.messages.intrinsics_from_camera_info's
    message), or None when the camera never sent one. `source` names it in the messages.

    - None: SPEC's ZED camera, Intrinsics.zed_left(width, height), assumed (True);
    - Intrinsics of the image's size: those (False);
    - anything else (refused, another size, unusable): ValueError naming the field, its value
      and what was expected; the frame is not served with intrinsics that are not its own.
    """
    if latest is None:
        return Intrinsics.zed_left(width, height), True
    if isinstance(latest, str):
        raise ValueError(f"{source} refused: {latest}")
    for name, value, expected in (("width", latest.width, width), ("height", latest.height, height)):
        if value != expected:
            raise ValueError(f"{source} {name} is {value} px, expected the image's {expected} px "
                             f"(the calibration is of a {latest.width} x {latest.height} image, "
                             f"the image is {width} x {height})")
    problem = latest.problem()
    if problem is not None:
        raise ValueError(f"{source} refused: {problem}")
    return latest, False
