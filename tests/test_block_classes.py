"""The block catalogue of SPEC.md."""
from __future__ import annotations

import math

import pytest

from ur5_block_sorter import block_classes as bc


def test_eleven_classes_in_spec_order_with_their_sizes():
    assert len(bc.BLOCK_CLASSES) == 11
    assert bc.CLASS_NAMES[0] == "X1-Y1-Z2" and bc.CLASS_NAMES[-1] == "X2-Y2-Z2-FILLET"
    c = bc.block_class("X1-Y4-Z1")
    # the course's blocks: sides 32 n - 1 mm, bodies 19 n - 0.5 mm, studs 19.5 mm on top
    assert (c.index, c.length_m, c.width_m, c.height_m) == pytest.approx((7, 0.127, 0.031, 0.0185))
    assert c.top_of_studs_m == pytest.approx(0.038)
    x2 = bc.block_class("X2-Y2-Z2-FILLET")
    assert (x2.length_m, x2.width_m, x2.height_m, x2.top_of_studs_m) == pytest.approx((0.063, 0.063, 0.0375, 0.057))
    assert bc.block_class("X1-Y3-Z2-FILLET").top == "FILLET"
    assert bc.block_class("X1-Y2-Z2").top == "STUDS"


def test_slots_are_on_the_strip_and_do_not_overlap():
    slots = [c.slot_position_m() for c in bc.BLOCK_CLASSES]
    assert slots[0][0] == pytest.approx(0.5 / 11) and slots[10][0] == pytest.approx(10.5 / 11)
    for c, (x, y, z) in zip(bc.BLOCK_CLASSES, slots):
        assert y == 0.075 and z == pytest.approx(1.025 + c.height_m / 2)
        # footprint along world x at the slot yaw (pi/2) is the short side
        assert c.width_m < 1 / 11 - 0.02
        assert 0.005 < y - c.length_m / 2 and y + c.length_m / 2 < 0.155


def test_unknown_and_malformed_names_are_refused():
    with pytest.raises(ValueError, match="unknown block class 'X9-Y9-Z9'"):
        bc.block_class("X9-Y9-Z9")
    with pytest.raises(ValueError, match="malformed"):
        bc.parse_class_name("brick")


def test_yaw_error_modulo_symmetry():
    assert bc.yaw_error_rad(0.1, math.pi + 0.1, math.pi) == pytest.approx(0.0, abs=1e-12)
    assert bc.yaw_error_rad(0.0, math.pi / 2 - 0.05, math.pi / 2) == pytest.approx(0.05)
    assert bc.yaw_error_rad(0.0, 0.3, math.pi) == pytest.approx(0.3)


def test_longest_alike_is_the_longest_possible_class_of_the_same_width_and_height_whatever_its_top():
    from ur5_block_sorter.block_classes import longest_alike

    assert longest_alike("X1-Y1-Z2", ["X1-Y1-Z2", "X1-Y3-Z2", "X1-Y2-Z2"]) == "X1-Y3-Z2"
    # a far FILLET whose slope faces away reads as the square of its flat end
    assert longest_alike("X1-Y1-Z2", ["X1-Y1-Z2", "X1-Y2-Z2-CHAMFER", "X1-Y3-Z2-FILLET"]) == "X1-Y3-Z2-FILLET"
    assert longest_alike("X1-Y1-Z2", ["X2-Y2-Z2", "X1-Y4-Z1"]) == "X1-Y1-Z2"   # other width, other height
    assert longest_alike("X1-Y2-Z2", ["X1-Y4-Z2"]) == "X1-Y4-Z2"
    assert longest_alike("X1-Y4-Z2", ["X1-Y2-Z2"]) == "X1-Y4-Z2"


def test_of_two_equal_squares_the_sloped_one_is_grasped_across_its_slope():
    from ur5_block_sorter.block_classes import longest_alike

    assert longest_alike("X2-Y2-Z2", ["X2-Y2-Z2", "X2-Y2-Z2-FILLET"]) == "X2-Y2-Z2-FILLET"
    assert longest_alike("X2-Y2-Z2-FILLET", ["X2-Y2-Z2"]) == "X2-Y2-Z2-FILLET"
    # an equally long non-square sibling changes nothing: its grasp closes across it anyway
    assert longest_alike("X1-Y2-Z2", ["X1-Y2-Z2-CHAMFER"]) == "X1-Y2-Z2"


def test_longest_alike_names_an_unknown_class():
    from ur5_block_sorter.block_classes import longest_alike

    with pytest.raises(ValueError, match="unknown block class"):
        longest_alike("X1-Y1-Z2", ["X9"])
