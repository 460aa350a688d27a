"""sim.spawner without physics: upright scenes as they always were, lying blocks' footprints
apart and reachable, repeated classes, keep_clear rectangles no block spawns over."""
from __future__ import annotations

import collections
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ur5_block_sorter import block_classes, block_pose, design, world
from ur5_block_sorter.sim import SimConfig, spawner

#: The upright layouts of seeds 0-20 (8, 11 and 15 blocks) as the spawner made them before it
#: drew lying poses: class, x, y, yaw, colour of each block.
RECORDED = Path(__file__).parent / "data" / "upright_layouts.json"
CFG = SimConfig()


def _layout(seed: int, n: int, poses: str, classes=None) -> list[spawner.Placement]:
    return spawner.layout(np.random.default_rng(seed), n, classes, CFG, poses)


def test_upright_scenes_are_the_ones_recorded_before_lying_poses_existed():
    recorded = json.loads(RECORDED.read_text())
    assert len(recorded) == 63
    for key, want in recorded.items():
        seed, n = map(int, key.split("/"))
        got = [[p.class_name, p.x_m, p.y_m, p.yaw_rad, list(p.colour_rgba)]
               for p in _layout(seed, n, block_pose.UPRIGHT)]
        assert got == want, f"seed {seed}, {n} blocks"


def test_upright_is_the_default_and_every_upright_block_stands_on_its_bottom():
    default = spawner.layout(np.random.default_rng(4), 8, None, CFG)
    assert default == _layout(4, 8, "upright")
    for p in default:
        assert (p.face, p.turn_xyzw) == ("bottom", (0.0, 0.0, 0.0, 1.0))
        assert p.centre_height_m == block_classes.block_class(p.class_name).height_m / 2


def _corners(p: spawner.Placement) -> np.ndarray:
    cls = block_classes.block_class(p.class_name)
    index = next(i for i, f in enumerate(spawner.RESTING_FACES) if f[2] == p.turn_xyzw)
    shape = spawner.resting_shape(cls, index)
    return spawner.footprint_corners(shape.length_m, shape.width_m, p.x_m, p.y_m, p.yaw_rad, shape.offset_m)


@pytest.mark.parametrize("seed", range(21))
def test_lying_blocks_are_apart_inside_the_table_and_clear_of_the_strip_and_the_base_axis(seed):
    placements = _layout(seed, 11, block_pose.ANY)
    corners = [_corners(p) for p in placements]
    strip_front = world.STRIP_CENTRE_M[1] + world.STRIP_SIZE_M[1] / 2
    for p, c in zip(placements, corners):
        assert c[:, 0].min() >= world.TABLE_X_RANGE_M[0] + CFG.edge_margin_m - 1e-12
        assert c[:, 0].max() <= world.TABLE_X_RANGE_M[1] - CFG.edge_margin_m + 1e-12
        assert c[:, 1].min() >= strip_front + CFG.edge_margin_m - 1e-12
        assert c[:, 1].max() <= world.TABLE_Y_RANGE_M[1] - CFG.edge_margin_m + 1e-12
        assert math.dist((p.x_m, p.y_m), world.BASE_AXIS_XY_M) >= CFG.base_clearance_m
    for a, b in itertools.combinations(corners, 2):
        assert spawner.rectangles_apart(a, b, CFG.hard_min_gap_m - 1e-9)


def test_a_lying_blocks_footprint_and_height_are_another_pair_of_its_sizes():
    s = block_classes.STUD_HEIGHT_M
    cls = block_classes.block_class("X1-Y4-Z2")
    l, w, h = cls.length_m, cls.width_m, cls.height_m
    # (footprint along x, along y, body-centre height) per face: studs reach out along the old z
    want = {"-z": (l, w, h / 2), "+z": (l, w, h / 2 + s), "+y": (l, h + s, w / 2), "-y": (l, h + s, w / 2),
            "+x": (h + s, w, l / 2), "-x": (h + s, w, l / 2)}
    for i, (down, face, _, _) in enumerate(spawner.RESTING_FACES):
        shape = spawner.resting_shape(cls, i)
        assert (shape.length_m, shape.width_m, shape.centre_height_m) == pytest.approx(want[down], abs=1e-12), down
        assert shape.face == face
        # lying, the studs' side of the footprint reaches farther from the body centre than the other
        lying = down not in ("-z", "+z")
        assert abs(shape.offset_m[0]) + abs(shape.offset_m[1]) == pytest.approx(s / 2 if lying else 0.0, abs=1e-12)


def test_the_drawn_attitude_puts_the_drawn_face_down():
    for i, (_, face, turn, _) in enumerate(spawner.RESTING_FACES):
        p = spawner.Placement("X1-Y2-Z2", 0.5, 0.5, 0.9, (1, 1, 1, 1), face, turn, 0.0)
        assert block_pose.face_down(p.orientation_xyzw()) == face
        assert np.linalg.norm(p.orientation_xyzw()) == pytest.approx(1.0)


def test_any_draws_each_kind_of_face_about_a_third_of_the_time():
    faces = collections.Counter(p.face for seed in range(40) for p in _layout(seed, 8, block_pose.ANY))
    assert set(faces) == set(block_pose.FACES)
    for face in block_pose.FACES:
        assert 0.22 <= faces[face] / 320 <= 0.45, faces


def test_any_is_reproducible_and_other_than_upright():
    assert _layout(7, 8, "any") == _layout(7, 8, "any")
    assert [p.x_m for p in _layout(7, 8, "any")] != [p.x_m for p in _layout(7, 8, "upright")]


def test_repeated_classes_are_each_a_block_of_their_own():
    classes = ["X1-Y1-Z2"] * 4 + ["X2-Y2-Z2"] * 3 + ["X1-Y4-Z1"] * 3
    for poses in block_pose.POSES:
        placements = _layout(3, 0, poses, classes)
        assert [p.class_name for p in placements] == classes
        assert len({(p.x_m, p.y_m) for p in placements}) == len(classes)
    many = _layout(5, 14, "any")
    assert len(many) == 14 and max(collections.Counter(p.class_name for p in many).values()) >= 2


def test_bad_poses_are_refused_before_anything_is_drawn():
    rng = np.random.default_rng(1)
    state = rng.bit_generator.state
    with pytest.raises(ValueError, match=r"poses = 'sideways' is not allowed; allowed: upright \| any"):
        spawner.layout(rng, 8, None, CFG, "sideways")
    assert rng.bit_generator.state == state


def _castle_site_m() -> tuple[float, float, float, float]:
    return design.site_rectangle_m(design.load_design(design.design_path("castle")))


def _clip(poly: list[np.ndarray], axis: int, bound: float, keep_below: bool) -> list[np.ndarray]:
    """Sutherland-Hodgman: the part of a convex polygon on one side of x_axis = bound."""
    out = []
    inside = (lambda p: p[axis] <= bound) if keep_below else (lambda p: p[axis] >= bound)
    for k, a in enumerate(poly):
        b = poly[(k + 1) % len(poly)]
        if inside(a):
            out.append(a)
        if inside(a) != inside(b):
            out.append(a + (b - a) * (bound - a[axis]) / (b[axis] - a[axis]))
    return out


def _overlap_area_m2(corners: np.ndarray, rect: tuple[float, float, float, float]) -> float:
    """Area shared by a footprint and an axis-aligned rectangle, found apart from the spawner's
    own separating-axis test."""
    poly = list(corners)
    for axis, bound, below in ((0, rect[0], False), (0, rect[2], True), (1, rect[1], False), (1, rect[3], True)):
        poly = _clip(poly, axis, bound, below)
        if len(poly) < 3:
            return 0.0
    xs, ys = np.array([p[0] for p in poly]), np.array([p[1] for p in poly])
    return float(abs(np.dot(xs, np.roll(ys, 1)) - np.dot(ys, np.roll(xs, 1))) / 2)


@pytest.mark.parametrize("seed", range(20))
def test_no_footprint_enters_a_keep_clear_rectangle_the_size_of_the_castles_site(seed):
    site = _castle_site_m()
    for poses in block_pose.POSES:
        placements = spawner.layout(np.random.default_rng(seed), 11, None, CFG, poses, keep_clear=[site])
        assert len(placements) == 11
        for p in placements:
            c = _corners(p)
            strictly_inside = ((c[:, 0] > site[0]) & (c[:, 0] < site[2]) & (c[:, 1] > site[1]) & (c[:, 1] < site[3]))
            assert not strictly_inside.any(), f"seed {seed}, {poses}: a corner of {p.class_name} in the site"
            assert _overlap_area_m2(c, site) < 1e-12, f"seed {seed}, {poses}: {p.class_name} over the site"


def test_the_castles_site_is_where_blocks_land_when_nothing_keeps_it_clear():
    # Otherwise the test above would pass without keep_clear doing anything.
    site = _castle_site_m()
    over = sum(_overlap_area_m2(_corners(p), site) > 0.0 for seed in range(20) for p in _layout(seed, 11, "any"))
    assert over >= 10


def test_an_empty_keep_clear_gives_the_scene_of_no_keep_clear():
    for seed, poses in itertools.product(range(5), block_pose.POSES):
        without = _layout(seed, 11, poses)
        assert spawner.layout(np.random.default_rng(seed), 11, None, CFG, poses, keep_clear=()) == without
        assert spawner.layout(np.random.default_rng(seed), 11, None, CFG, poses, keep_clear=[]) == without


def test_a_keep_clear_rectangle_over_the_whole_table_leaves_no_room():
    with pytest.raises(ValueError, match=r"could not place 3 blocks .* clear of 1 keep_clear rectangle"):
        spawner.layout(np.random.default_rng(0), 3, None, CFG, keep_clear=[(-1.0, -1.0, 2.0, 2.0)])


@pytest.mark.parametrize("rect, shown", [
    ((0.1, 0.3, math.nan, 0.5), "nan"),
    ((0.1, 0.3, 0.2, math.inf), "inf"),
    ((0.2, 0.3, 0.2, 0.5), r"0\.2, 0\.3, 0\.2, 0\.5"),      # x_min == x_max
    ((0.3, 0.3, 0.2, 0.5), r"0\.3, 0\.3, 0\.2, 0\.5"),      # x_min > x_max
    ((0.1, 0.5, 0.2, 0.4), r"0\.1, 0\.5, 0\.2, 0\.4"),      # y_min > y_max
    ((0.1, 0.3, 0.2), r"0\.1, 0\.3, 0\.2"),                 # 3 numbers
    ((0.1, 0.3, 0.2, 0.5, 0.6), r"0\.1, 0\.3, 0\.2, 0\.5, 0\.6"),
    (("a", 0.3, 0.2, 0.5), "'a'"),
    ("1234", "'1234'"),
    (0.5, r"0\.5"),
])
def test_bad_keep_clear_rectangles_are_refused_before_anything_is_drawn(rect, shown):
    rng = np.random.default_rng(1)
    state = rng.bit_generator.state
    good = (0.6, 0.5, 0.7, 0.6)
    with pytest.raises(ValueError, match=rf"keep_clear\[1\] = .*{shown}.* is not allowed; allowed: 4 finite numbers"):
        spawner.layout(rng, 8, None, CFG, keep_clear=[good, rect])
    assert rng.bit_generator.state == state
