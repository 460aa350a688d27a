"""What vision returned, as shapes to draw in a 3-D viewer (RViz's MarkerArray display). Pure:
no ROS here; ros.viz_msgs turns these into visualization_msgs/Marker messages.

All shapes are in the world frame (metres, radians, z up). Each has a namespace and an id; one
answer's shapes replace the last answer's as a whole (the publisher deletes every old marker
first), so a block that left the table leaves no marker behind.

- "blocks": each returned block's footprint outline at its body top, coloured by class
  (CLASS_COLOURS_RGB); "labels": its class and the detector's confidence as text above it.
- "not_sure": a ring around a block whose points fit more than one class, and its possible
  classes as text: the client looks at such a block again.
- "held_back": a grey circle around everything vision saw and did not return, and why
  (GetBlocks.object_notes).
- "strip": what vision/strip read on each slot, outlined in its class's colour, or marked
  off its slot in red.
- "slots": the strip's 11 slots, outlined in their class's colour with the class's name; the
  "spots": where the client sets a block down to look at it again (and the reject tray's).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

from ur5_block_sorter import block_classes, world

#: One colour per class (red, green, blue in 0-1), in class order (block_classes.CLASS_NAMES):
#: eleven hues far enough apart to tell side by side on RViz's grey.
CLASS_COLOURS_RGB: tuple[tuple[float, float, float], ...] = (
    (0.90, 0.10, 0.10), (1.00, 0.55, 0.00), (0.95, 0.90, 0.10), (0.55, 0.85, 0.10),
    (0.10, 0.70, 0.25), (0.10, 0.80, 0.80), (0.15, 0.45, 1.00), (0.45, 0.25, 0.95),
    (0.85, 0.25, 0.90), (1.00, 0.50, 0.70), (0.65, 0.45, 0.25))
NOT_SURE_RGB: tuple[float, float, float] = (1.0, 0.6, 0.0)
HELD_BACK_RGB: tuple[float, float, float] = (0.7, 0.7, 0.7)
OFF_SLOT_RGB: tuple[float, float, float] = (1.0, 0.0, 0.0)
SPOT_RGB: tuple[float, float, float] = (0.55, 0.65, 0.85)
LINE_WIDTH_M: float = 0.004
TEXT_HEIGHT_M: float = 0.02
#: Above the object's top, where its text stands (m).
TEXT_LIFT_M: float = 0.03
#: Segments of a drawn circle.
CIRCLE_SEGMENTS: int = 24
#: A note longer than this is cut (RViz draws text on one line).
MAX_TEXT_CHARS: int = 80
#: The radius drawn around a look-again or reject spot (m).
SPOT_RADIUS_M: float = 0.025


@dataclass(frozen=True)
class Shape:
    """One marker. kind: "line_strip" (points joined in order, relative to position/yaw) or
    "text" (text standing at position, facing the viewer). position_m: world (x, y, z);
    yaw_rad: about world z; points_m: (x, y, z) in the shape's own frame; rgba in 0-1."""

    ns: str
    id: int
    kind: str
    position_m: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    yaw_rad: float = 0.0
    points_m: tuple[tuple[float, float, float], ...] = ()
    text: str = ""
    size_m: float = LINE_WIDTH_M   # line width, or the text's height


def class_colour(name: str) -> tuple[float, float, float]:
    """The class's colour (CLASS_COLOURS_RGB); grey for a name that is not a class."""
    try:
        return CLASS_COLOURS_RGB[block_classes.block_class(name).index]
    except ValueError:
        return HELD_BACK_RGB


def rectangle_m(length_m: float, width_m: float, z_m: float = 0.0) -> tuple[tuple[float, float, float], ...]:
    """A closed outline (5 points) of a length x width rectangle centred on the origin, its
    length along x, at height z (m)."""
    hx, hy = length_m / 2, width_m / 2
    return ((hx, hy, z_m), (-hx, hy, z_m), (-hx, -hy, z_m), (hx, -hy, z_m), (hx, hy, z_m))


def circle_m(radius_m: float, z_m: float = 0.0, segments: int = CIRCLE_SEGMENTS) -> tuple[tuple[float, float, float], ...]:
    """A closed circle (segments + 1 points) of the radius about the origin, at height z (m)."""
    return tuple((radius_m * math.cos(a), radius_m * math.sin(a), z_m)
                 for a in (2 * math.pi * k / segments for k in range(segments + 1)))


def _cut(text: str) -> str:
    return text if len(text) <= MAX_TEXT_CHARS else text[:MAX_TEXT_CHARS - 3] + "..."


class _Ids:
    """Consecutive ids per namespace."""

    def __init__(self) -> None:
        self._next: dict[str, int] = {}

    def __call__(self, ns: str) -> int:
        k = self._next.get(ns, 0)
        self._next[ns] = k + 1
        return k


def _outline(ids: _Ids, ns: str, class_name: str, position_m, yaw_rad: float, rgb, alpha: float = 1.0) -> Shape:
    """The class's footprint outline at the body top of a block centred at position_m."""
    cls = block_classes.block_class(class_name)
    return Shape(ns, ids(ns), "line_strip", tuple(float(v) for v in position_m), (*rgb, alpha), float(yaw_rad),
                 rectangle_m(cls.length_m, cls.width_m, cls.height_m / 2))


def _text(ids: _Ids, ns: str, text: str, xy_m, z_m: float, rgb=(1.0, 1.0, 1.0)) -> Shape:
    return Shape(ns, ids(ns), "text", (float(xy_m[0]), float(xy_m[1]), float(z_m)), (*rgb, 1.0),
                 text=_cut(text), size_m=TEXT_HEIGHT_M)


def block_shapes(result) -> list[Shape]:
    """The shapes of one /vision answer (a vision.pipeline.VisionResult): every returned block
    (outline, label, and ring when not sure) and every object held back (circle and why)."""
    ids = _Ids()
    out: list[Shape] = []
    for block in result.blocks:
        cls = block_classes.block_class(block.class_name)
        out.append(_outline(ids, "blocks", block.class_name, block.position_m, block.yaw_rad,
                            class_colour(block.class_name)))
        top_z = block.position_m[2] + cls.height_m / 2 + block_classes.STUD_HEIGHT_M
        out.append(_text(ids, "labels", f"{block.class_name} {block.confidence:.2f}", block.position_m,
                         top_z + TEXT_LIFT_M))
        possible = tuple(block.possible_classes or (block.class_name,))
        if len(possible) > 1:
            radius = 0.5 * math.hypot(cls.length_m, cls.width_m) + 0.01
            out.append(Shape("not_sure", ids("not_sure"), "line_strip", (*block.position_m[:2], top_z),
                             (*NOT_SURE_RGB, 1.0), points_m=circle_m(radius)))
            out.append(_text(ids, "not_sure", "not sure: " + " | ".join(possible), block.position_m,
                             top_z + 2 * TEXT_LIFT_M, NOT_SURE_RGB))
    for obj in result.objects():
        if not obj.note:
            continue
        out.append(Shape("held_back", ids("held_back"), "line_strip", obj.centre_m, (*HELD_BACK_RGB, 1.0),
                         points_m=circle_m(obj.radius_m)))
        out.append(_text(ids, "held_back", obj.note, obj.centre_m, obj.centre_m[2] + TEXT_LIFT_M, HELD_BACK_RGB))
    return out


def strip_shapes(result) -> list[Shape]:
    """The shapes of one vision/strip answer (a vision.strip.StripResult): each block read on
    the strip, outlined in its class's colour when it fits its slot, in red when it stands off
    every slot or fits no class (then a circle, its class unknown)."""
    ids = _Ids()
    out: list[Shape] = []
    for block in [b for b in result.slots if b is not None] + list(result.off_slot):
        ok = block.fits_slot
        if block.class_name:
            out.append(_outline(ids, "strip", block.class_name, block.position_m, block.yaw_rad,
                                class_colour(block.class_name) if ok else OFF_SLOT_RGB))
        else:
            out.append(Shape("strip", ids("strip"), "line_strip", tuple(block.position_m), (*OFF_SLOT_RGB, 1.0),
                             points_m=circle_m(block_classes.UNIT_XY_M)))
        if not ok:
            label = (f"{block.class_name or 'no class'}: {1e3 * block.offset_m:.0f} mm, "
                     f"{math.degrees(block.offset_rad):.0f} deg off slot {block.nearest_slot}")
            out.append(_text(ids, "strip", label, block.position_m, block.position_m[2] + 0.05, OFF_SLOT_RGB))
    return out


def place_shapes(look_spots_xy_m: Iterable[Sequence[float]] = (),
                 reject_spots_xy_m: Iterable[Sequence[float]] = world.REJECT_SPOTS_XY_M) -> list[Shape]:
    """The places that do not change: the strip's slots (each class's outline at its slot, in
    its colour, with its name) and the spots where the client sets a block down to look at it
    again or to reject it (circles on the table)."""
    ids = _Ids()
    out: list[Shape] = []
    for cls in block_classes.BLOCK_CLASSES:
        pos = cls.slot_position_m()
        out.append(Shape("slots", ids("slots"), "line_strip", (pos[0], pos[1], world.STRIP_TOP_Z_M + 0.001),
                         (*class_colour(cls.name), 0.6), block_classes.SLOT_YAW_RAD,
                         rectangle_m(cls.length_m, cls.width_m), size_m=LINE_WIDTH_M / 2))
        out.append(_text(ids, "slots", cls.name, (pos[0], pos[1] - 0.05), world.STRIP_TOP_Z_M + 0.005,
                         class_colour(cls.name)))
    z = world.TABLE_TOP_Z_M + 0.001
    for ns, spots in (("look_again_spots", look_spots_xy_m), ("reject_spots", reject_spots_xy_m)):
        for x, y in spots:
            out.append(Shape(ns, ids(ns), "line_strip", (float(x), float(y), z), (*SPOT_RGB, 0.8),
                             points_m=circle_m(SPOT_RADIUS_M), size_m=LINE_WIDTH_M / 2))
    return out
