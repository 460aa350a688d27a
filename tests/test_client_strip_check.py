"""The client checks its own work on the strip (client.strip_check, Cascade with strip()):
driven by a small model of a table and a strip in the test, where a placement can knock its
neighbour off its slot, push it to the table, or off the table."""
from __future__ import annotations

import dataclasses
import threading

from ur5_block_sorter import block_classes
from ur5_block_sorter.client import Cascade, CascadeConfig, DetectedBlock, Execution, VisionAnswer
from ur5_block_sorter.client.cascade import summary_lines
from ur5_block_sorter.client.strip_check import StripBlockView, StripView, judge

NAMES = list(block_classes.CLASS_NAMES)


def on_strip(name: str, offset_m: float = 0.0, offset_deg: float = 0.0, slot: int | None = None,
             possible=()) -> StripBlockView:
    k = NAMES.index(name) if slot is None else slot
    x, y, z = block_classes.block_class(NAMES[k]).slot_position_m()
    block = DetectedBlock(name, (x + offset_m, y, z), 1.5708, tuple(possible))
    return StripBlockView(block, k, offset_m, offset_deg)


class StripWorld:
    """Blocks on the table and on the strip. Placing `knocker` moves the block in the slot
    beside it: `knock` = "off" (30 mm along the strip), "table" (to the table) or "lost"."""

    def __init__(self, names, knocker=None, knock="off", knocks=1, hidden=()):
        self.table = list(names)
        self.strip: dict[str, StripBlockView] = {}   # class -> where it stands
        self.lost: list[str] = []
        self.knocker, self.knock, self.knocks_left = knocker, knock, knocks
        self.hidden = set(hidden)
        self.calls: list[str] = []

    def vision(self) -> VisionAnswer:
        self.calls.append("vision")
        blocks = tuple(DetectedBlock(n, (0.3 + 0.05 * i, 0.5, 0.889), 0.1) for i, n in enumerate(self.table))
        return VisionAnswer(blocks, finished=not self.table)

    def strip_view(self) -> StripView:
        self.calls.append("strip")
        slots = [None] * len(NAMES)
        off = []
        for view in self.strip.values():
            if view.offset_m < 0.03 and slots[view.nearest_slot] is None:
                slots[view.nearest_slot] = view
            else:
                off.append(view)
        return StripView(tuple(slots), tuple(off))

    def plan(self, block):
        self.calls.append(f"plan {block.class_name}")
        return block

    def clear_view(self):
        self.calls.append("clear")

    def clear_strip_view(self):
        self.calls.append("clear strip")
        self.hidden = set()

    def hidden_slots(self):
        return set(self.hidden)

    def execute(self, block):
        name = block.class_name
        self.calls.append(f"execute {name}")
        if name in self.table:
            self.table.remove(name)
        self.strip[name] = on_strip(name)
        if name == self.knocker and self.knocks_left:
            self.knocks_left -= 1
            victim = NAMES[NAMES.index(name) + 1]
            if victim in self.strip:
                del self.strip[victim]
                if self.knock == "off":
                    self.strip[victim] = on_strip(victim, offset_m=0.03, offset_deg=12.0)
                elif self.knock == "table":
                    self.table.append(victim)
                else:
                    self.lost.append(victim)
        return Execution(5.0, held_at_release=True)


def run(model, look_again=False, **config):
    """The episode over `model`; with look_again, blocks vision is not sure of go to a look-again
    spot (the plan of such a move is the block itself, as the model's plan is)."""
    lines: list[str] = []
    plan_place = (lambda block, place: block) if look_again else None
    cascade = Cascade(model.vision, model.plan, model, CascadeConfig(vision_retry_wait_s=0, **config),
                      log=lines.append, sleep=lambda s: None, strip=model.strip_view, plan_place=plan_place)
    return cascade.run(), lines


def test_judge_confirms_sets_again_and_misses():
    filled = {NAMES[0], NAMES[1], NAMES[2]}
    view = StripView((on_strip(NAMES[0], 0.004, 2.0), None, on_strip(NAMES[2], 0.012)) + (None,) * 8)
    v = judge(view, filled)
    assert v.confirmed == [NAMES[0]]
    assert [b.class_name for b in v.to_set_again] == [NAMES[2]]     # 12 mm off: over 1 cm
    assert v.gone == [NAMES[1]]
    turned = StripView((on_strip(NAMES[0], 0.0, 6.0),) + (None,) * 10)
    assert [b.class_name for b in judge(turned, {NAMES[0]}).to_set_again] == [NAMES[0]]   # 6 deg off


def test_a_block_whose_points_fit_its_slot_is_confirmed_though_its_fit_reads_further_off():
    fits = StripBlockView(on_strip(NAMES[6], 0.016).block, 6, 0.016, 0.0, fits_slot=True)
    assert judge(StripView((None,) * 6 + (fits,) + (None,) * 4), {NAMES[6]}).confirmed == [NAMES[6]]
    turned = StripBlockView(fits.block, 6, 0.004, 8.0, fits_slot=True)      # but not turned 8 deg
    assert judge(StripView((None,) * 6 + (turned,) + (None,) * 4), {NAMES[6]}).confirmed == []


def test_judge_leaves_hidden_slots_alone():
    view = StripView((None, on_strip(NAMES[1], 0.004)) + (None,) * 9)
    v = judge(view, {NAMES[0], NAMES[1]}, hidden_slots={0})
    assert v.not_seen == [NAMES[0]] and v.confirmed == [NAMES[1]] and v.to_set_again == []


def test_an_unsure_reading_is_the_placed_class_it_may_be():
    # the client placed class 2; vision, not sure between 3 and 2, sees a block 18 mm off slot 2
    block = DetectedBlock(NAMES[3], (0.25, 0.075, 1.05), 1.5708, (NAMES[3], NAMES[2]))
    view = StripView((None, None, StripBlockView(block, 2, 0.018, 1.0)) + (None,) * 8)
    v = judge(view, {NAMES[2]})
    assert [b.class_name for b in v.to_set_again] == [NAMES[2]] and v.to_set_again[0].sure
    assert v.gone == []


def test_a_block_right_in_its_slot_is_not_set_again_for_a_neighbour_misread_as_its_class():
    # Seen once on a loaded machine: the block in slot 6 read (sure) as the class of slot 8,
    # whose own block, right in its slot, vision was not sure of (8 or 7). The misread block
    # is the one out of place: slot 6's class is unread there and its block taken off.
    own = StripBlockView(DetectedBlock(NAMES[8], block_classes.block_class(NAMES[8]).slot_position_m(), 1.5708,
                                       (NAMES[8], NAMES[7])), 8, 0.001, 0.2)
    misread = StripBlockView(DetectedBlock(NAMES[8], block_classes.block_class(NAMES[6]).slot_position_m(), 1.5708),
                             6, 0.001, 0.5)
    slots = [None] * 11
    slots[6], slots[7], slots[8] = misread, on_strip(NAMES[7]), own
    v = judge(StripView(tuple(slots)), {NAMES[6], NAMES[7], NAMES[8]})
    assert v.to_set_again == []
    assert v.confirmed == [NAMES[7], NAMES[8]]
    assert v.unread == [NAMES[6]] and [name for name, _ in v.misplaced] == [NAMES[6]]


def test_a_slot_holding_a_block_vision_cannot_read_as_its_class_is_unread_not_gone():
    unknown = StripBlockView(DetectedBlock("", (0.045, 0.075, 1.05), 0.0), 0, 0.004, 0.0)
    v = judge(StripView((unknown,) + (None,) * 10), {NAMES[0]})
    assert v.unread == [NAMES[0]] and v.gone == [] and v.confirmed == []


def test_a_reading_of_a_class_not_placed_is_noted_not_acted_on():
    stray = on_strip(NAMES[4], slot=3, offset_m=0.005)        # a block read as class 4 on slot 3
    view = StripView((None, None, None, stray) + (None,) * 7)
    v = judge(view, {NAMES[3]})
    assert v.to_set_again == [] and v.unread == [NAMES[3]] and "a class not placed" in v.unreadable[0]


def test_every_slot_confirmed_before_the_episode_ends():
    world = StripWorld(NAMES[:3])
    result, lines = run(world)
    assert result.finished
    assert result.confirmed == NAMES[:3] and not result.unconfirmed and not result.lost
    assert all(r.confirmed for r in result.placed)
    assert "strip" in world.calls


def test_a_knocked_neighbour_is_picked_from_the_strip_and_set_again():
    # placing class 1 knocks class 2's block (placed before it) 30 mm along the strip
    world = StripWorld([NAMES[2], NAMES[1]], knocker=NAMES[1], knock="off")
    result, lines = run(world)
    assert result.finished and result.confirmed == [NAMES[1], NAMES[2]]
    again = [r for r in result.records if r.set_again]
    assert [r.block.class_name for r in again] == [NAMES[2]] and again[0].placed
    assert abs(again[0].block.position_m[0] - (block_classes.block_class(NAMES[2]).slot_position_m()[0] + 0.03)) < 1e-9
    assert any("to set again" in line for line in lines)


def test_a_neighbour_knocked_to_the_table_is_placed_again_from_there():
    world = StripWorld([NAMES[2], NAMES[1]], knocker=NAMES[1], knock="table")
    result, _ = run(world)
    assert result.finished and sorted(result.confirmed) == sorted([NAMES[1], NAMES[2]])
    assert [r.block.class_name for r in result.placed] == [NAMES[2], NAMES[1], NAMES[2]]


def test_a_neighbour_knocked_off_the_table_is_reported_lost_by_name():
    world = StripWorld([NAMES[2], NAMES[1]], knocker=NAMES[1], knock="lost")
    result, _ = run(world)
    assert result.finished and result.lost == [NAMES[2]]
    assert result.confirmed == [NAMES[1]]
    assert "lost" in result.unconfirmed[NAMES[2]]
    assert any("lost" in line for line in summary_lines(result))


def test_a_block_that_keeps_leaving_its_slot_is_set_again_a_bounded_number_of_times():
    world = StripWorld([NAMES[2], NAMES[1]], knocker=NAMES[1], knock="off", knocks=1)
    # every setting again of class 2 leaves it 20 mm off
    real_execute = world.execute

    def sloppy(block):
        done = real_execute(block)
        if block.class_name == NAMES[2] and len([c for c in world.calls if c == f"execute {NAMES[2]}"]) > 1:
            world.strip[NAMES[2]] = on_strip(NAMES[2], offset_m=0.02)
        return done
    world.execute = sloppy
    result, _ = run(world, max_sets_again=2)
    assert result.finished
    assert sum(r.set_again for r in result.records) == 2
    assert NAMES[2] in result.unconfirmed and "set again 2 times" in result.unconfirmed[NAMES[2]]


def test_a_block_whose_setting_again_fails_is_judged_again_not_forgotten():
    # class 2 read 30 mm off its slot once (it stands right in it); the grasp to set it again
    # closes on nothing. The next look confirms it in its slot; it is neither skipped nor lost.
    from ur5_block_sorter.client import ExecutionFailed
    world = StripWorld([NAMES[2], NAMES[1]], knocker=NAMES[1], knock="off")
    real_execute = world.execute
    failed = []

    def empty_grasp(block):
        if block.class_name == NAMES[2] and NAMES[2] in world.strip and world.strip[NAMES[2]].offset_m > 0 and not failed:
            failed.append(block)
            world.strip[NAMES[2]] = on_strip(NAMES[2])      # it stood in its slot after all
            raise ExecutionFailed("the fingers closed to 12.5 / 12.5 mm, where they were sent: no block between the pads")
        return real_execute(block)
    world.execute = empty_grasp
    result, lines = run(world)
    assert failed and result.finished
    assert sorted(result.confirmed) == sorted([NAMES[1], NAMES[2]]) and not result.unconfirmed
    assert not result.lost


def test_a_block_whose_setting_again_keeps_failing_is_reported_unconfirmed_with_why():
    from ur5_block_sorter.client import ExecutionFailed
    world = StripWorld([NAMES[2], NAMES[1]], knocker=NAMES[1], knock="off")
    real_execute = world.execute

    def never(block):
        if block.class_name == NAMES[2] and NAMES[2] in world.strip and world.strip[NAMES[2]].offset_m > 0:
            raise ExecutionFailed("the fingers stopped at 20.1 / 20.3 mm closing to 12.5 / 12.5 mm")
        return real_execute(block)
    world.execute = never
    result, _ = run(world, max_sets_again=2)
    assert result.finished and result.confirmed == [NAMES[1]]
    assert NAMES[2] in result.unconfirmed
    assert any(f"not confirmed: {NAMES[2]}" in line for line in summary_lines(result))


def test_the_final_look_moves_the_arm_out_of_the_way_where_it_hides_a_slot():
    world = StripWorld(NAMES[:2], hidden={0})
    result, _ = run(world)
    assert "clear strip" in world.calls and result.confirmed == NAMES[:2]


def test_without_a_strip_service_nothing_is_checked():
    world = StripWorld(NAMES[:2])
    lines: list[str] = []
    result = Cascade(world.vision, world.plan, world, CascadeConfig(vision_retry_wait_s=0), log=lines.append).run()
    assert result.finished and "strip" not in world.calls
    assert all(r.confirmed is None for r in result.records)


def test_records_say_which_placements_the_camera_confirmed():
    world = StripWorld([NAMES[2], NAMES[1]], knocker=NAMES[1], knock="off")
    result, _ = run(world)
    by_class = {}
    for r in result.records:
        if r.placed:
            by_class.setdefault(r.block.class_name, []).append(r)
    assert by_class[NAMES[2]][0].confirmed is None and by_class[NAMES[2]][-1].confirmed is True
    assert dataclasses.asdict(by_class[NAMES[1]][-1])["confirmed"] is True


class MisreadWorld(StripWorld):
    """Vision on the table reads the X1-Y3-Z2 as an X1-Y2-Z2 until it has been looked at again
    (the client sets it in the X1-Y2-Z2 slot); on the strip vision reads it right, not sure of
    X1-Y3-Z2 or X1-Y4-Z2."""

    def __init__(self, others=()):
        super().__init__(list(others) + ["X1-Y3-Z2"])
        self.looked_again = False

    def vision(self):
        answer = super().vision()
        if self.looked_again:
            return answer
        return VisionAnswer(tuple(dataclasses.replace(b, class_name="X1-Y2-Z2") if b.class_name == "X1-Y3-Z2" else b
                                  for b in answer.blocks), answer.finished)

    def execute(self, block):
        self.calls.append(f"execute {block.class_name}")
        if block.class_name == "X1-Y2-Z2" and "X1-Y3-Z2" in self.table:    # set in the wrong slot
            self.table.remove("X1-Y3-Z2")
            k = NAMES.index("X1-Y2-Z2")
            seen = DetectedBlock("X1-Y3-Z2", block_classes.block_class("X1-Y2-Z2").slot_position_m(), 1.5708,
                                 ("X1-Y3-Z2", "X1-Y4-Z2"))
            self.strip["X1-Y3-Z2"] = StripBlockView(seen, k, 0.002, 0.0)
        elif not block.sure:                                                # to a look-again spot
            del self.strip["X1-Y3-Z2"]
            self.table.append("X1-Y3-Z2")
            self.looked_again = True
        else:
            return super().execute(block)
        return Execution(5.0, held_at_release=True)


def test_a_block_set_in_another_class_slot_is_taken_off_and_looked_at_again():
    world = MisreadWorld()
    result, lines = run(world, look_again=True)
    assert result.finished, lines
    assert result.confirmed == ["X1-Y3-Z2"], lines
    assert [r.destination for r in result.placed] == ["slot", "look_again", "slot"]
    assert "X1-Y2-Z2" not in result.confirmed


class StripMisreadWorld(StripWorld):
    """Vision reads the table right; on the strip it reads the X1-Y3-Z2-FILLET standing right in
    its slot as an X1-Y4-Z2, sure of it, until the block has been looked at again on the table."""

    def __init__(self):
        super().__init__(["X1-Y3-Z2-FILLET"])
        self.looked_again = False

    def strip_view(self):
        view = super().strip_view()
        k = NAMES.index("X1-Y3-Z2-FILLET")
        if self.looked_again or view.slots[k] is None:
            return view
        slots = list(view.slots)
        slots[k] = dataclasses.replace(slots[k], block=dataclasses.replace(slots[k].block, class_name="X1-Y4-Z2"),
                                       offset_m=0.019)
        return StripView(tuple(slots), view.off_slot)

    def execute(self, block):
        if not block.sure:                                # to a look-again spot on the table
            self.calls.append(f"look again {block.class_name}")
            self.strip.pop("X1-Y3-Z2-FILLET", None)
            self.table.append("X1-Y3-Z2-FILLET")
            self.looked_again = True
            return Execution(5.0, held_at_release=True)
        return super().execute(block)


def test_a_right_block_the_strip_misreads_as_another_class_goes_to_look_again_not_to_that_slot():
    world = StripMisreadWorld()
    result, lines = run(world, look_again=True)
    assert result.finished, lines
    assert "execute X1-Y4-Z2" not in world.calls            # never carried to the class read on the strip
    assert "look again X1-Y4-Z2" in world.calls
    assert result.confirmed == ["X1-Y3-Z2-FILLET"], lines
    assert [r.destination for r in result.placed] == ["slot", "look_again", "slot"]


class MisreadAheadWorld(MisreadWorld):
    """MisreadWorld whose robot asks vision as each path leaves the camera's view."""

    def execute(self, block, on_view_clear=None):
        done = super().execute(block)
        if on_view_clear is not None:
            on_view_clear()
        return done


def test_a_view_of_the_table_asked_ahead_is_dropped_once_a_block_is_taken_off_the_strip():
    """Vision asked while the last path left the view says the table is empty; the block then
    taken off the wrong slot to a look-again spot must still be found there."""
    world = MisreadAheadWorld(others=["X1-Y2-Z1"])      # placed first, beside the X1-Y2-Z2 slot
    result, lines = run(world, look_again=True, vision_ahead=True)
    assert result.finished and sorted(result.confirmed) == ["X1-Y2-Z1", "X1-Y3-Z2"], lines
    assert not world.table


class LookingWhileMovingWorld(StripWorld):
    """StripWorld whose robot asks for the strip during each path (on_slots_clear), before
    that path's own placement, as the arm leaves the strip for the table."""

    def __init__(self, *args, hides_during_path=(), **kwargs):
        super().__init__(*args, **kwargs)
        self.hides_during_path = set(hides_during_path)
        self.read = threading.Event()

    def strip_view(self):
        view = super().strip_view()
        self.read.set()
        return view

    def execute(self, block, on_slots_clear=None):
        if on_slots_clear is not None:
            self.calls.append(f"leave the strip for {block.class_name}")
            self.read.clear()
            on_slots_clear[1](set(self.hides_during_path))
            assert self.read.wait(5.0), "the strip was not read during the path"
        return super().execute(block)


def test_the_look_after_a_placement_is_made_during_the_next_path():
    world = LookingWhileMovingWorld([NAMES[2], NAMES[1], NAMES[5]])
    result, _ = run(world)
    assert result.finished and result.confirmed == sorted([NAMES[1], NAMES[2], NAMES[5]], key=NAMES.index)
    calls = world.calls
    placed, leaves = calls.index(f"execute {NAMES[1]}"), calls.index(f"leave the strip for {NAMES[5]}")
    # no read between the placement beside an occupied slot and the next path's start: one in it
    assert "strip" not in calls[placed:leaves] and calls[leaves + 1] == "strip"


def test_a_neighbour_knocked_is_set_again_after_the_path_that_looked():
    world = LookingWhileMovingWorld([NAMES[2], NAMES[1], NAMES[5]], knocker=NAMES[1], knock="off")
    result, lines = run(world)
    assert result.finished and NAMES[2] in result.confirmed, lines
    again = [r for r in result.records if r.set_again]
    assert [r.block.class_name for r in again] == [NAMES[2]] and again[0].placed
    # set again once the path that saw it (NAMES[5]'s) was done
    assert world.calls.index(f"execute {NAMES[5]}") < len(world.calls) - 1 - world.calls[::-1].index(f"execute {NAMES[2]}")


def test_a_slot_hidden_during_the_path_is_judged_at_the_end():
    # the arm hides the slots of classes 1 and 2 when the read is made: neither is judged then
    world = LookingWhileMovingWorld([NAMES[2], NAMES[1], NAMES[5]], knocker=NAMES[1], knock="off",
                                    hides_during_path={1, 2})
    result, lines = run(world)
    assert result.finished and sorted(result.confirmed, key=NAMES.index) == [NAMES[1], NAMES[2], NAMES[5]], lines
    assert [r.block.class_name for r in result.records if r.set_again] == [NAMES[2]]
