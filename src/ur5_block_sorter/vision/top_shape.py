"""The shape of a block's top, read from its points: where its studs stand.

Several classes share a footprint and a height and differ only by their top (block_shapes):
X1-Y2-Z2 (flat, a stud on each unit), its CHAMFER (one stud on one end, a slope on the other)
and its TWINFILLET (one stud in the middle, both ends rounded); X1-Y3-Z2 and X2-Y2-Z2 with their
FILLET (studs on one end, the other rounded). The detector tells them apart from a few pixels of
the top and confuses them most. The cloud tells them apart by the studs: they stand 19.5 mm
above the body, higher than anything else of a block, and each top has them in other places.

A point is a stud point when it stands at least STUD_LEVEL_FRACTION of a stud above the class's
body top (so on a stud's top or the upper part of its side; a body's top is never that high).
Along each axis of the fitted rectangle, the stud points span [lo, hi] (the STUD_SPAN_PERCENTILES
of their coordinate): a flat X1-Y2 top spans nearly the whole length (-26 .. 26 mm), a CHAMFER
one end (about 5 .. 26 mm, or mirrored), a TWINFILLET the middle (-10 .. 10 mm). Each class's
expected span comes from its stud centres and radius (block_shapes.stud_span_m), drawn in by
SPAN_INSET_M (points fill a disc, their percentiles stand inside its edge). The top reads as the
class among the block and its siblings whose expected spans lie nearest the observed ones.

The studs face the camera from above and are never hidden by a lower part, so a Z2 block shows
stud points from anywhere on the table; with fewer than MIN_STUD_POINTS (a block hidden behind
another, a cloud cut by the table's edge) no top is read, and a class that needs one fails.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import block_classes, block_shapes, world
from ur5_block_sorter.vision.vertices import wrap_half_pi

STUD_LEVEL_FRACTION: float = 0.5
STUD_SPAN_PERCENTILES: tuple[float, float] = (10.0, 90.0)
#: The expected span drawn in by this on each side (metres): the percentiles of points spread
#: over a stud's disc stand inside its edge.
SPAN_INSET_M: float = 0.004
MIN_STUD_POINTS: int = 8
#: A class's top is shown when its error is within this of the best class's (metres): where the
#: cloud cannot tell two tops apart (a far block, few stud points), the detector's class stands.
#: Two tops of one family differ by 30 mm or more in a perfect reading.
TOP_ERROR_MARGIN_M: float = 0.006


@dataclass(frozen=True)
class TopReading:
    """The stud points of a block and their span along the fitted rectangle's axes (metres,
    block frame of the fit: u along the yaw, v across)."""

    n_stud_points: int
    span_u_m: tuple[float, float]
    span_v_m: tuple[float, float]


def is_stud_point(points: np.ndarray, cls: block_classes.BlockClass) -> np.ndarray:
    """(N,) True where a world point (N, 3) stands on a stud of a block of class `cls`."""
    level = world.TABLE_TOP_Z_M + cls.height_m + STUD_LEVEL_FRACTION * block_classes.STUD_HEIGHT_M
    return np.asarray(points, float)[:, 2] > level


def read_top(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
             cls: block_classes.BlockClass) -> TopReading:
    """The stud points of the block at (centre_xy, yaw_rad) (world, metres, yaw of the long side)
    read as a block of class `cls` (its body height sets the stud level)."""
    pts = np.asarray(points, float)
    studs = pts[is_stud_point(pts, cls)]
    if len(studs) < MIN_STUD_POINTS:
        return TopReading(len(studs), (math.nan, math.nan), (math.nan, math.nan))
    rel = studs[:, :2] - np.asarray(centre_xy, float)[:2]
    axis_u = np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
    axis_v = np.array([-axis_u[1], axis_u[0]])
    lo, hi = STUD_SPAN_PERCENTILES
    u, v = rel @ axis_u, rel @ axis_v
    return TopReading(len(studs), tuple(np.percentile(u, [lo, hi])), tuple(np.percentile(v, [lo, hi])))


def _expected_spans(cls: block_classes.BlockClass) -> tuple[tuple[float, float], tuple[float, float]]:
    """Expected (span along the long side x, span across y) of the stud points of `cls`."""
    x0, x1 = block_shapes.stud_span_m(cls)
    ys = [y for _, y in block_shapes.stud_centres_m(cls)]
    r = block_classes.STUD_RADIUS_M
    y0, y1 = min(ys) - r, max(ys) + r
    return (x0 + SPAN_INSET_M, x1 - SPAN_INSET_M), (y0 + SPAN_INSET_M, y1 - SPAN_INSET_M)


def _span_error(observed: tuple[float, float], expected: tuple[float, float]) -> float:
    """Distance between an observed and an expected span, either way round (metres)."""
    o0, o1 = observed
    e0, e1 = expected
    return min(abs(o0 - e0) + abs(o1 - e1), abs(o0 + e1) + abs(o1 + e0))


def top_error_m(reading: TopReading, cls: block_classes.BlockClass) -> tuple[float, bool]:
    """(how far the reading's spans lie from those of `cls`, metres; True when the class's long
    side x lies along the fit's v axis: a square whose studs say its axes are the other way)."""
    ex, ey = _expected_spans(cls)
    along = _span_error(reading.span_u_m, ex) + _span_error(reading.span_v_m, ey)
    if cls.nx != cls.ny:
        return along, False
    across = _span_error(reading.span_v_m, ex) + _span_error(reading.span_u_m, ey)
    return (across, True) if across < along else (along, False)


def siblings(cls: block_classes.BlockClass) -> list[block_classes.BlockClass]:
    """The other classes of this footprint and height: they differ from it by their top only."""
    return [other for other in block_classes.BLOCK_CLASSES
            if other.name != cls.name and (other.nx, other.ny, other.nz) == (cls.nx, cls.ny, cls.nz)]


def shape_tells_apart(cls: block_classes.BlockClass) -> bool:
    """True when another class has this footprint and height with another top: only then is
    the top checked."""
    return bool(siblings(cls))


def top_errors_m(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
                 cls: block_classes.BlockClass) -> dict[str, float] | None:
    """{class name: top error (metres)} of `cls` and its siblings read at the fitted pose; None
    when the points show too few stud points to tell."""
    reading = read_top(points, centre_xy, yaw_rad, cls)
    if reading.n_stud_points < MIN_STUD_POINTS:
        return None
    return {c.name: top_error_m(reading, c)[0] for c in [cls] + siblings(cls)}


def top_class(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
              cls: block_classes.BlockClass) -> block_classes.BlockClass | None:
    """Among `cls` and its siblings, the class whose studs the points show best; None when they
    show too few stud points to tell."""
    errors = top_errors_m(points, centre_xy, yaw_rad, cls)
    return None if errors is None else block_classes.block_class(min(errors, key=errors.get))


def top_matches(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
                cls: block_classes.BlockClass) -> bool:
    """True when the points show the studs of `cls` (its error within TOP_ERROR_MARGIN_M of the
    best of its family), or when the top does not matter for this class (`shape_tells_apart`)."""
    if not shape_tells_apart(cls):
        return True
    errors = top_errors_m(points, centre_xy, yaw_rad, cls)
    return errors is not None and errors[cls.name] <= min(errors.values()) + TOP_ERROR_MARGIN_M


def slope_yaw_rad(points: np.ndarray, centre_xy: np.ndarray, yaw_rad: float,
                  cls: block_classes.BlockClass) -> float:
    """For a square block with a sloped top (X2-Y2-Z2-FILLET): the yaw (rad, [-pi/2, pi/2)) of
    its local x, the axis its slope runs along (its studs stand on one half of it). The
    footprint alone gives the yaw modulo pi/2; the gripper must close across the slope, not along
    it (one pad would meet only the low end's short face). `yaw_rad` itself when the studs
    cannot be read."""
    reading = read_top(points, centre_xy, yaw_rad, cls)
    if reading.n_stud_points < MIN_STUD_POINTS:
        return wrap_half_pi(yaw_rad)
    _, swapped = top_error_m(reading, cls)
    return wrap_half_pi(yaw_rad + (math.pi / 2 if swapped else 0.0))
