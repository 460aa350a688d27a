"""design.site: the world rectangle a design's blocks cover, grown by the fingers' margin: the
shipped castle's, a turned structure's, and bad margins refused."""
from __future__ import annotations

import math

import pytest
import yaml

from ur5_block_sorter.block_classes import block_class
from ur5_block_sorter.design import design_path, load_design, site_rectangle_m
from ur5_block_sorter.design.site import DEFAULT_MARGIN_M, footprint_corners_m
from ur5_block_sorter.design.structure import resolve

EXACT_M = 1e-12


def _extent_m(design) -> tuple[float, float, float, float]:
    """The blocks' own axis-aligned extent (x_min, y_min, x_max, y_max), from each block's half
    sizes along world x and y (found apart from site's corners: yaws are quarter turns)."""
    boxes = []
    for b in resolve(design):
        cls = block_class(b.class_name)
        c, s = abs(math.cos(b.yaw_rad)), abs(math.sin(b.yaw_rad))
        hx, hy = (c * cls.length_m + s * cls.width_m) / 2, (s * cls.length_m + c * cls.width_m) / 2
        boxes.append((b.centre_m[0] - hx, b.centre_m[1] - hy, b.centre_m[0] + hx, b.centre_m[1] + hy))
    return (min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes), max(b[3] for b in boxes))


def test_the_castles_rectangle_holds_every_footprint_corner_and_exceeds_them_by_the_margin():
    castle = load_design(design_path("castle"))
    rect = site_rectangle_m(castle)
    for block in resolve(castle):
        for x, y in footprint_corners_m(block):
            assert rect[0] + DEFAULT_MARGIN_M - EXACT_M <= x <= rect[2] - DEFAULT_MARGIN_M + EXACT_M, block.id
            assert rect[1] + DEFAULT_MARGIN_M - EXACT_M <= y <= rect[3] - DEFAULT_MARGIN_M + EXACT_M, block.id
    x0, y0, x1, y1 = _extent_m(castle)
    assert rect == pytest.approx((x0 - 0.03, y0 - 0.03, x1 + 0.03, y1 + 0.03), abs=EXACT_M)


def test_the_castles_rectangle_is_its_grid_of_four_by_three_pitches_less_a_side_gap():
    # 4 x 3 cells of 32 mm; the outer bodies are 1 mm short of their cells (sides of 32 n - 1 mm).
    rect = site_rectangle_m(load_design(design_path("castle")), margin_m=0.0)
    assert rect[2] - rect[0] == pytest.approx(4 * 0.032 - 0.001, abs=EXACT_M)
    assert rect[3] - rect[1] == pytest.approx(3 * 0.032 - 0.001, abs=EXACT_M)


@pytest.mark.parametrize("margin_m", [0.0, 0.01, 0.05])
def test_the_margin_grows_the_rectangle_by_as_much_on_every_side(margin_m):
    castle = load_design(design_path("castle"))
    bare = site_rectangle_m(castle, margin_m=0.0)
    grown = site_rectangle_m(castle, margin_m=margin_m)
    assert grown == pytest.approx((bare[0] - margin_m, bare[1] - margin_m, bare[2] + margin_m, bare[3] + margin_m),
                                  abs=EXACT_M)


def test_a_turned_structures_long_block_lies_along_world_y():
    text = yaml.safe_dump({"name": "turned", "stands_at": {"x": 0.3, "y": 0.55, "yaw": 1},
                           "blocks": [{"id": "a", "class": "X1-Y4-Z2", "at": {"x": 0, "y": 0, "level": 0},
                                       "yaw": 0}]})
    cls = block_class("X1-Y4-Z2")
    x0, y0, x1, y1 = site_rectangle_m(load_design(text), margin_m=0.02)
    assert (x1 - x0, y1 - y0) == pytest.approx((cls.width_m + 0.04, cls.length_m + 0.04), abs=EXACT_M)


@pytest.mark.parametrize("margin_m", [-0.01, math.nan, math.inf])
def test_a_bad_margin_is_refused(margin_m):
    with pytest.raises(ValueError, match=r"margin_m = .* is not allowed; allowed: a finite number >= 0"):
        site_rectangle_m(load_design(design_path("castle")), margin_m=margin_m)


def test_the_castle_tops_out_at_its_third_course_s_studs():
    from ur5_block_sorter import world
    from ur5_block_sorter.design.site import structure_top_z_m
    z2 = block_class("X1-Y1-Z2")
    assert structure_top_z_m(load_design(design_path("castle"))) == pytest.approx(
        world.TABLE_TOP_Z_M + 3 * z2.height_m + z2.top_of_studs_m - z2.height_m, abs=1e-9)


@pytest.mark.parametrize("point, hidden", [
    ((0.0, 0.0, -1.0), True),      # straight below the box
    ((0.0, 0.0, 0.5), True),       # inside it
    ((5.0, 0.0, 0.0), False),      # off to the side: the line of sight passes beside it
    ((3.0, 0.0, -1.0), False),     # the line of sight passes over its edge at x = 1 (at z = 6.3)
    ((0.0, 0.0, 5.0), False),      # between the eye and the box
])
def test_a_point_is_hidden_only_where_the_line_of_sight_crosses_the_box(point, hidden):
    from ur5_block_sorter.design.site import hidden_behind
    assert hidden_behind(point, (-1, -1, 0), (1, 1, 1), (0, 0, 10)) is hidden
