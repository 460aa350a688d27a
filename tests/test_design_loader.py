"""The design file format and its loader (ur5_block_sorter.design): the shipped designs load, each
refusal names the block, the field, the value and what is allowed, and blocks rest at the
nesting height (on the lower body's top)."""
from __future__ import annotations

import copy
import subprocess
import sys
from collections import Counter

import pytest
import yaml

from ur5_block_sorter import world
from ur5_block_sorter.block_classes import HEIGHT_GAP_M, UNIT_XY_M, UNIT_Z_M, block_class
from ur5_block_sorter.design import (DesignError, bill_of_materials, check_materials, design_path, load_design,
                                     shipped_designs)
from ur5_block_sorter.design.structure import resolve

STANDS_AT = {"x": 0.3, "y": 0.55, "yaw": 0}


def block(id_, cls, x, y, level, yaw=0):
    return {"id": id_, "class": cls, "at": {"x": x, "y": y, "level": level}, "yaw": yaw}


def text(blocks, stands_at=None, **top):
    return yaml.safe_dump({"name": "test", "stands_at": stands_at or STANDS_AT, "blocks": blocks, **top})


def refusal(blocks, **kw) -> str:
    with pytest.raises(DesignError) as e:
        load_design(text(blocks, **kw))
    return str(e.value)


def placed(blocks, **kw):
    return {b.id: b for b in resolve(load_design(text(blocks, **kw)))}


# --- the shipped designs ---------------------------------------------------------------------

def test_the_castle_wall_and_staircase_are_shipped_and_load():
    names = {p.stem for p in shipped_designs()}
    assert {"castle", "wall", "staircase"} <= names
    for path in shipped_designs():
        design = load_design(path)
        assert design.name == path.stem
        check_materials(design, bill_of_materials(design))


def test_the_castle_has_twelve_blocks_three_courses_and_a_bridge_over_a_gap():
    design = load_design(design_path("castle"))
    blocks = resolve(design)
    assert len(blocks) >= 12
    assert len({b.level for b in blocks}) >= 3
    by_id = {b.id: b for b in blocks}
    bridges = [b for b in blocks if len(b.supports) >= 2]
    assert bridges
    for bridge in bridges:
        under = set().union(*(by_id[s].cells for s in bridge.supports))
        assert bridge.cells - under, f"{bridge.id} covers no gap"


# --- the format ------------------------------------------------------------------------------

def test_an_unknown_class_is_refused_naming_the_block_the_field_and_the_known_classes():
    msg = refusal([block("b1", "X1-Y5-Z2", 0, 0, 0)])
    assert "block 'b1'" in msg and "field 'class'" in msg and "'X1-Y5-Z2'" in msg and "X2-Y2-Z2-FILLET" in msg


@pytest.mark.parametrize("field", ["id", "class", "yaw"])
def test_a_missing_field_is_refused(field):
    b = block("b1", "X1-Y2-Z2", 0, 0, 0)
    del b[field]
    msg = refusal([b])
    assert (f"field {field!r} is missing" in msg or (field == "id" and "field 'blocks[0].id'" in msg)), msg


def test_a_missing_position_and_two_positions_are_refused():
    b = block("b1", "X1-Y2-Z2", 0, 0, 0)
    del b["at"]
    assert "exactly one of 'at'" in refusal([b])
    b = block("b1", "X1-Y2-Z2", 0, 0, 0)
    b["at_m"] = {"x": 0.032, "y": 0.016, "z": 0.0}
    assert "exactly one of 'at'" in refusal([b])


def test_an_extra_field_is_refused_naming_it():
    b = block("b1", "X1-Y2-Z2", 0, 0, 0)
    b["colour"] = "red"
    msg = refusal([b])
    assert "block 'b1', field 'colour': 'red' is not allowed; allowed: only the fields" in msg
    b = block("b1", "X1-Y2-Z2", 0, 0, 0)
    b["at"]["z"] = 1
    assert "at.z" in refusal([b])
    assert "field 'owner'" in refusal([block("b1", "X1-Y2-Z2", 0, 0, 0)], owner="me")


@pytest.mark.parametrize("yaw", [1.5, 1.0, 4, -1, True, "1"])
def test_a_yaw_that_is_not_a_whole_quarter_turn_0_to_3_is_refused(yaw):
    msg = refusal([block("b1", "X1-Y2-Z2", 0, 0, 0, yaw=yaw)])
    assert "block 'b1'" in msg and "field 'yaw'" in msg and repr(yaw) in msg and "quarter turns, 0..3" in msg


def test_the_structure_yaw_must_be_whole_quarter_turns_too():
    msg = refusal([block("b1", "X1-Y2-Z2", 0, 0, 0)], stands_at={"x": 0.3, "y": 0.55, "yaw": 0.5})
    assert "field 'stands_at.yaw'" in msg and "0.5" in msg


@pytest.mark.parametrize("field,value", [("x", 0.5), ("level", -1), ("level", 1.0)])
def test_cells_and_levels_must_be_whole_numbers(field, value):
    b = block("b1", "X1-Y2-Z2", 0, 0, 0)
    b["at"][field] = value
    msg = refusal([b])
    assert f"field 'at.{field}'" in msg and repr(value) in msg


def test_a_duplicate_id_is_refused():
    msg = refusal([block("b1", "X1-Y2-Z2", 0, 0, 0), block("b1", "X1-Y2-Z2", 0, 3, 0)])
    assert "block 'b1', field 'id'" in msg


def test_text_that_is_not_yaml_and_a_missing_file_are_refused():
    with pytest.raises(DesignError, match="not YAML"):
        load_design("name: [x\nblocks: {")
    with pytest.raises(DesignError, match="cannot be read"):
        load_design("/nonexistent/castle.yaml")


def test_at_m_says_the_same_as_at():
    by_cells = placed([block("b1", "X1-Y4-Z2", 0, 0, 0), block("b2", "X1-Y2-Z2", 1, 0, 2)])
    in_metres = placed([block("b1", "X1-Y4-Z2", 0, 0, 0),
                        {"id": "b2", "class": "X1-Y2-Z2", "at_m": {"x": 2 * UNIT_XY_M, "y": 0.5 * UNIT_XY_M,
                                                                   "z": 2 * UNIT_Z_M - HEIGHT_GAP_M}, "yaw": 0}])
    assert by_cells["b2"] == in_metres["b2"]


def test_at_m_off_the_stud_grid_is_refused():
    msg = refusal([{"id": "b1", "class": "X1-Y2-Z2", "at_m": {"x": 0.040, "y": 0.016, "z": 0.0}, "yaw": 0}])
    assert "block 'b1', field 'at_m.x'" in msg and "stud grid" in msg


# --- the structure ---------------------------------------------------------------------------

def test_overlapping_blocks_are_refused_naming_both():
    msg = refusal([block("low", "X1-Y4-Z2", 0, 0, 0), block("high", "X1-Y2-Z2", 2, 0, 1, yaw=0)])
    assert "block 'high'" in msg and "'low'" in msg and "height unit 1" in msg


def test_blocks_that_only_touch_do_not_overlap():
    load_design(text([block("a", "X1-Y2-Z2", 0, 0, 0), block("b", "X1-Y2-Z2", 2, 0, 0),
                      block("c", "X1-Y2-Z1", 0, 0, 2)]))


def test_a_floating_block_is_refused():
    msg = refusal([block("base", "X1-Y2-Z2", 0, 0, 0), block("kite", "X1-Y2-Z2", 4, 0, 2)])
    assert "block 'kite', field 'at.level'" in msg and "2" in msg and "nothing under its cells" in msg


def test_a_block_above_a_gap_in_height_floats():
    """Z1 under a level-2 block: its top is level 1, not 2."""
    msg = refusal([block("base", "X1-Y2-Z1", 0, 0, 0), block("top", "X1-Y2-Z2", 0, 0, 2)])
    assert "block 'top'" in msg and "at.level" in msg


def test_a_sloped_top_carries_on_its_stud_cell_only():
    # CHAMFER at yaw 0: the stud on the +x unit (cell 1), the slope over cell 0
    base = block("chamfer", "X1-Y2-Z2-CHAMFER", 0, 0, 0)
    msg = refusal([base, block("on-slope", "X1-Y1-Z2", 0, 0, 2)])
    assert "block 'on-slope'" in msg and "'chamfer'" in msg and "no stud" in msg
    assert placed([base, block("on-stud", "X1-Y1-Z2", 1, 0, 2)])["on-stud"].supports == ("chamfer",)
    # turned a half turn, the stud is on cell 0
    assert placed([dict(base, yaw=2), block("on-stud", "X1-Y1-Z2", 0, 0, 2)])["on-stud"].supports == ("chamfer",)


def test_a_twinfillet_carries_nothing_on_the_grid():
    msg = refusal([block("twin", "X1-Y2-Z2-TWINFILLET", 0, 0, 0), block("top", "X1-Y1-Z2", 0, 0, 2)])
    assert "block 'top'" in msg


def test_a_bridge_resting_on_two_blocks_is_accepted():
    got = placed([block("left", "X1-Y2-Z2", 0, 0, 0, yaw=1), block("right", "X1-Y2-Z2", 3, 0, 0, yaw=1),
                  block("bridge", "X1-Y4-Z2", 0, 0, 2)])
    assert set(got["bridge"].supports) == {"left", "right"}


def test_a_block_whose_centre_is_not_over_what_carries_it_is_refused():
    # an X1-Y2 on one X1-Y1: its centre over the pillar's edge (it stood 7-9 deg tilted)
    msg = refusal([block("pillar", "X1-Y1-Z2", 0, 0, 0), block("arm", "X1-Y2-Z1", 0, 0, 2)])
    assert "block 'arm', field 'at'" in msg and "would tip over" in msg and "(x 0 .. 1, y 0 .. 1)" in msg
    # the same, half on a two-cell block
    msg = refusal([block("base", "X1-Y2-Z2", 0, 0, 0), block("over", "X1-Y2-Z2", 1, 0, 2)])
    assert "block 'over'" in msg and "would tip over" in msg


def test_a_block_over_its_supports_or_bridging_two_stands():
    placed([block("base", "X1-Y4-Z2", 0, 0, 0), block("on", "X1-Y2-Z2", 1, 0, 2)])         # over two of four cells
    placed([block("a", "X1-Y2-Z2", 0, 0, 0), block("b", "X1-Y2-Z2", 2, 0, 0),
            block("joint", "X1-Y2-Z2", 1, 0, 2)])                                           # across a joint


# --- the nesting height and the world pose ---------------------------------------------------

def test_a_block_rests_on_the_lower_body_top():
    got = placed([block("a", "X1-Y2-Z2", 0, 0, 0), block("b", "X1-Y2-Z2", 0, 0, 2), block("c", "X1-Y2-Z1", 0, 0, 4)])
    z2, z1 = block_class("X1-Y2-Z2").height_m, block_class("X1-Y2-Z1").height_m
    assert got["a"].centre_m[2] == pytest.approx(world.TABLE_TOP_Z_M + z2 / 2)
    assert got["b"].centre_m[2] == pytest.approx(world.TABLE_TOP_Z_M + z2 + z2 / 2)
    # the course's tower of two Z2 blocks: 37.5 + 37.5 mm of bodies; a block at level L on k
    # blocks rests k * HEIGHT_GAP_M below L * UNIT_Z_M
    assert got["b"].bottom_z_m - world.TABLE_TOP_Z_M == pytest.approx(0.0375)
    assert got["c"].bottom_z_m - world.TABLE_TOP_Z_M == pytest.approx(4 * UNIT_Z_M - 2 * HEIGHT_GAP_M)
    assert got["c"].centre_m[2] == pytest.approx(world.TABLE_TOP_Z_M + 2 * z2 + z1 / 2)


def test_a_bridge_on_supports_of_unequal_height_rests_on_the_higher():
    got = placed([block("z2", "X1-Y2-Z2", 0, 0, 0, yaw=1), block("z1-low", "X1-Y2-Z1", 3, 0, 0, yaw=1),
                  block("z1-high", "X1-Y2-Z1", 3, 0, 1, yaw=1), block("bridge", "X1-Y4-Z2", 0, 0, 2)])
    assert set(got["bridge"].supports) == {"z2", "z1-high"}
    assert got["bridge"].bottom_z_m == pytest.approx(world.TABLE_TOP_Z_M + block_class("X1-Y2-Z2").height_m)


def test_the_structure_frame_turns_with_stands_at():
    stands = {"x": 0.6, "y": 0.5, "yaw": 1}
    got = placed([block("b", "X1-Y2-Z2", 1, 0, 0)], stands_at=stands)["b"]
    # footprint centre (2, 0.5) pitches along the structure's x, y; turned a quarter turn
    assert got.centre_m[0] == pytest.approx(0.6 - 0.5 * UNIT_XY_M)
    assert got.centre_m[1] == pytest.approx(0.5 + 2 * UNIT_XY_M)
    assert got.yaw_rad == pytest.approx(1.5707963267948966)
    assert got.cells == frozenset({(1, 0), (2, 0)})


# --- the reach -------------------------------------------------------------------------------

def test_a_block_under_the_base_axis_is_refused():
    # centre at the base axis (0.5, 0.35): X1-Y2 at yaw 0 centre = corner + (32, 16) mm
    stands = {"x": 0.5 - UNIT_XY_M, "y": 0.35 - UNIT_XY_M / 2, "yaw": 0}
    msg = refusal([block("b", "X1-Y2-Z2", 0, 0, 0)], stands_at=stands)
    assert "block 'b', field 'at'" in msg and "base axis" in msg and "0.000 m" in msg


@pytest.mark.parametrize("stands", [{"x": 0.98, "y": 0.5, "yaw": 0},     # off the table's far edge
                                    {"x": 0.3, "y": 0.12, "yaw": 0},     # on the strip
                                    {"x": 0.3, "y": 0.79, "yaw": 0}])    # off the front edge
def test_a_block_off_the_free_table_is_refused(stands):
    msg = refusal([block("b", "X1-Y2-Z2", 0, 0, 0)], stands_at=stands)
    assert "block 'b', field 'at'" in msg and "corner_world_m" in msg and "in front of the strip" in msg


# --- materials -------------------------------------------------------------------------------

def test_check_materials_names_the_class_and_both_counts():
    design = load_design(design_path("castle"))
    need = bill_of_materials(design)
    check_materials(design, need)
    short = copy.copy(need)
    short["X1-Y2-Z2"] -= 1
    with pytest.raises(DesignError) as e:
        check_materials(design, short)
    assert str(e.value) == (f"design 'castle' needs {need['X1-Y2-Z2']} blocks of class X1-Y2-Z2; "
                            f"the scene has {need['X1-Y2-Z2'] - 1}")
    # one of each class, as a default scene has: the first class short in slot order is named
    with pytest.raises(DesignError) as e:
        check_materials(design, Counter({c: 1 for c in need}))
    assert str(e.value) == f"design 'castle' needs {need['X1-Y1-Z2']} blocks of class X1-Y1-Z2; the scene has 1"


def test_the_bill_counts_each_class():
    design = load_design(text([block("a", "X1-Y2-Z2", 0, 0, 0), block("b", "X1-Y2-Z2", 0, 3, 0),
                               block("c", "X1-Y1-Z2", 4, 0, 0)]))
    assert bill_of_materials(design) == Counter({"X1-Y2-Z2": 2, "X1-Y1-Z2": 1})


# --- the command -----------------------------------------------------------------------------

def test_the_command_prints_the_blocks_in_build_order_or_the_refusal(tmp_path):
    ok = subprocess.run([sys.executable, "-m", "ur5_block_sorter.design", "castle"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    design = load_design(design_path("castle"))
    for b in design.blocks:
        assert f" {b.id} " in ok.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text(text([block("b1", "X9-Y2-Z2", 0, 0, 0)]))
    out = subprocess.run([sys.executable, "-m", "ur5_block_sorter.design", str(bad)], capture_output=True, text=True)
    assert out.returncode == 1 and "block 'b1', field 'class'" in out.stderr


def test_a_design_the_planner_cannot_set_from_the_table_is_refused_naming_the_block_and_why():
    # the shipped castle as it first stood (x 0.30): its right tower's centres lie 0.20 m from
    # the base axis, off the unreachable disc, but from most of the table the forearm would fold
    # towards the back wall on the way there
    from ur5_block_sorter.design import design_path
    castle = yaml.safe_load(design_path("castle").read_text())
    castle["stands_at"] = {"x": 0.30, "y": 0.50, "yaw": 0}
    with pytest.raises(DesignError) as e:
        load_design(yaml.safe_dump(castle))
    msg = str(e.value)
    assert "block 'tower-b-1'" in msg and "field 'at'" in msg
    assert "the forearm would come within" in msg and "back wall setting it down at the place" in msg
    assert "picked at world" in msg
