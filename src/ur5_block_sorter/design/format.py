"""The design file format: what a structure to build is made of (docs/designs.md).

A design file is YAML:

    name: castle
    stands_at: {x: 0.3, y: 0.55, yaw: 0}     # the structure's origin: world metres, quarter turns
    blocks:
      - id: tower-a                           # unique
        class: X2-Y2-Z2                       # one of block_classes.CLASS_NAMES
        at: {x: 0, y: 0, level: 0}            # footprint corner cell (studs), level (height units)
        yaw: 0                                # quarter turns, 0..3
      - id: bridge
        class: X1-Y4-Z2
        at_m: {x: 0.096, y: 0.016, z: 0.075}  # or: footprint centre (m) and bottom above the table (m)
        yaw: 0

Structure frame: origin at stands_at (x, y) on the table top, its x axis turned stands_at.yaw
quarter turns about world z (z up). The table is cut into cells of one stud pitch
(block_classes.UNIT_XY_M): cell (i, j) is the square [i, i + 1) x [j, j + 1) pitches. A block's
`at` names the cell of its footprint with the lowest i and j (the footprint's corner) and the
level of its bottom in height units (block_classes.UNIT_Z_M; a Z2 body spans 2 units, a Z1 one).
Its yaw 0 lays its long side along the structure's x; its world yaw is (stands_at.yaw + yaw)
quarter turns. `at_m` says the same in metres: the footprint's centre in the structure frame and
the bottom's height above the table top; it must lie on the cells and levels within
AT_M_TOLERANCE_M.
"""
from __future__ import annotations

from dataclasses import dataclass

from ur5_block_sorter.block_classes import block_class

#: How far `at_m` may lie off the stud grid and the height levels (m): a placement is on the
#: studs or nowhere, and a block resting on k blocks stands k * HEIGHT_GAP_M below its level.
AT_M_TOLERANCE_M: float = 0.004

TOP_FIELDS: tuple[str, ...] = ("name", "stands_at", "blocks")
OPTIONAL_TOP_FIELDS: tuple[str, ...] = ("description",)
STANDS_AT_FIELDS: tuple[str, ...] = ("x", "y", "yaw")
BLOCK_FIELDS: tuple[str, ...] = ("id", "class", "yaw")     # and exactly one of AT_FIELDS
AT_FIELDS: tuple[str, ...] = ("at", "at_m")
AT_CELL_FIELDS: tuple[str, ...] = ("x", "y", "level")
AT_M_FIELDS: tuple[str, ...] = ("x", "y", "z")


class DesignError(ValueError):
    """A design that cannot be loaded or built: the message names the block, the field, the value
    and what is allowed."""


@dataclass(frozen=True)
class StandsAt:
    """Where the structure's origin lies: world x, y (metres, on the table top) and the turn of its
    x axis about world z (quarter turns, 0..3)."""

    x_m: float
    y_m: float
    yaw_quarters: int


@dataclass(frozen=True)
class DesignBlock:
    """One block of a design as the file says it, in structure cells and height units."""

    id: str
    class_name: str
    cell_x: int           # footprint corner cell along the structure's x (stud pitches)
    cell_y: int           # ... along the structure's y
    level: int            # bottom, in height units (UNIT_Z_M) above the table top
    yaw_quarters: int     # 0..3; 0 = long side along the structure's x


@dataclass(frozen=True)
class Design:
    """A loaded design: its blocks in file order."""

    name: str
    stands_at: StandsAt
    blocks: tuple[DesignBlock, ...]
    description: str = ""


@dataclass(frozen=True)
class PlacedBlock:
    """A design block resolved in the world: where its body centre stands once it rests on what
    carries it (world frame, metres, z up), its yaw (radians, of its long side about world z), the
    cells of its footprint (structure frame) and its levels, and the blocks it rests on.

    grasp_yaw_rad is the world yaw of the tool's flange x (the fingers close across it) with which
    build_order found the placement clear: the block's yaw, a half turn from it, or for a square
    footprint a quarter turn."""

    id: str
    class_name: str
    centre_m: tuple[float, float, float]
    yaw_rad: float
    yaw_quarters: int             # in the structure frame, 0..3
    cells: frozenset[tuple[int, int]]
    level: int                    # bottom, height units
    top_level: int                # level + the class's nz
    supports: tuple[str, ...]     # ids of the blocks it rests on (empty: the table)
    grasp_yaw_rad: float

    @property
    def bottom_z_m(self) -> float:
        """World z of the block's bottom (m)."""
        return self.centre_m[2] - block_class(self.class_name).height_m / 2
