"""The cascade with blocks vision is not sure of: look again near the camera, reject, never a
wrong slot. Driven by a small table model whose vision becomes sure of a block once it has
been set down at a look-again spot a given number of times."""
from __future__ import annotations

import math

import pytest

from ur5_block_sorter import frames, world
from ur5_block_sorter.client import Cascade, CascadeConfig, DetectedBlock, Execution, VisionAnswer
from ur5_block_sorter.client import places
from ur5_block_sorter.client.cascade import summary_lines
from ur5_block_sorter.client.places import Obstacle


class Block:
    def __init__(self, name, xy, seen_as=None, possible=(), sure_after_looks=None):
        self.name, self.xy, self.yaw = name, xy, 0.0
        self.seen_as = seen_as or name
        self.possible = tuple(possible)          # what vision cannot rule out before a look
        self.sure_after_looks = sure_after_looks  # None: never sure
        self.looks = 0
        self.where = "table"                      # "table", "slot", "reject"


class LookTable:
    def __init__(self, blocks, extra_objects=()):
        self.blocks = list(blocks)
        self.extra_objects = list(extra_objects)
        self.calls: list[str] = []

    def on_table(self):
        return [b for b in self.blocks if b.where == "table"]

    def vision(self) -> VisionAnswer:
        self.calls.append("vision")
        seen = []
        for b in self.on_table():
            sure = b.sure_after_looks is not None and b.looks >= b.sure_after_looks
            name = b.name if sure else b.seen_as
            possible = (name,) if sure or not b.possible else (b.seen_as,) + tuple(
                c for c in b.possible if c != b.seen_as)
            seen.append(DetectedBlock(name, (b.xy[0], b.xy[1], 0.889), b.yaw, possible))
        objects = tuple(Obstacle(b.xy, 0.03) for b in self.on_table()) + tuple(self.extra_objects)
        return VisionAnswer(tuple(seen), finished=not self.on_table(), objects=objects)

    def _block_at(self, det):
        return min(self.on_table(), key=lambda b: math.hypot(b.xy[0] - det.position_m[0], b.xy[1] - det.position_m[1]))

    def plan(self, det):
        self.calls.append(f"plan {det.class_name}")
        return ("slot", self._block_at(det), det.class_name)

    def plan_place(self, det, place):
        self.calls.append(f"place {det.class_name} at ({place.position_m[0]:.2f}, {place.position_m[1]:.2f})")
        return ("place", self._block_at(det), place)

    def clear_view(self):
        self.calls.append("clear")

    def execute(self, path):
        kind, block, target = path
        if kind == "slot":
            block.where, block.slot_class = "slot", target
        elif places.in_reject_tray(target.position_m[:2]):
            block.where = "reject"
        else:
            block.xy, block.yaw = target.position_m[:2], target.yaw_rad
            block.looks += 1
        return Execution(4.0, held_at_release=True)


def run(model, with_place=True, **config):
    lines: list[str] = []
    cascade = Cascade(model.vision, model.plan, model, CascadeConfig(vision_retry_wait_s=0, **config),
                      log=lines.append, sleep=lambda s: None,
                      plan_place=model.plan_place if with_place else None)
    return cascade.run(), lines


FAR = (0.9, 0.7)


def test_a_block_vision_is_not_sure_of_is_looked_at_again_near_the_camera_then_goes_to_its_own_slot():
    fillet = Block("X1-Y3-Z2-FILLET", FAR, seen_as="X1-Y1-Z2",
                   possible=("X1-Y2-Z2-CHAMFER", "X1-Y3-Z2-FILLET"), sure_after_looks=1)
    model = LookTable([fillet])
    result, lines = run(model)
    assert result.finished
    assert fillet.where == "slot" and fillet.slot_class == "X1-Y3-Z2-FILLET"
    assert [r.destination for r in result.placed] == ["look_again", "slot"]
    look = result.looks_again[0]
    x, y, _ = look.slot_position_m
    assert (x, y) in places.LOOK_SPOTS_XY_M and x <= 0.27
    sight = math.atan2(y - frames.WORLD_P_CAMERA[1], x - frames.WORLD_P_CAMERA[0])
    turn = math.remainder(fillet.yaw - sight, math.pi / 2)   # its sides at 45 deg to the line of sight
    assert abs(turn) == pytest.approx(math.pi / 4)
    assert "not sure of its class (X1-Y1-Z2, X1-Y2-Z2-CHAMFER, X1-Y3-Z2-FILLET)" in look.message
    assert any("look again at" in line for line in lines)
    assert "  looked again:  1" in summary_lines(result)


def test_a_block_still_not_sure_after_its_looks_goes_to_the_reject_tray_and_is_named():
    odd = Block("X1-Y2-Z2-CHAMFER", FAR, seen_as="X1-Y1-Z2", possible=("X1-Y2-Z2-CHAMFER",))
    model = LookTable([odd])
    result, _ = run(model, max_looks=2)
    assert result.finished and odd.where == "reject"
    assert [r.destination for r in result.placed] == ["look_again", "look_again", "reject"]
    assert odd.looks == 2
    # the second look turns the block a quarter turn from the first
    first, second = result.looks_again
    assert first.slot_position_m == second.slot_position_m
    rejected = result.rejected[0]
    assert tuple(rejected.slot_position_m[:2]) == world.REJECT_SPOTS_XY_M[0]
    assert "rejected" in rejected.message
    assert any(line.startswith("  rejected:      1  (X1-Y1-Z2)") for line in summary_lines(result))


def test_no_block_vision_is_not_sure_of_goes_to_a_class_slot():
    blocks = [Block("X1-Y2-Z2-CHAMFER", FAR, seen_as="X1-Y1-Z2", possible=("X1-Y2-Z2-CHAMFER",)),
              Block("X1-Y3-Z2-FILLET", (0.8, 0.3), seen_as="X1-Y2-Z2-CHAMFER",
                    possible=("X1-Y3-Z2-FILLET",), sure_after_looks=1)]
    model = LookTable(blocks)
    result, _ = run(model)
    slot_moves = [r for r in result.placed if r.destination == "slot"]
    assert all(r.block.sure for r in slot_moves)
    assert [r.block.class_name for r in slot_moves] == ["X1-Y3-Z2-FILLET"]
    assert blocks[0].where == "reject"


def test_without_a_way_to_set_a_block_down_elsewhere_an_unsure_block_stays_on_the_table():
    odd = Block("X1-Y2-Z2-CHAMFER", FAR, seen_as="X1-Y1-Z2", possible=("X1-Y2-Z2-CHAMFER",))
    model = LookTable([odd])
    result, _ = run(model, with_place=False)
    assert not result.finished and odd.where == "table"
    assert not result.placed
    assert "not sure of its class (X1-Y1-Z2, X1-Y2-Z2-CHAMFER)" in result.records[0].message
    assert not any(c.startswith("plan") for c in model.calls)


def test_the_look_again_spot_keeps_clear_of_what_vision_saw_and_of_another_block_looked_at():
    a = Block("X1-Y2-Z2-CHAMFER", FAR, seen_as="X1-Y1-Z2", possible=("X1-Y2-Z2-CHAMFER",), sure_after_looks=1)
    b = Block("X1-Y3-Z2-FILLET", (0.85, 0.3), seen_as="X1-Y1-Z2", possible=("X1-Y3-Z2-FILLET",),
              sure_after_looks=1)
    first_spot = places.LOOK_SPOTS_XY_M[0]
    model = LookTable([a, b], extra_objects=[Obstacle(first_spot, 0.03)])   # something stands there
    result, _ = run(model)
    spots = [tuple(r.slot_position_m[:2]) for r in result.looks_again]
    assert len(spots) == 2 and len(set(spots)) == 2 and first_spot not in spots
    radius = places.block_radius_m("X1-Y1-Z2", ("X1-Y1-Z2", "X1-Y3-Z2-FILLET"))
    assert math.dist(spots[0], spots[1]) >= 2 * radius - 1e-9
    assert result.finished and a.where == b.where == "slot"


def test_a_full_reject_tray_leaves_the_block_on_the_table_and_says_so():
    odd = Block("X1-Y2-Z2-CHAMFER", FAR, seen_as="X1-Y1-Z2", possible=("X1-Y2-Z2-CHAMFER",))
    model = LookTable([odd])
    result, _ = run(model, max_looks=1, reject_spots=())
    assert odd.where == "table" and not result.finished
    assert any("reject tray is full" in r.message for r in result.records)


@pytest.mark.parametrize("returned, possible, expected", [
    ("X1-Y1-Z2", ("X1-Y1-Z2",), math.hypot(0.0155, 0.0155)),
    ("X1-Y1-Z2", ("X1-Y1-Z2", "X1-Y3-Z2-FILLET"), math.hypot(0.095 - 0.0155, 0.0155)),
])
def test_the_radius_of_an_unsure_block_holds_its_longest_possible_class_seen_from_one_end(returned, possible,
                                                                                       expected):
    assert places.block_radius_m(returned, possible) == pytest.approx(expected)


def test_look_spots_lie_near_the_camera_on_the_table_and_reject_spots_in_the_tray():
    for xy in places.LOOK_SPOTS_XY_M:
        assert places.fits_on_table(xy, 0.08)
        assert math.hypot(xy[0] - world.BASE_AXIS_XY_M[0], xy[1] - world.BASE_AXIS_XY_M[1]) >= 0.2
    assert all(places.in_reject_tray(xy) and not places.fits_on_table(xy, 0.0) for xy in world.REJECT_SPOTS_XY_M)
    # a block set down in the tray is out of vision's work area (it is never "found" again)
    tray_near_edge = world.REJECT_TRAY_CENTRE_M[1] - world.REJECT_TRAY_SIZE_M[1] / 2
    assert tray_near_edge >= world.WORK_AREA_Y_RANGE_M[1]


def test_a_look_again_spot_may_be_where_a_block_stood_that_this_round_has_moved_away():
    first_spot = places.LOOK_SPOTS_XY_M[0]
    near = Block("X1-Y2-Z2", first_spot)                       # sure: goes to its slot first
    odd = Block("X1-Y2-Z2-CHAMFER", FAR, seen_as="X1-Y1-Z2", possible=("X1-Y2-Z2-CHAMFER",), sure_after_looks=1)
    model = LookTable([near, odd])
    result, _ = run(model)
    assert [r.destination for r in result.placed][:2] == ["slot", "look_again"]
    assert tuple(result.looks_again[0].slot_position_m[:2]) == first_spot


def test_a_square_that_may_be_a_longer_block_is_picked_as_the_longest_of_its_width():
    # a far X1-Y4-Z2 whose near end vision saw as an X1-Y1-Z2: the pick to the look-again spot
    # asks the planner for the X1-Y4-Z2 grasp (a half-turn symmetry: across its width), the
    # records keep the class vision gave it
    long_one = Block("X1-Y4-Z2", FAR, seen_as="X1-Y1-Z2",
                     possible=("X1-Y2-Z2-CHAMFER", "X1-Y3-Z2", "X1-Y4-Z2"), sure_after_looks=1)
    model = LookTable([long_one])
    result, _ = run(model)
    assert result.finished and long_one.where == "slot"
    assert [c.split(" at ")[0] for c in model.calls if c.startswith("place")] == ["place X1-Y4-Z2"]
    assert result.looks_again[0].block.class_name == "X1-Y1-Z2"


def test_grasped_as_keeps_a_block_with_no_longer_class_of_its_width_and_height():
    from ur5_block_sorter.client.cascade import grasped_as

    wider = DetectedBlock("X1-Y1-Z2", (0.5, 0.5, 0.889), 0.0, ("X1-Y1-Z2", "X2-Y2-Z2"))
    assert grasped_as(wider) is wider
    lower = DetectedBlock("X1-Y2-Z2", (0.5, 0.5, 0.889), 0.0, ("X1-Y2-Z2", "X1-Y4-Z1"))
    assert grasped_as(lower) is lower


def test_a_square_that_may_be_a_longer_sloped_block_is_picked_as_that_block():
    from ur5_block_sorter.client.cascade import grasped_as

    chamfer_or_cube = DetectedBlock("X1-Y1-Z2", (0.5, 0.5, 0.889), 0.1, ("X1-Y1-Z2", "X1-Y2-Z2-CHAMFER"))
    picked = grasped_as(chamfer_or_cube)
    assert picked.class_name == "X1-Y2-Z2-CHAMFER"
    assert (picked.position_m, picked.yaw_rad, picked.possible_classes) == (
        chamfer_or_cube.position_m, chamfer_or_cube.yaw_rad, chamfer_or_cube.possible_classes)
