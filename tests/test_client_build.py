"""client.build: the builder's choices and refusals, against a small model of the table (pure: no
ROS, no simulation). The model moves a material into the site when a path for it is executed, as
the arm would, and vision then sees it there."""
from __future__ import annotations

import math

import pytest

from ur5_block_sorter import block_classes
from ur5_block_sorter.client.build import Builder, BuildConfig, hidden_by_structure, in_site, materials_for, place_of
from ur5_block_sorter.client.cascade import (DetectedBlock, Execution, ExecutionFailed, PlanFailed, VisionAnswer,
                                             VisionFailed)
from ur5_block_sorter.client.places import Obstacle
from ur5_block_sorter.design import (MAX_PAD_TILT_ON_BLOCKS_RAD, RELEASE_ABOVE_BLOCKS_M, bill_of_materials, build_order,
                                     design_path, load_design)
from ur5_block_sorter.design import site_rectangle_m
from ur5_block_sorter.design.site import structure_top_z_m

CASTLE = load_design(design_path("castle"))


def block_at(name, x, y, possible=()):
    return DetectedBlock(name, (x, y, block_classes.block_class(name).rest_centre_z_m), 0.0, tuple(possible))


class Table:
    """Materials on the table (class, x, y); executing a path moves its material to the place."""

    def __init__(self, materials, unplannable_from=(), failing_paths=0, vision_failures=0):
        self.blocks = [block_at(*m) for m in materials]
        self.unplannable_from = set(unplannable_from)
        self.failing_paths = failing_paths
        self.vision_failures = vision_failures
        self.looks = 0
        self.executed = []

    def vision(self):
        if self.vision_failures:
            self.vision_failures -= 1
            raise VisionFailed("no frame")
        self.looks += 1
        return VisionAnswer(tuple(self.blocks), finished=not self.blocks)

    def plan_place(self, block, place):
        if (round(block.position_m[0], 3), round(block.position_m[1], 3)) in self.unplannable_from:
            raise PlanFailed("unreachable: the forearm would come within 42 mm of the back wall")
        return (block, place)

    def clear_view(self):
        pass

    def execute(self, path):
        block, place = path
        if self.failing_paths:
            self.failing_paths -= 1
            raise ExecutionFailed("the grasp closed on nothing")
        self.executed.append((block, place))
        # the block standing where the path picks (a block picked as another class keeps its own)
        i = next(i for i, b in enumerate(self.blocks) if b.position_m[:2] == block.position_m[:2])
        self.blocks[i] = DetectedBlock(self.blocks[i].class_name, place.position_m, place.yaw_rad)
        return Execution(motion_s=4.0, held_at_release=True)


def castle_materials(x0=0.65, y0=0.30):
    names = [c for c, n in sorted(bill_of_materials(CASTLE).items()) for _ in range(n)]
    return [(name, x0 + 0.09 * (i % 4), y0 + 0.14 * (i // 4)) for i, name in enumerate(names)]


def build(table, design=CASTLE, **config):
    lines = []
    result = Builder(design, table.vision, table.plan_place, table, BuildConfig(vision_retry_wait_s=0, **config),
                     log=lines.append).run()
    return result, lines


def test_the_castle_is_built_in_build_order_from_one_look():
    table = Table(castle_materials())
    result, _ = build(table)
    assert result.finished and result.reason == "all 12 blocks set"
    assert [s.block_id for s in result.steps] == [b.id for b in build_order(CASTLE)]
    assert table.looks == 1
    # each material used once, each place the design's, with the order's tool yaw, let go low
    assert len({(b.position_m[0], b.position_m[1]) for b, _ in table.executed}) == 12
    for (block, place), planned in zip(table.executed, build_order(CASTLE)):
        assert block.class_name == planned.class_name
        assert place.position_m == pytest.approx(planned.centre_m)
        assert place.tool_yaw_rad == planned.grasp_yaw_rad
        assert place.on_blocks == (planned.level > 0)
        assert place.release_above_m == RELEASE_ABOVE_BLOCKS_M
        assert place.max_pad_tilt_rad == MAX_PAD_TILT_ON_BLOCKS_RAD


def test_blocks_standing_in_the_site_are_the_structure_not_materials():
    site = site_rectangle_m(CASTLE, 0.03)
    inside = block_at("X1-Y2-Z2", (site[0] + site[2]) / 2, (site[1] + site[3]) / 2)
    outside = block_at("X1-Y2-Z2", 0.7, 0.4)
    answer = VisionAnswer((inside, outside), finished=False)
    block = next(b for b in build_order(CASTLE) if b.class_name == "X1-Y2-Z2")
    assert in_site(inside.position_m, site) and not in_site(outside.position_m, site)
    assert materials_for(block, answer, site, used=[]) == [outside]


def test_a_block_vision_is_not_sure_of_is_no_material():
    answer = VisionAnswer((block_at("X1-Y1-Z2", 0.7, 0.4, ("X1-Y1-Z2", "X1-Y2-Z2-CHAMFER")),), finished=False)
    block = next(b for b in build_order(CASTLE) if b.class_name == "X1-Y1-Z2")
    assert materials_for(block, answer, site_rectangle_m(CASTLE), used=[]) == []


def test_the_nearest_material_goes_first():
    block = build_order(CASTLE)[0]
    near = block_at(block.class_name, block.centre_m[0] + 0.25, block.centre_m[1])
    far = block_at(block.class_name, block.centre_m[0] + 0.5, block.centre_m[1])
    got = materials_for(block, VisionAnswer((far, near), finished=False), site_rectangle_m(CASTLE), used=[])
    assert got == [near, far]


def test_a_material_the_planner_refuses_gives_way_to_the_next():
    materials = castle_materials()
    first = build_order(CASTLE)[0]
    refused = min((m for m in materials if m[0] == first.class_name),
                  key=lambda m: math.hypot(m[1] - first.centre_m[0], m[2] - first.centre_m[1]))
    table = Table(materials, unplannable_from={(round(refused[1], 3), round(refused[2], 3))})
    result, _ = build(table)
    assert result.steps[0].placed
    assert result.steps[0].material.position_m[:2] != pytest.approx(refused[1:])


def test_a_failed_path_is_tried_again_after_a_fresh_look():
    table = Table(castle_materials(), failing_paths=1)
    result, lines = build(table)
    assert result.finished
    assert result.steps[0].attempts == 2
    assert table.looks == 2
    assert any("FAILED (the grasp closed on nothing); looking again" in line for line in lines)


def test_a_missing_material_stops_the_build_naming_the_block_and_those_left():
    materials = [m for m in castle_materials() if m[0] != "X1-Y2-Z2-TWINFILLET"]
    result, _ = build(Table(materials))
    assert not result.finished
    gate = next(s for s in result.steps if s.class_name == "X1-Y2-Z2-TWINFILLET")
    assert result.steps[-1] is gate and not gate.placed
    assert "no X1-Y2-Z2-TWINFILLET that vision is sure of on the table outside the site" in gate.message
    assert result.reason.startswith("gate-top (X1-Y2-Z2-TWINFILLET) not placed")
    assert "not built after it:" in result.reason


def test_every_refusal_is_said_when_no_material_can_be_planned():
    materials = castle_materials()
    first = build_order(CASTLE)[0]
    all_of_class = {(round(m[1], 3), round(m[2], 3)) for m in materials if m[0] == first.class_name}
    result, _ = build(Table(materials, unplannable_from=all_of_class))
    assert not result.finished and len(result.steps) == 1
    assert result.steps[0].message.count("back wall") == len(all_of_class)


def test_vision_that_keeps_failing_stops_the_build():
    result, _ = build(Table(castle_materials(), vision_failures=10), vision_attempts=3)
    assert not result.finished and result.steps[0].message == "vision failed"


def test_a_block_is_set_on_blocks_only_above_the_first_course():
    for block in build_order(CASTLE):
        assert place_of(block).on_blocks == (block.level > 0)



def test_a_material_vision_is_not_sure_of_is_looked_at_again_clear_of_the_site():
    materials = castle_materials()
    k = max(i for i, m in enumerate(materials) if m[0] == "X1-Y1-Z2")
    name, x, y = materials[k]
    table = Table(materials)
    table.blocks[k] = block_at(name, x, y, (name, "X1-Y2-Z2-CHAMFER"))   # read sure once moved
    lines = []
    result = Builder(CASTLE, table.vision, table.plan_place, table, BuildConfig(vision_retry_wait_s=0),
                     log=lines.append).run()
    assert result.finished
    design_places = [tuple(b.centre_m) for b in build_order(CASTLE)]
    looks = [place for _, place in table.executed if place.position_m not in design_places]
    assert len(looks) == 1 and not in_site(looks[0].position_m, site_rectangle_m(CASTLE, 0.03))
    assert any("(not sure: X1-Y1-Z2 | X1-Y2-Z2-CHAMFER)" in line and "to look again at" in line for line in lines)


def test_a_robot_that_stops_ends_the_build_saying_so():
    from ur5_block_sorter.client.cascade import RobotStopped
    table = Table(castle_materials())

    def stopped(path):
        raise RobotStopped("no joint states for 10 s")

    table.execute = stopped
    result, _ = build(table)
    assert not result.finished and len(result.steps) == 1
    assert "the robot stopped: no joint states for 10 s" in result.reason


class HidingTable(Table):
    """A table whose camera, from its second look on, does not see the blocks at `hidden_xy`
    (a structure in the way) and whose blocks at `taken_xy` are gone after the first look
    (taken away by hand)."""

    def __init__(self, materials, hidden_xy=(), taken_xy=(), **kw):
        super().__init__(materials, **kw)
        self.hidden_xy, self.taken_xy = set(hidden_xy), set(taken_xy)

    def vision(self):
        answer = super().vision()
        if self.looks == 1:
            self.blocks = [b for b in self.blocks if tuple(b.position_m[:2]) not in self.taken_xy]
            return answer
        return VisionAnswer(tuple(b for b in answer.blocks if tuple(b.position_m[:2]) not in self.hidden_xy),
                            answer.finished)


def test_the_structure_hides_blocks_behind_it_from_the_camera():
    site = site_rectangle_m(CASTLE, 0.03)
    top = structure_top_z_m(CASTLE)
    assert hidden_by_structure((0.403, 0.491), site, top)       # just past it, seen from the camera
    assert not hidden_by_structure((0.65, 0.30), site, top)
    assert not hidden_by_structure((0.10, 0.55), site, top)     # between the camera and the site


def test_a_material_the_structure_hides_is_still_used_where_it_was_seen():
    shadow = (0.403, 0.491)
    table = HidingTable(castle_materials() + [("X1-Y1-Z2", *shadow)], hidden_xy=[shadow], failing_paths=1)
    result, lines = build(table)
    assert result.finished and result.vision_rounds >= 2
    assert any(block.position_m[:2] == shadow for block, _ in table.executed)
    assert any("hidden by the structure, as seen before" in line for line in lines)


def test_a_block_gone_from_where_the_camera_sees_is_not_remembered():
    taken = (0.45, 0.30)          # the nearest X1-Y1 to wall-2-left, outside the structure's shadow
    table = HidingTable(castle_materials() + [("X1-Y1-Z2", *taken)], taken_xy=[taken], failing_paths=1)
    result, _ = build(table)
    assert result.finished
    assert not any(block.position_m[:2] == taken for block, _ in table.executed)


class HoldingBackTable(Table):
    """A table whose vision holds a far block back (it says so in its objects), as it held the
    castle's one TWINFILLET, read at confidence 0.36; and an object in the site, the structure."""

    def __init__(self, materials, held_xy, note):
        super().__init__(materials)
        self.held_xy, self.note = held_xy, note

    def vision(self):
        answer = super().vision()
        site = site_rectangle_m(CASTLE, 0.03)
        inside = ((site[0] + site[2]) / 2, (site[1] + site[3]) / 2)
        seen = tuple(Obstacle(b.position_m[:2], 0.03) for b in answer.blocks)
        return VisionAnswer(answer.blocks, answer.finished,
                            seen + (Obstacle(self.held_xy, 0.04, self.note), Obstacle(inside, 0.05, "in the site")))


def test_a_missing_material_stop_says_what_vision_saw_and_did_not_return():
    materials = [m for m in castle_materials() if m[0] != "X1-Y2-Z2-TWINFILLET"]
    note = "the detector reads X1-Y2-Z2-TWINFILLET at confidence 0.36 (returned above 0.65)"
    result, _ = build(HoldingBackTable(materials, (0.685, 0.748), note))
    gate = next(s for s in result.steps if s.class_name == "X1-Y2-Z2-TWINFILLET")
    assert not gate.placed
    assert "vision did not return 1 object(s) there: an object at (0.685, 0.748) vision did not return: " + note \
        in gate.message
    assert "in the site" not in gate.message
