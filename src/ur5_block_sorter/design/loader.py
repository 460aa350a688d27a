"""Loading a design file (format.py) and checking that it can stand and be reached.

Each refusal is a DesignError whose message names the design, the block, the field, the value
and what is allowed. The checks, in order: the file's fields and their types; the classes; the
blocks' cells against each other (no two bodies in one cell at one height unit); what each block
above the table rests on; the reach (every footprint on the free table, every centre off the
disc under the arm's base, and a path the planner makes to set each block at its pose); and,
apart, check_materials against the blocks a scene has.
"""
from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Any, Mapping

import yaml

from ur5_block_sorter import frames, gripper, ur5_motion, world
from ur5_block_sorter.block_classes import CLASS_NAMES, SIDE_GAP_M, UNIT_XY_M, UNIT_Z_M, block_class
from ur5_block_sorter.design import structure
from ur5_block_sorter.design.bill import bill_of_materials
from ur5_block_sorter.design.format import (AT_CELL_FIELDS, AT_FIELDS, AT_M_FIELDS, AT_M_TOLERANCE_M, BLOCK_FIELDS,
                                            OPTIONAL_TOP_FIELDS, STANDS_AT_FIELDS, TOP_FIELDS, Design, DesignBlock,
                                            DesignError, StandsAt)
from ur5_block_sorter.motion import planning

__all__ = ["DesignError", "load_design", "check_materials", "check_structure"]

#: Where a footprint may lie (world x, y ranges, m): the table, in front of the strip (the work
#: area's front edge), inside the work area vision looks at.
FREE_TABLE_X_RANGE_M: tuple[float, float] = (max(world.TABLE_X_RANGE_M[0], world.WORK_AREA_X_RANGE_M[0]),
                                             min(world.TABLE_X_RANGE_M[1], world.WORK_AREA_X_RANGE_M[1]))
FREE_TABLE_Y_RANGE_M: tuple[float, float] = (max(world.TABLE_Y_RANGE_M[0], world.WORK_AREA_Y_RANGE_M[0]),
                                             min(world.TABLE_Y_RANGE_M[1], world.WORK_AREA_Y_RANGE_M[1]))


def _cut(value: object, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


class _Where:
    """Who an error is about: the design's name and, once known, the block's id."""

    def __init__(self, design: str, block: str | None = None):
        self.design, self.block = design, block

    def fail(self, field: str, value: object, allowed: str) -> DesignError:
        return DesignError(f"{self._who()}, field {field!r}: {_cut(value)} is not allowed; allowed: {allowed}")

    def missing(self, field: str, allowed: str) -> DesignError:
        return DesignError(f"{self._who()}, field {field!r} is missing; allowed: {allowed}")

    def _who(self) -> str:
        return f"design {self.design!r}" + (f", block {self.block!r}" if self.block is not None else "")


def _path(parent: str, field: str) -> str:
    """A field's name in a message: 'yaw' in a block or the design itself, 'at.x' in 'at'."""
    return field if parent in ("block", "design") else f"{parent}.{field}"


def _fields(where: _Where, field: str, value: object, required: tuple[str, ...],
            optional: tuple[str, ...] = ()) -> Mapping[str, Any]:
    """`value` as a mapping with every required field and nothing else."""
    if not isinstance(value, dict):
        raise where.fail(field, value, f"a mapping with the fields {', '.join(required)}")
    missing = [k for k in required if k not in value]
    if missing:
        raise where.missing(_path(field, missing[0]), f"a mapping with the fields {', '.join(required)}")
    extra = [k for k in value if k not in required + optional]
    if extra:
        raise where.fail(_path(field, str(extra[0])), value[extra[0]], f"only the fields {', '.join(required + optional)}")
    return value


def _integer(where: _Where, field: str, value: object, low: int | None = None, high: int | None = None,
             what: str = "an integer") -> int:
    # bool is an int to Python, not to a design
    ok = isinstance(value, int) and not isinstance(value, bool)
    if not ok or (low is not None and value < low) or (high is not None and value > high):
        rng = f" {low}..{high}" if high is not None else (f" >= {low}" if low is not None else "")
        raise where.fail(field, value, f"{what}{rng}")
    return int(value)


def _number(where: _Where, field: str, value: object, what: str = "a finite number") -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok:
        raise where.fail(field, value, what)
    return float(value)


def _quarters(where: _Where, field: str, value: object) -> int:
    return _integer(where, field, value, 0, 3, "an integer number of quarter turns,")


def _parse_stands_at(where: _Where, value: object) -> StandsAt:
    m = _fields(where, "stands_at", value, STANDS_AT_FIELDS)
    return StandsAt(x_m=_number(where, "stands_at.x", m["x"], "a finite number of metres (world x)"),
                    y_m=_number(where, "stands_at.y", m["y"], "a finite number of metres (world y)"),
                    yaw_quarters=_quarters(where, "stands_at.yaw", m["yaw"]))


def _on_grid(where: _Where, field: str, value_m: float, pitch_m: float, what: str) -> int:
    """The whole number of pitches `value_m` lies on, within AT_M_TOLERANCE_M."""
    n = round(value_m / pitch_m)
    if abs(value_m - n * pitch_m) > AT_M_TOLERANCE_M:
        raise where.fail(field, value_m, f"{what} within {AT_M_TOLERANCE_M * 1e3:.0f} mm")
    return int(n)


def _parse_at_m(where: _Where, value: object, class_name: str, yaw_quarters: int) -> tuple[int, int, int]:
    """Corner cell and level of a footprint centre (x, y, structure frame, m) and a bottom height
    above the table top (z, m)."""
    m = _fields(where, "at_m", value, AT_M_FIELDS)
    ex, ey = structure.footprint_extent(block_class(class_name), yaw_quarters)
    x = _number(where, "at_m.x", m["x"], "a finite number of metres")
    y = _number(where, "at_m.y", m["y"], "a finite number of metres")
    z = _number(where, "at_m.z", m["z"], "a finite number of metres >= 0")
    return (_on_grid(where, "at_m.x", x - ex / 2 * UNIT_XY_M, UNIT_XY_M,
                     f"a footprint centre on the stud grid: ({ex}/2 + a whole number) * {UNIT_XY_M} m"),
            _on_grid(where, "at_m.y", y - ey / 2 * UNIT_XY_M, UNIT_XY_M,
                     f"a footprint centre on the stud grid: ({ey}/2 + a whole number) * {UNIT_XY_M} m"),
            _integer(where, "at_m.z", _on_grid(where, "at_m.z", z, UNIT_Z_M,
                                                f"a whole number of height units of {UNIT_Z_M} m"), 0,
                     what="a height >= 0 (level)"))


def _parse_block(where: _Where, index: int, value: object) -> DesignBlock:
    if not isinstance(value, dict):
        raise where.fail(f"blocks[{index}]", value, "a mapping with the fields id, class, at (or at_m), yaw")
    block_id = value.get("id")
    if not isinstance(block_id, str) or not block_id.strip():
        raise where.fail(f"blocks[{index}].id", block_id, "a non-empty string, unique in the design")
    here = _Where(where.design, block_id)
    at_fields = [k for k in AT_FIELDS if k in value]
    if len(at_fields) != 1:
        raise here.fail("at", at_fields or None, "exactly one of 'at' (cells and level) and 'at_m' (metres)")
    m = _fields(here, "block", value, BLOCK_FIELDS + (at_fields[0],))
    class_name = m["class"]
    if class_name not in CLASS_NAMES:
        raise here.fail("class", class_name, f"one of {', '.join(CLASS_NAMES)}")
    yaw = _quarters(here, "yaw", m["yaw"])
    if at_fields[0] == "at":
        at = _fields(here, "at", m["at"], AT_CELL_FIELDS)
        cx = _integer(here, "at.x", at["x"], what="a whole number of stud pitches")
        cy = _integer(here, "at.y", at["y"], what="a whole number of stud pitches")
        level = _integer(here, "at.level", at["level"], 0, what="a whole number of height units")
    else:
        cx, cy, level = _parse_at_m(here, m["at_m"], class_name, yaw)
    return DesignBlock(id=block_id, class_name=class_name, cell_x=cx, cell_y=cy, level=level, yaw_quarters=yaw)


def parse_design(data: object) -> Design:
    """A Design from the parsed YAML; DesignError for any field the format does not allow."""
    name = data.get("name") if isinstance(data, dict) else None
    where = _Where(name if isinstance(name, str) else "?")
    top = _fields(where, "design", data, TOP_FIELDS, OPTIONAL_TOP_FIELDS)
    if not isinstance(name, str) or not name.strip():
        raise where.fail("name", name, "a non-empty string")
    description = top.get("description", "")
    if not isinstance(description, str):
        raise where.fail("description", description, "a string")
    stands_at = _parse_stands_at(where, top["stands_at"])
    raw = top["blocks"]
    if not isinstance(raw, list) or not raw:
        raise where.fail("blocks", raw, "a non-empty list of blocks")
    blocks = [_parse_block(where, i, b) for i, b in enumerate(raw)]
    seen: set[str] = set()
    for b in blocks:
        if b.id in seen:
            raise _Where(name, b.id).fail("id", b.id, "an id no other block of the design has")
        seen.add(b.id)
    return Design(name=name, stands_at=stands_at, blocks=tuple(blocks), description=description)


def _check_overlaps(design: Design) -> None:
    """No two bodies share a cell at one height unit."""
    owner: dict[tuple[int, int, int], str] = {}
    for b in design.blocks:
        for i, j in sorted(structure.footprint_cells(b)):
            for k in range(b.level, structure.top_level(b)):
                other = owner.setdefault((i, j, k), b.id)
                if other != b.id:
                    raise _Where(design.name, b.id).fail(
                        "at", {"x": b.cell_x, "y": b.cell_y, "level": b.level},
                        f"a place where no other block's body is: cell ({i}, {j}) at height unit {k} "
                        f"is block {other!r}'s")


def _check_support(design: Design) -> None:
    """Every block above the table rests on a block whose body top is at its bottom level under
    one of its cells (a stud cell: see structure.carrying_cells); a bridge on two blocks is fine."""
    for b in design.blocks:
        if b.level == 0 or structure.supports_of(b, design.blocks):
            continue
        below = [o.id for o in design.blocks if structure.top_level(o) == b.level
                 and structure.footprint_cells(o) & structure.footprint_cells(b)]
        why = (f"; {', '.join(map(repr, below))} lie under it with no stud under its cells" if below
               else "; nothing under its cells ends at that level")
        raise _Where(design.name, b.id).fail(
            "at.level", b.level, "0 (the table) or a level where a block below carries one of its cells" + why)


#: How far inside the cells that carry it a block's footprint centre must lie (cell pitches): on
#: their edge it tips over (an X1-Y2 block on one X1-Y1 stood 7-9 deg tilted), and a quarter
#: pitch keeps the placement's millimetre off that edge.
BALANCE_MARGIN_PITCHES = 0.25


def _check_balance(design: Design) -> None:
    """Every block above the table has its footprint centre over the cells that carry it (the
    bounding box of its cells over a support's studs, BALANCE_MARGIN_PITCHES inside), so that
    it stands on its own: the check is per block, not for what it carries or what carries it."""
    for b in design.blocks:
        if b.level == 0:
            continue
        cells = structure.footprint_cells(b)
        carried = set()
        for s in structure.supports_of(b, design.blocks):
            carried |= structure.carrying_cells(s) & cells
        if not carried:
            continue            # _check_support says why
        i_lo, i_hi = min(i for i, _ in carried), max(i for i, _ in carried) + 1
        j_lo, j_hi = min(j for _, j in carried), max(j for _, j in carried) + 1
        cx, cy = (v / UNIT_XY_M for v in structure.centre_in_structure_m(b))
        m = BALANCE_MARGIN_PITCHES
        if not (i_lo + m <= cx <= i_hi - m and j_lo + m <= cy <= j_hi - m):
            raise _Where(design.name, b.id).fail(
                "at", f"{b.cell_x}, {b.cell_y}, level {b.level}",
                f"a place whose footprint centre (cell {cx:g}, {cy:g}) lies at least {m:g} cell inside the cells "
                f"that carry it (x {i_lo} .. {i_hi}, y {j_lo} .. {j_hi}): there it would tip over")


def _check_reach(design: Design) -> None:
    """Every footprint lies on the free table, every centre (where the tool grasps) off the
    disc under the base axis that the arm cannot reach pointing down."""
    (x_lo, x_hi), (y_lo, y_hi) = FREE_TABLE_X_RANGE_M, FREE_TABLE_Y_RANGE_M
    for b in design.blocks:
        where = _Where(design.name, b.id)
        cls = block_class(b.class_name)
        cx, cy = structure.centre_in_structure_m(b)
        ex, ey = structure.footprint_extent(cls, b.yaw_quarters)
        hx, hy = (ex * UNIT_XY_M - SIDE_GAP_M) / 2, (ey * UNIT_XY_M - SIDE_GAP_M) / 2
        corners = [structure.structure_to_world_xy(design.stands_at, cx + sx * hx, cy + sy * hy)
                   for sx in (-1, 1) for sy in (-1, 1)]
        for x, y in corners:
            if not (x_lo <= x <= x_hi and y_lo <= y <= y_hi):
                raise where.fail("at", {"corner_world_m": (round(x, 4), round(y, 4))},
                                 f"a footprint inside world x {x_lo}..{x_hi} m, y {y_lo}..{y_hi} m "
                                 "(the table in front of the strip)")
        wx, wy = structure.structure_to_world_xy(design.stands_at, cx, cy)
        d = math.hypot(wx - world.BASE_AXIS_XY_M[0], wy - world.BASE_AXIS_XY_M[1])
        if d < world.UNREACHABLE_RADIUS_M:
            raise where.fail("at", {"centre_world_m": (round(wx, 4), round(wy, 4))},
                             f"a centre at least {world.UNREACHABLE_RADIUS_M} m from the base axis "
                             f"{world.BASE_AXIS_XY_M} (this one is {d:.3f} m: the arm pointing down does not reach it)")


#: Where _check_planned picks each block from (world x, y, m): spread over the part of the table
#: where the scene's blocks lie (sim.config's spawn ranges), one to each side of the base axis,
#: two at the front corners and one in front of it. A build picks its materials wherever they
#: lie; a pose the arm reaches only from some of them is refused.
PROBE_PICKS_XY_M: tuple[tuple[float, float], ...] = ((0.15, 0.30), (0.15, 0.70), (0.85, 0.30), (0.85, 0.70),
                                                   (0.50, 0.70))


def _check_planned(design: Design) -> None:
    """The planner itself reaches every placement: for each block, a path from the home
    configuration that picks it, upright, from each of PROBE_PICKS_XY_M and sets it at its
    design pose. The footprint checks above cannot see the arm: near the base axis the
    forearm folds towards the back wall on the way from most of the table (the shipped castle
    at x 0.30 was refused so for 17 of its 60 pairs). The refusal names the block, the pick
    and the planner's words."""
    fingers = (gripper.FINGER_MAX_M, gripper.FINGER_MAX_M)
    for b in structure.resolve(design):
        cls = block_class(b.class_name)
        (x, y, z), yaw = b.centre_m, b.yaw_rad
        for px, py in PROBE_PICKS_XY_M:
            try:
                planning.plan_for_world_pose(world.HOME_Q_RAD, fingers, (px, py, cls.rest_centre_z_m),
                                             frames.yaw_to_quaternion(0.0), cls.name, place_world=(x, y, z, yaw))
            except (ValueError, ur5_motion.PlanningError) as e:
                raise _Where(design.name, b.id).fail(
                    "at", {"centre_world_m": (round(x, 4), round(y, 4), round(z, 4))},
                    f"a pose the arm can set the block at from the table (picked at world ({px}, {py}) "
                    f"the planner says: {e})") from None


def check_structure(design: Design) -> None:
    """DesignError unless the blocks stand apart, each rests on the table or on blocks with its
    centre over them, and the arm reaches every one (its footprint on the free table, and a
    path the planner makes)."""
    _check_overlaps(design)
    _check_support(design)
    _check_balance(design)
    _check_reach(design)
    _check_planned(design)


def load_design(path_or_text: str | Path) -> Design:
    """A checked Design from a file path or from the YAML text itself (text with a newline or a
    ':' that names no file is read as YAML). DesignError for whatever the format or the
    structure does not allow."""
    text, source = _read(path_or_text)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise DesignError(f"design {source}: not YAML: {e}") from None
    design = parse_design(data)
    check_structure(design)
    return design


def _read(path_or_text: str | Path) -> tuple[str, str]:
    if isinstance(path_or_text, Path):
        return _read_file(path_or_text)
    text = str(path_or_text)
    if "\n" not in text and ":" not in text:
        return _read_file(Path(text))
    if "\n" not in text and Path(text).is_file():
        return _read_file(Path(text))
    return text, "text"


def _read_file(path: Path) -> tuple[str, str]:
    try:
        return path.read_text(), str(path)
    except OSError as e:
        raise DesignError(f"design file {str(path)!r}: cannot be read ({e.strerror or e})") from None


def check_materials(design: Design, available: Counter) -> None:
    """DesignError naming the class and both counts when the design needs more blocks of a class
    than `available` (class name -> blocks the scene has)."""
    for name, need in sorted(bill_of_materials(design).items(), key=lambda kv: CLASS_NAMES.index(kv[0])):
        have = int(available.get(name, 0))
        if need > have:
            raise DesignError(f"design {design.name!r} needs {need} blocks of class {name}; "
                              f"the scene has {have}")
