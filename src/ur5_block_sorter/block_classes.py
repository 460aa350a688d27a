"""The 11 block classes of SPEC.md: names, sizes, symmetry and final slots.

A class name reads X<n>-Y<n>-Z<n>[-TOP]: the footprint is Xn x Yn units, the body height Zn
units; TOP is the shape of the top face (CHAMFER, FILLET, TWINFILLET) or absent for a plain
studded top. Sizes are the course's own block models (locosim's Gazebo meshes, as measured in
the project's docs/blocks.md): a side of n units is n * 32 mm - 1 mm (31, 63, 95, 127 mm), a
body of n units n * 19 mm - 0.5 mm (18.5, 37.5 mm); the studs (26.6 mm across, 19.5 mm tall,
on a 32 mm pitch at the unit centres) stand on the body and are not part of height_m.

Block frame: origin at the centre of the body, local x along the long side (Yn units),
local y along the short side (Xn units), z up. A block's yaw is the angle of its local x
about world z, so yaw = 0 means the longest side is parallel to world x (as in the report).

Final slots: class k (0-based, in CLASS_NAMES order) goes to world (x = (k + 0.5)/11,
y = 0.075) on top of the elevated strip. SPEC.md asks for the long side along world x, but the
slots are only 1/11 = 0.091 m apart and a Y3 or Y4 block is 0.093 or 0.124 m long: neighbours
would overlap. So the slot yaw is pi/2 (long side across the strip, along world y), where every
class fits its slot (the strip is 0.15 m wide).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Sequence

from ur5_block_sorter import ur5_motion, world

# Defined once in the C++ core (block_catalogue.hpp: the planner needs them too), read through
# its bindings.
UNIT_XY_M: float = float(ur5_motion.UNIT_XY_M)     # footprint pitch (m): a side of n units is n * UNIT_XY_M - SIDE_GAP_M
SIDE_GAP_M: float = float(ur5_motion.SIDE_GAP_M)   # what a side lacks of a whole number of pitches (m)
UNIT_Z_M: float = float(ur5_motion.UNIT_Z_M)       # height pitch (m): a body of n units is n * UNIT_Z_M - HEIGHT_GAP_M
HEIGHT_GAP_M: float = float(ur5_motion.HEIGHT_GAP_M)
STUD_HEIGHT_M: float = float(ur5_motion.STUD_HEIGHT_M)   # studs on top of the body (m); not part of height_m
SLOT_Y_M: float = float(ur5_motion.SLOT_Y_M)       # world y of every slot centre (m)
SLOT_YAW_RAD: float = float(ur5_motion.SLOT_YAW_RAD)
#: The class names in slot order (the C++ core's table).
CLASS_NAMES: tuple[str, ...] = tuple(c["name"] for c in ur5_motion.block_classes())
# Python's alone (vision and the simulation's models use them, the planner does not):
STUD_RADIUS_M: float = 0.0133   # stud cylinder radius (m)
STUD_CHAMFER_M: float = 0.003   # the stud's top edge is cut by this much, radially and in height

_NAME_RE = re.compile(r"^X(\d)-Y(\d)-Z(\d)(?:-(CHAMFER|FILLET|TWINFILLET))?$")


@dataclass(frozen=True)
class BlockClass:
    """One class of block. Lengths in metres."""

    index: int          # 0-based position in CLASS_NAMES (the slot number)
    name: str
    nx: int             # footprint units along the short side
    ny: int             # footprint units along the long side
    nz: int             # height units
    top: str            # "STUDS", "CHAMFER", "FILLET" or "TWINFILLET"

    @property
    def length_m(self) -> float:
        """Long side (block-local x), metres."""
        return self.ny * UNIT_XY_M - SIDE_GAP_M

    @property
    def width_m(self) -> float:
        """Short side (block-local y), metres."""
        return self.nx * UNIT_XY_M - SIDE_GAP_M

    @property
    def height_m(self) -> float:
        """Body height without studs, metres."""
        return self.nz * UNIT_Z_M - HEIGHT_GAP_M

    @property
    def top_of_studs_m(self) -> float:
        """Height of the block's highest points (its stud tops) above its bottom, metres: every
        class has at least one stud on the flat part of its top."""
        return self.height_m + STUD_HEIGHT_M

    @property
    def yaw_symmetry_rad(self) -> float:
        """The footprint looks the same after this turn: pi/2 for squares, pi otherwise."""
        return math.pi / 2 if self.nx == self.ny else math.pi

    @property
    def rest_centre_z_m(self) -> float:
        """World z of the body centre of a block resting upright on the table top."""
        return world.TABLE_TOP_Z_M + self.height_m / 2

    def slot_position_m(self) -> tuple[float, float, float]:
        """World (x, y, z) of the body centre of this class standing in its slot on the strip."""
        return ((self.index + 0.5) / len(CLASS_NAMES), SLOT_Y_M,
                world.STRIP_TOP_Z_M + self.height_m / 2)


def _cut(value: object, limit: int = 40) -> str:
    """repr of a value for an error message, cut to about `limit` characters (a request may
    carry a megabyte of text)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def parse_class_name(name: str) -> tuple[int, int, int, str]:
    """(nx, ny, nz, top) of a name such as 'X1-Y2-Z2-CHAMFER'; ValueError if malformed."""
    match = _NAME_RE.match(name)
    if not match:
        raise ValueError(f"malformed block class name {_cut(name)} (expected e.g. 'X1-Y2-Z2-FILLET')")
    nx, ny, nz = (int(g) for g in match.groups()[:3])
    return nx, ny, nz, match.group(4) or "STUDS"


BLOCK_CLASSES: tuple[BlockClass, ...] = tuple(
    BlockClass(i, n, *parse_class_name(n)) for i, n in enumerate(CLASS_NAMES))
_BY_NAME = {c.name: c for c in BLOCK_CLASSES}


def block_class(name: str) -> BlockClass:
    """The class called `name`; ValueError naming the known classes if there is none."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown block class {_cut(name)}; known classes: {', '.join(CLASS_NAMES)}") from None


def yaw_error_rad(yaw_a: float, yaw_b: float, symmetry_rad: float) -> float:
    """Smallest |yaw_a - yaw_b| modulo the block's symmetry (radians, in [0, symmetry/2])."""
    d = (yaw_a - yaw_b) % symmetry_rad
    return min(d, symmetry_rad - d)


def longest_alike(returned: str, possible: Sequence[str]) -> str:
    """The class to grasp a block by when vision is not sure which it is (its far end or its
    slope may be hidden): the longest class among `possible` with the same width and height as
    `returned`, whatever its top; of equally long ones, a square with a sloped top before a
    plain one (`returned` itself when none is longer or sloped). Pads closed across that
    class's width hold any of them. Closed on a quarter turn of a square's grasp, they would
    meet a longer block's length, or a sloped square's low end (a far X1-Y3-Z2-FILLET whose
    slope faces away looks like an X1-Y1-Z2 at its flat end)."""
    seen = block_class(returned)
    best = seen
    for name in possible:
        cls = block_class(name)
        if (cls.nx, cls.nz) != (seen.nx, seen.nz):
            continue
        if cls.ny > best.ny or (cls.ny == best.ny and _grasped_across_slope(cls)
                                and not _grasped_across_slope(best)):
            best = cls
    return best.name


def _grasped_across_slope(cls: BlockClass) -> bool:
    """A square with a sloped top: its grasp turns a half turn only (the C++ catalogue's
    graspSymmetryRad), across the slope, where a plain square's turns a quarter."""
    return cls.nx == cls.ny and cls.top != "STUDS"
