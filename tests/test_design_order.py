"""The build order (ur5_block_sorter.design.order): every block after the blocks it rests on, every
grasp clear of the blocks standing, a reorder where the fingers' sweep asks for one, and a
refusal naming the block where no order works."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from ur5_block_sorter import world
from ur5_block_sorter.block_classes import block_class
from ur5_block_sorter.design import DesignError, build_order, load_design, shipped_designs
from ur5_block_sorter.design import clearance
from ur5_block_sorter.design import order as search
from ur5_block_sorter.design.structure import resolve

STANDS_AT = {"x": 0.3, "y": 0.55, "yaw": 0}


def block(id_, cls, x, y, level, yaw=0):
    return {"id": id_, "class": cls, "at": {"x": x, "y": y, "level": level}, "yaw": yaw}


def design_of(blocks, stands_at=None):
    return load_design(yaml.safe_dump({"name": "test", "stands_at": stands_at or STANDS_AT, "blocks": blocks}))


def assert_buildable(order):
    """Each block after those it rests on, and its grasp clear of every block placed before it."""
    seen = []
    for b in order:
        assert set(b.supports) <= {s.id for s in seen}, f"{b.id} before one of {b.supports}"
        assert b.grasp_yaw_rad in [pytest.approx(g) for g in clearance.grasp_yaws_rad(b)]
        hit = [s.id for s in seen if clearance.hits(s, b, b.grasp_yaw_rad)]
        assert not hit, f"placing {b.id} the fingers hit {hit}"
        seen.append(b)


@pytest.mark.parametrize("path", shipped_designs(), ids=lambda p: p.stem)
def test_every_shipped_design_has_a_build_order(path):
    design = load_design(path)
    order = build_order(design)
    assert sorted(b.id for b in order) == sorted(b.id for b in design.blocks)
    assert_buildable(order)


def test_the_order_keeps_the_world_poses_of_the_design():
    design = load_design(shipped_designs()[0])
    assert {b.id: b.centre_m for b in build_order(design)} == {b.id: b.centre_m for b in resolve(design)}


def _random_stacks(rng: np.random.Generator, n_blocks: int) -> list[dict]:
    """Blocks dropped on two rows three cells apart (so no finger reaches the other row), each
    block plain-topped, its long side along the row, resting on the highest cells under it; one
    whose centre would not lie over them (loader.BALANCE_MARGIN_PITCHES) is left out."""
    plain = [c for c in ("X1-Y1-Z2", "X1-Y2-Z1", "X1-Y2-Z2", "X1-Y3-Z2", "X1-Y4-Z1", "X1-Y4-Z2")]
    heights = {0: np.zeros(8, int), 3: np.zeros(8, int)}
    out = []
    for k in range(n_blocks):
        cls = block_class(plain[rng.integers(len(plain))])
        row = int(rng.choice([0, 3]))
        x = int(rng.integers(0, 8 - cls.ny + 1))
        level = int(heights[row][x:x + cls.ny].max())
        carried = [x + i for i in range(cls.ny) if level and heights[row][x + i] == level]
        centre = x + cls.ny / 2
        if carried and not min(carried) + 0.25 <= centre <= max(carried) + 1 - 0.25:
            continue            # it would tip over: the loader refuses it
        heights[row][x:x + cls.ny] = level + cls.nz
        out.append(block(f"b{k}", cls.name, x, row, level, yaw=int(rng.choice([0, 2]))))
    return out


def test_random_small_stacks_are_ordered_after_their_supports():
    rng = np.random.default_rng(31)
    built = 0
    for trial in range(60):
        design = design_of(_random_stacks(rng, int(rng.integers(2, 9))))
        try:
            order = build_order(design)
        except DesignError as e:
            assert "no build order" in str(e)
            continue
        assert sorted(b.id for b in order) == sorted(b.id for b in design.blocks)
        assert_buildable(order)
        built += 1
    assert built >= 50, f"only {built} of 60 random stacks got an order"


def test_supports_come_first_whatever_the_preference():
    """The preference (lower levels first) already puts supports first; the search keeps them
    first when it is shuffled too."""
    rng = np.random.default_rng(7)
    for trial in range(20):
        design = design_of(_random_stacks(rng, int(rng.integers(3, 8))))
        plan = search._Plan(resolve(design))
        plan.preference = [int(k) for k in rng.permutation(len(plan.blocks))]
        steps = search._Search(plan).run(frozenset(), [])
        assert steps is not None
        placed = set()
        for c, _ in steps:
            assert plan.supports[c] <= placed, f"{plan.blocks[c].id} before what carries it"
            placed.add(c)


def test_lower_levels_first_and_farther_from_the_base_first():
    # two lone blocks on the table and one on the nearer: the farther (greater y, the base axis
    # at y = 0.35) first, then the nearer, then the one on top
    order = build_order(design_of([block("near", "X1-Y2-Z2", 0, 0, 0), block("far", "X1-Y2-Z2", 0, 4, 0),
                                   block("top", "X1-Y2-Z2", 0, 0, 2)]))
    assert [b.id for b in order] == ["far", "near", "top"]
    bx, by = world.BASE_AXIS_XY_M
    assert math.hypot(order[0].centre_m[0] - bx, order[0].centre_m[1] - by) > \
        math.hypot(order[1].centre_m[0] - bx, order[1].centre_m[1] - by)


def test_the_fingers_sweep_forces_a_reorder():
    # 'across' (long side along y, cells (1, 1), (1, 2)) stands where a finger of 'along' (long
    # side along x, cells (0, 0), (1, 0)) comes down; its own fingers, across x at y 1..2, miss
    # 'along'. The preference puts 'across' first (farther from the base), so the order must
    # turn it round.
    blocks = [block("along", "X1-Y2-Z2", 0, 0, 0, yaw=0), block("across", "X1-Y2-Z2", 1, 1, 0, yaw=1)]
    placed = {b.id: b for b in resolve(design_of(blocks))}
    along, across = placed["along"], placed["across"]
    assert all(clearance.hits(across, along, g) for g in clearance.grasp_yaws_rad(along))
    assert not any(clearance.hits(along, across, g) for g in clearance.grasp_yaws_rad(across))
    bx, by = world.BASE_AXIS_XY_M
    assert math.dist(across.centre_m[:2], (bx, by)) > math.dist(along.centre_m[:2], (bx, by))
    assert [b.id for b in build_order(design_of(blocks))] == ["along", "across"]


def test_a_square_is_grasped_a_quarter_turn_round_when_studs_stand_beside_it():
    # a one-stud block on the far cell of a two-unit block: fingers along the pillar's length
    # would come down on its other stud; a quarter turn, they close across the free faces
    order = build_order(design_of([block("pillar", "X1-Y2-Z2", 0, 0, 0, yaw=1), block("cap", "X1-Y1-Z2", 0, 1, 2)]))
    cap = order[-1]
    assert cap.id == "cap" and cap.yaw_rad == 0.0
    assert abs(abs(cap.grasp_yaw_rad) - math.pi / 2) < 1e-9


def test_blocks_side_by_side_along_their_long_faces_are_refused_naming_the_block():
    # whichever stands first, the fingers of the other come down inside it
    with pytest.raises(DesignError) as e:
        build_order(design_of([block("a", "X1-Y2-Z2", 0, 0, 0), block("b", "X1-Y2-Z2", 0, 1, 0)]))
    msg = str(e.value)
    # 'b' is farther from the base: the search places it first, and then cannot place 'a'
    assert msg.startswith("design 'test', block 'a': no build order places it")
    assert "the fingers hit 'b'" in msg and "placed 1 of 2 blocks" in msg


def test_a_block_walled_in_by_a_higher_neighbour_needs_it_after():
    # 'low' on the table beside a pillar; 'ledge' rests on the pillar (its centre over it) and
    # hangs over 'low''s long face: placed before 'low', it stands where low's fingers come down; after, its own
    # fingers stop above low's studs
    blocks = [block("pillar-1", "X1-Y2-Z2", 0, 0, 0), block("pillar-2", "X1-Y2-Z2", 0, 0, 2),
              block("ledge", "X1-Y3-Z2", 0, 0, 4), block("low", "X1-Y2-Z2", 2, 1, 0)]
    ids = [b.id for b in build_order(design_of(blocks))]
    assert ids.index("low") < ids.index("ledge")
