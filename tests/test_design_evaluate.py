"""design.evaluate: each design block against the block of its class standing nearest its pose."""
from __future__ import annotations

import math

import pytest

from ur5_block_sorter.design import build_order, design_path, load_design
from ur5_block_sorter.design.evaluate import MAX_OFF_M, BlockPose, compare

CASTLE = build_order(load_design(design_path("castle")))


def as_built(blocks, shift_m=(0.0, 0.0, 0.0), turn_rad=0.0):
    return [BlockPose(b.class_name, tuple(c + d for c, d in zip(b.centre_m, shift_m)), b.yaw_rad + turn_rad, 0.0)
            for b in blocks]


def test_a_structure_standing_as_designed_passes_every_block():
    verdicts = compare(CASTLE, list(reversed(as_built(CASTLE))))
    assert all(v.as_designed for v in verdicts) and max(v.off_m for v in verdicts) == pytest.approx(0.0)


def test_blocks_of_a_class_that_swapped_places_both_count():
    towers = [b for b in CASTLE if b.class_name == "X1-Y2-Z2"][:2]
    final = as_built(towers[::-1])
    assert [v.final_m for v in compare(towers, final)] == [tuple(b.centre_m) for b in towers]


@pytest.mark.parametrize("shift, turn, ok", [
    ((0.002, 0.0, 0.0), 0.0, True),
    ((0.0025, 0.0025, 0.0), 0.0, False),               # 3.5 mm
    ((0.0, 0.0, 0.0), math.radians(2.9), True),
    ((0.0, 0.0, 0.0), math.radians(3.2), False),
    ((0.0, 0.0, 0.0), math.pi, True),                  # a half turn of a symmetric footprint
])
def test_the_tolerance_is_3_mm_and_3_deg(shift, turn, ok):
    block = CASTLE[0]
    assert compare([block], as_built([block], shift, turn))[0].as_designed is ok


def test_a_tilted_block_is_not_as_designed():
    block = CASTLE[0]
    final = [BlockPose(block.class_name, tuple(block.centre_m), block.yaw_rad, math.radians(5))]
    assert not compare([block], final)[0].as_designed


def test_a_block_with_no_block_of_its_class_left_is_unmatched():
    twins = [b for b in CASTLE if b.class_name == "X1-Y1-Z2"]
    verdicts = compare(twins, as_built(twins[:1]))
    assert sum(v.final_m is None for v in verdicts) == len(twins) - 1
    assert all(v.off_m > MAX_OFF_M for v in verdicts if v.final_m is None)

