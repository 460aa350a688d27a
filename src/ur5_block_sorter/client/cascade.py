"""The client's cascade (report, abstract and section 3), as plain Python.

A round: move the arm out of the camera's view, ask vision for the well-detected blocks; if the
table is empty, the episode is done; otherwise plan and execute each block, one at a time, then
ask vision again. A failed vision call is retried; a block whose plan or execution fails is
skipped for that round and reported; `max_rounds_without_progress` rounds in a row that place
no block end the episode, naming the blocks left. Vision, planning and the robot are passed in
as callables so that the same loop runs over ROS (scripts/client_node) or in a unit test.

Each class has one slot. Once a block has been released there with the fingers still holding
it (the robot tells: Execution.held_at_release), the slot counts as filled: a later block that
vision gives the same class is not put on top of it (which would knock the first one off) but
left on the table and reported. Such a block is misclassified (a far block whose sloping end
faces away looks like the shorter class) or a second block of the class. A block that fell
out of the gripper on the way (nothing held at the release) leaves its slot free: found on the
table again, it is placed again.

Planning ahead: given `plan_after(block, path)` (a plan for `block` that starts where `path`
ends), the next block of a round is planned in a background thread while the arm follows the
current path, so that its path is ready when the arm stops. The plan made ahead is used only
when the current path was followed to its end; otherwise the block is planned again from where
the arm stands.

Not sure of a class: a block that vision returns with more than one possible class
(DetectedBlock.possible_classes) never goes to a class slot. Given `plan_place(block, place)` (a
plan that sets the block down at a Place instead of its slot), it is set down at a look-again
spot near the camera (client.places), turned so that no part of it can hide, and the next round
asks vision about it there; a block still not sure after `max_looks` looks goes to a spot of the
reject tray and is reported by name. Without plan_place it is left on the table and reported.
Look-again spots keep clear of everything vision saw (VisionAnswer.objects) and of each other;
a reject spot takes one block.

Checking its own work (given `strip()`, vision of the strip: client.strip_check): after a
placement beside an occupied slot the client looks at the strip from where the arm stands
(slots the arm hides are not judged) and, before the episode ends, at every slot it filled (out
of the way of the camera first where the arm hides one). A block off its slot (over 1 cm or
5 deg) is picked from the strip and set again, at most `max_sets_again` times a class; a filled
class missing from the strip leaves its slot free, so that the block is placed again when a
round finds it on the table, and is reported lost when the table is empty too. A block that
vision returns of a filled class is checked on the strip the same way before it is left on the
table as a second one. The episode ends when the table is empty and every filled slot is
confirmed by the camera (or cannot be, which the result says per class).

With a robot whose execute takes `on_slots_clear`, the look after a placement is made while the
next path runs: once the arm leaves the slots to judge in the camera's view, vision is asked for
the strip beside the motion, and its verdict is acted on when that path is done (a look that
could not be made there is made from where the arm then stands). The arm does not stop to look.

Looking ahead (CascadeConfig.vision_ahead, with a robot whose execute takes `on_view_clear`):
the last block of a round calls vision as soon as its path has released the block and the arm
stays clear of the camera's view for the rest of the path; the next round then uses that answer
instead of stopping, clearing the view and asking. After a failed execution the answer is
dropped and the round asks as usual.
"""
from __future__ import annotations

import dataclasses
import inspect
import math
import time
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

from ur5_block_sorter import block_classes, world
from ur5_block_sorter.block_classes import block_class
from ur5_block_sorter.client import places, strip_check
from ur5_block_sorter.client.places import Obstacle, Place
from ur5_block_sorter.client.strip_check import StripVerdict, StripView


class VisionFailed(Exception):
    """The vision service could not answer (no frame, node down, ...)."""


class PlanFailed(Exception):
    """The movement service could not plan this block (unreachable, unknown class, ...)."""


class ExecutionFailed(Exception):
    """The robot did not follow the path (did not arrive in time, ...)."""


class RobotStopped(Exception):
    """The robot (or the simulation behind it) has stopped altogether: its clock stands still.
    Not a failed path: the episode ends at once, saying so."""


@dataclass(frozen=True)
class DetectedBlock:
    """A block as vision returns it: class name, centre (m, world frame), yaw (rad, about z),
    and the classes vision could not rule out (class_name first; empty or one: sure)."""

    class_name: str
    position_m: tuple[float, float, float]
    yaw_rad: float
    possible_classes: tuple[str, ...] = ()

    @property
    def sure(self) -> bool:
        return len(set(self.possible_classes) | {self.class_name}) == 1


def grasped_as(block: DetectedBlock) -> DetectedBlock:
    """The block as the planner is asked to pick it when it goes to a look-again spot or the
    reject tray: as the longest of its possible classes of its width, height and top
    (block_classes.longest_alike; vision gives a square that may be such a block the yaw
    along its length), so that the grasp closes across its width whichever it is."""
    name = block_classes.longest_alike(block.class_name, block.possible_classes or (block.class_name,))
    return block if name == block.class_name else dataclasses.replace(block, class_name=name)


@dataclass(frozen=True)
class VisionAnswer:
    """The blocks vision returns, whether the table is empty, and everything it saw on the
    table (returned or not), to keep clear of (empty: the returned blocks are all it knows)."""

    blocks: tuple[DetectedBlock, ...]
    finished: bool
    objects: tuple[Obstacle, ...] = ()


@dataclass(frozen=True)
class Execution:
    """What the robot reports of a path it followed: the time it took (s, the robot's clock)
    and whether the fingers still held something when they opened for the release (None: the
    robot cannot tell)."""

    motion_s: float
    held_at_release: bool | None = None


@dataclass
class BlockRecord:
    """One attempt at one block."""

    round_index: int
    block: DetectedBlock
    slot_position_m: tuple[float, float, float]
    placed: bool
    message: str = ""
    plan_wall_s: float = 0.0      # wall time of the movement service call (of the wait for
                                  # it, when it was planned ahead)
    planned_ahead: bool = False   # planned while the arm followed the previous path
    motion_s: float = 0.0         # time the robot took (the robot's clock: simulation time)
    held_at_release: bool | None = None
    destination: str = "slot"     # "slot", "look_again" (a spot near the camera) or "reject"
    set_again: bool = False       # a block picked from the strip, off its slot, to be set again
    confirmed: bool | None = None  # the camera saw the block right in its slot at the end (the
                                   # class's last placement only; None: not checked)


@dataclass
class EpisodeResult:
    finished: bool                # True when vision reported the table empty
    rounds: int                   # vision rounds made
    records: list[BlockRecord] = field(default_factory=list)
    blocks_left: list[str] = field(default_factory=list)
    reason: str = ""
    confirmed: list[str] = field(default_factory=list)    # classes the camera saw right in their slot
    unconfirmed: dict[str, str] = field(default_factory=dict)   # filled classes it could not confirm: why
    lost: list[str] = field(default_factory=list)         # placed, then on neither the strip nor the table
    strip_looks: int = 0                                  # strip reads made

    @property
    def placed(self) -> list[BlockRecord]:
        return [r for r in self.records if r.placed]

    @property
    def looks_again(self) -> list[BlockRecord]:
        """Blocks set down near the camera to be looked at again."""
        return [r for r in self.records if r.placed and r.destination == "look_again"]

    @property
    def rejected(self) -> list[BlockRecord]:
        """Blocks put in the reject tray: vision could not tell their class."""
        return [r for r in self.records if r.placed and r.destination == "reject"]


@dataclass
class _OwedLook:
    """A strip check owed after a placement beside an occupied slot, to be made during the next
    path: the classes to judge, whether a path was run to make it, the strip read asked there
    and the slots the arm hid meanwhile."""

    judged: set[str]
    tried: bool = False
    future: Future | None = None
    hidden: set[int] = field(default_factory=set)


class Robot(Protocol):
    def clear_view(self) -> None:
        """Move the arm where it leaves the camera's view of the table clear."""

    def execute(self, path: Any) -> Execution:
        """Follow `path` until the arm has arrived. Raises ExecutionFailed. A robot that can
        also takes `on_view_clear`, called (once, from the executing thread) when the path has
        released its block and the arm stays clear of the camera's view to its end, and
        `on_slots_clear` = (slot indices, callback(hidden slots)), called once the arm leaves
        those slots of the strip in the camera's view."""


@dataclass(frozen=True)
class CascadeConfig:
    max_rounds_without_progress: int = 3
    max_rounds: int = 60
    vision_attempts: int = 5          # calls per round before the round counts as failed
    vision_retry_wait_s: float = 1.0  # wall seconds between vision attempts
    vision_ahead: bool = False        # ask vision while the round's last path leaves the view
    max_looks: int = 2                # looks again at a block before it goes to the reject tray
    max_sets_again: int = 2           # a class's block picked off the strip and set again at most
    max_final_checks: int = 4         # end-of-episode strip checks (each after some setting again)
    look_spots: tuple[tuple[float, float], ...] = places.LOOK_SPOTS_XY_M
    reject_spots: tuple[tuple[float, float], ...] = world.REJECT_SPOTS_XY_M


class Cascade:
    """The round-after-round loop. `vision()` -> VisionAnswer (raises VisionFailed);
    `plan(block)` -> a path for `robot.execute` (raises PlanFailed); `log(line)` for progress."""

    def __init__(self, vision: Callable[[], VisionAnswer], plan: Callable[[DetectedBlock], Any],
                 robot: Robot, config: CascadeConfig = CascadeConfig(),
                 log: Callable[[str], None] = print,
                 sleep: Callable[[float], None] = time.sleep,
                 plan_after: Callable[[DetectedBlock, Any], Any] | None = None,
                 plan_place: Callable[[DetectedBlock, Place], Any] | None = None,
                 strip: Callable[[], StripView] | None = None) -> None:
        self._vision = vision
        self._strip = strip
        self._plan = plan
        self._plan_after = plan_after
        self._plan_place = plan_place
        self._robot = robot
        self._config = config
        self._log = log
        self._sleep = sleep
        self._filled: dict[str, int] = {}   # class name -> round whose placement filled its slot
        # look-again spots holding a block the client set down: spot -> (looks made, its radius)
        self._at_look: dict[tuple[float, float], tuple[int, float]] = {}
        self._rejects_used: list[tuple[float, float]] = []
        self._moved_this_round: list[DetectedBlock] = []   # blocks moved since the last vision answer
        self._confirmed: set[str] = set()       # filled classes the camera saw right since their last disturbance
        self._sets_again: dict[str, int] = {}   # class -> times its block was set again
        self._gone: set[str] = set()            # placed classes the strip no longer shows
        self._unconfirmed: dict[str, str] = {}  # class -> why the last look could not confirm it
        self._owed: _OwedLook | None = None     # the strip check the next path makes
        self._looks_during_paths = strip is not None and "on_slots_clear" in _parameters(robot.execute)

    def run(self) -> EpisodeResult:
        self._ahead = ThreadPoolExecutor(max_workers=1) if self._plan_after else None
        self._looker = (ThreadPoolExecutor(max_workers=1)
                        if self._config.vision_ahead or self._looks_during_paths else None)
        self._next_answer: Future | None = None   # vision asked while the last path ran
        try:
            return self._run()
        except RobotStopped as err:
            result = self._result
            result.reason = f"the robot stopped: {err}"
            self._log(f"[round {result.rounds}] {result.reason}")
            self._finish(result, finished=False)
            return result
        finally:
            for pool in (self._ahead, self._looker):
                if pool:
                    pool.shutdown(wait=True)

    def _run(self) -> EpisodeResult:
        result = EpisodeResult(finished=False, rounds=0)
        self._result = result
        idle_rounds = 0
        final_checks = 0
        last_seen: list[str] = []
        while result.rounds < self._config.max_rounds:
            result.rounds += 1
            answer = self._answer_asked_ahead(result.rounds)
            if answer is None:
                try:
                    self._robot.clear_view()
                except ExecutionFailed as err:   # vision may still see the table: go on
                    self._log(f"[round {result.rounds}] could not clear the camera's view: {err}")
                answer = self._ask_vision(result.rounds)
            if answer is not None and answer.finished:
                self._log(f"[round {result.rounds}] vision: the table is empty")
                self._owed = None     # the final check looks at every filled slot
                if self._strip is not None and self._filled and final_checks < self._config.max_final_checks:
                    final_checks += 1
                    if self._final_check(result.rounds):
                        continue      # blocks were set again (or left the strip): look again
                self._finish(result)
                return result
            placed_now = 0
            self._moved_this_round: list[DetectedBlock] = []
            if answer is not None:
                last_seen = [b.class_name for b in answer.blocks]
                self._log(f"[round {result.rounds}] vision: {len(answer.blocks)} block(s) "
                          f"well detected: {', '.join(last_seen) or 'none (held back)'}")
                self._check_filled_seen_on_table(result.rounds, answer)
                ahead: Future | None = None
                for k, block in enumerate(answer.blocks):
                    following = answer.blocks[k + 1] if k + 1 < len(answer.blocks) else None
                    record, ahead = self._move_one(result.rounds, block, ahead, following,
                                                   last=following is None, answer=answer, owed=True)
                    result.records.append(record)
                    placed_now += record.placed
                    if self._owed is not None and self._owed.tried and self._settle_owed_look(result.rounds):
                        ahead = None    # the arm set blocks again: the next is planned from where it stands
                    if record.placed and record.destination == "slot" and self._verify_after(result.rounds, record):
                        ahead = None
            idle_rounds = 0 if placed_now else idle_rounds + 1
            if idle_rounds >= self._config.max_rounds_without_progress:
                unreturned = held_back(answer) if answer is not None else []
                result.blocks_left = (last_seen + unreturned) or ["blocks on the table that vision did not return"]
                if answer is not None and not answer.blocks and unreturned:
                    # Nothing vision returns is left: what stays is said with vision's reasons.
                    result.reason = (f"left on the table, {idle_rounds} rounds in a row, what vision does not "
                                     f"return: {'; '.join(result.blocks_left)}")
                else:
                    result.reason = (f"{idle_rounds} rounds in a row without progress; blocks left: "
                                     f"{', '.join(result.blocks_left)}")
                self._log(f"[round {result.rounds}] giving up: {result.reason}")
                self._owed = None
                if self._strip is not None and self._filled:
                    self._check_and_set_again(result.rounds, set(self._filled), clear_first=True)
                self._finish(result, finished=False)
                return result
        result.blocks_left = last_seen
        result.reason = f"stopped after {result.rounds} rounds (max_rounds)"
        self._finish(result, finished=False)
        return result

    # ---- checking the strip (client.strip_check) ----------------------------------------

    def _finish(self, result: EpisodeResult, finished: bool = True) -> None:
        """Close the episode: what the camera confirmed, per class and on each class's last
        placement record; what is lost."""
        if finished:
            result.finished = True
            result.reason = result.reason or "the table is empty"
        if self._strip is None:
            return
        result.confirmed = [n for n in block_classes.CLASS_NAMES if n in self._confirmed and n in self._filled]
        result.lost = sorted(self._gone - set(self._filled), key=block_classes.CLASS_NAMES.index)
        result.unconfirmed = {n: self._unconfirmed.get(n, "not looked at since it was placed")
                              for n in self._filled if n not in self._confirmed}
        for name in result.lost:
            result.unconfirmed[name] = "placed, then on neither the strip nor the table: lost"
        last: dict[str, BlockRecord] = {}
        for r in result.records:
            if r.placed and r.destination == "slot":
                last[r.block.class_name] = r
        for name, r in last.items():
            r.confirmed = name in result.confirmed
        if result.lost and finished:
            result.reason += "; lost: " + ", ".join(result.lost)

    def _look_at_strip(self, round_index: int, judged: set[str], clear_first: bool = False) -> StripVerdict | None:
        """One strip read from where the arm stands (out of the camera's way first, with
        clear_first, where it hides a judged slot) and its verdict on `judged`; None when vision
        could not answer. Applies it: confirmed classes, classes gone from the strip."""
        hidden = self._hidden_slots()
        index = block_classes.CLASS_NAMES.index
        if not clear_first and judged and all(index(n) in hidden for n in judged):
            # The arm hides every slot to judge: a read would say nothing of them.
            for name in judged:
                self._unconfirmed[name] = "its slot was hidden by the arm at the last look"
            return StripVerdict(not_seen=sorted(judged, key=index))
        if clear_first and any(index(n) in hidden for n in judged):
            clear = getattr(self._robot, "clear_strip_view", None)
            if clear is not None:
                try:
                    clear()
                except ExecutionFailed as err:
                    self._log(f"[round {round_index}] could not clear the camera's view of the strip: {err}")
                hidden = self._hidden_slots()
        try:
            view = self._strip()
        except VisionFailed as err:
            self._log(f"[round {round_index}] strip: vision failed: {err}")
            return None
        return self._apply_strip_view(round_index, view, hidden, judged)

    def _apply_strip_view(self, round_index: int, view: StripView, hidden: set[int],
                          judged: set[str]) -> StripVerdict:
        """The verdict of one strip read on `judged`, applied: confirmed classes, classes gone
        from the strip."""
        self._result.strip_looks += 1
        verdict = strip_check.judge(view, set(self._filled), hidden, judged)
        self._log(f"[round {round_index}] strip: {verdict.describe()}")
        for name in verdict.confirmed:
            self._confirmed.add(name)
            self._unconfirmed.pop(name, None)
        for name in verdict.not_seen:
            self._unconfirmed[name] = "its slot was hidden by the arm at the last look"
        for name in verdict.unread:
            self._confirmed.discard(name)
            self._unconfirmed[name] = "its slot holds a block vision does not read as its class"
        for name in verdict.gone:
            # Fell to the table (the next round finds it there) or off it: the slot is free.
            self._filled.pop(name, None)
            self._confirmed.discard(name)
            self._gone.add(name)
        for b in verdict.to_set_again:
            self._confirmed.discard(b.class_name)
        return verdict

    def _hidden_slots(self) -> set[int]:
        hidden = getattr(self._robot, "hidden_slots", None)
        try:
            return set(hidden()) if hidden is not None else set()
        except ExecutionFailed:
            return set(range(len(block_classes.CLASS_NAMES)))

    def _verify_after(self, round_index: int, record: BlockRecord) -> bool:
        """After a placement in a slot beside an occupied one: look at the strip and set again
        what stands off its slot. True when the arm moved blocks (the next plan starts anew)."""
        name = record.block.class_name
        if self._strip is None or name not in self._filled:
            return False
        self._confirmed.discard(name)
        neighbours = [n for n in strip_check.neighbour_slots(name) if n in self._filled]
        if not neighbours:
            return False
        for n in neighbours:
            self._confirmed.discard(n)
        if self._looks_during_paths:
            self._owed = _OwedLook({name, *neighbours})    # made during the next path
            return False
        return self._check_and_set_again(round_index, {name, *neighbours}, clear_first=False)

    def _ask_strip_during_path(self, hidden: set[int]) -> None:
        """on_slots_clear's callback (the robot's thread): ask for the strip beside the motion."""
        owed = self._owed
        if owed is not None and owed.future is None and self._looker is not None:
            owed.hidden = set(hidden)
            owed.future = self._looker.submit(self._strip)

    def _settle_owed_look(self, round_index: int) -> bool:
        """Act on the strip read made during the path just run (or look now, from where the arm
        stands, when the path gave no chance); True when the arm moved blocks."""
        owed, self._owed = self._owed, None
        if owed.future is None:
            return self._check_and_set_again(round_index, owed.judged, clear_first=False)
        try:
            view = owed.future.result()
        except VisionFailed as err:
            self._log(f"[round {round_index}] strip (asked during the path): vision failed: {err}")
            return self._check_and_set_again(round_index, owed.judged, clear_first=False)
        verdict = self._apply_strip_view(round_index, view, owed.hidden, owed.judged & set(self._filled))
        return self._check_and_set_again(round_index, owed.judged, clear_first=False, first=verdict)

    def _check_and_set_again(self, round_index: int, judged: set[str], clear_first: bool,
                             first: StripVerdict | None = None) -> bool:
        """Look (or take `first`, a read already made), set again what stands off its slot,
        look at what was set again; True when the arm moved blocks."""
        moved = False
        for _ in range(self._config.max_sets_again + 1):
            verdict, first = (first, None) if first is not None else (
                self._look_at_strip(round_index, judged, clear_first=clear_first), None)
            if verdict is None:
                return moved
            todo = []
            for b in verdict.to_set_again:
                if self._sets_again.get(b.class_name, 0) < self._config.max_sets_again:
                    todo.append(b)
                else:
                    self._unconfirmed[b.class_name] = (f"still off its slot after being set again "
                                                       f"{self._config.max_sets_again} times")
            for slot_class, b in verdict.misplaced:
                if self._sets_again.get(slot_class, 0) >= self._config.max_sets_again:
                    continue
                self._sets_again[slot_class] = self._sets_again.get(slot_class, 0) + 1
                moved = True
                self._take_off_slot(round_index, slot_class, b)
            if not todo:
                return moved
            judged = set()
            for b in todo:
                moved = True
                self._sets_again[b.class_name] = self._sets_again.get(b.class_name, 0) + 1
                if self._set_again(round_index, b):
                    judged |= {b.class_name, *(n for n in strip_check.neighbour_slots(b.class_name) if n in self._filled)}
            judged &= set(self._filled)
            if not judged:
                return moved
        return moved

    def _move_off_strip(self, round_index: int, block: DetectedBlock, note: str) -> BlockRecord:
        """Move a block that stands on the strip to where _move_one sends it; the record (set
        again, with `note`) joins the episode's."""
        record, _ = self._move_one(round_index, block, None, None)
        record.set_again = True
        record.message = (record.message + "; " if record.message else "") + note
        self._result.records.append(record)
        return record

    def _set_again(self, round_index: int, block: DetectedBlock) -> bool:
        """Pick a block off its slot from the strip and set it in its class's slot; True when it
        was set (held at the release)."""
        filled_in = self._filled.pop(block.class_name, None)
        record = self._move_off_strip(round_index, block, "set again: it stood off its slot")
        if not record.placed:
            self._drop_answer_asked_ahead()
            if filled_in is not None:
                # Not carried off (the path let go where the grasp failed, or never started):
                # the block is still on the strip, where the next look judges it again (it may
                # stand in its slot after all: the reading that sent the arm was off), or it fell
                # to the table, where the next round finds it. Either way it is not forgotten.
                self._filled[block.class_name] = filled_in
                self._confirmed.discard(block.class_name)
                self._unconfirmed[block.class_name] = f"setting it again failed: {record.message}"
        return record.placed and record.held_at_release is not False

    def _take_off_slot(self, round_index: int, slot_class: str, block: DetectedBlock) -> bool:
        """A block that vision on the strip rules out of the class of the slot it stands on
        (misread on the table, or misread now): the slot is free again; the block goes to a
        look-again spot, where vision reads it from the table's view before it is placed. Never
        straight to the class the strip reading names, even a sure one: the strip is read from
        afar, over the slot's edge, and a sure misreading there (an X1-Y3-Z2-FILLET in its slot
        read as an X1-Y4-Z2, a class not in the scene) carried a right block to a wrong slot.
        True when it was moved."""
        self._filled.pop(slot_class, None)
        self._confirmed.discard(slot_class)
        self._unconfirmed[slot_class] = "the block set in its slot was read as another class; taken off"
        block = dataclasses.replace(block, possible_classes=tuple(dict.fromkeys(
            (block.possible_classes or (block.class_name,)) + (slot_class,))))
        record = self._move_off_strip(round_index, block, f"taken off the {slot_class} slot: vision rules that class out")
        # A view of the table asked before this move does not show the block where it is now.
        self._drop_answer_asked_ahead()
        return record.placed

    def _final_check(self, round_index: int) -> bool:
        """Before the episode ends (the table is empty): look at every filled slot; set again
        what stands off its slot. True when blocks were set again or left the strip (another
        round looks at the table and the strip again)."""
        gone_before = set(self._gone)
        unconfirmed = set(self._filled) - self._confirmed
        if not unconfirmed:
            return False
        moved = self._check_and_set_again(round_index, set(self._filled), clear_first=True)
        return moved or bool(self._gone - gone_before)

    def _check_filled_seen_on_table(self, round_index: int, answer: VisionAnswer) -> None:
        """Vision returns, on the table, a block of a class whose slot the client filled: it may
        have fallen off the strip. The strip tells (an empty slot frees it for this block)."""
        if self._strip is None:
            return
        seen = {b.class_name for b in answer.blocks if b.sure and b.class_name in self._filled}
        if seen:
            self._look_at_strip(round_index, seen, clear_first=True)

    def _drop_answer_asked_ahead(self) -> None:
        """After a failed execution the arm may stand in the view: a frame asked for during it
        is not trusted (the call is left to finish; its answer is not used)."""
        future, self._next_answer = self._next_answer, None
        if future is not None:
            wait([future])   # one vision call at a time

    def _answer_asked_ahead(self, round_index: int) -> VisionAnswer | None:
        """The answer of the vision call made while the last path left the view, if any."""
        future, self._next_answer = self._next_answer, None
        if future is None:
            return None
        try:
            answer = future.result()
        except VisionFailed as err:
            self._log(f"[round {round_index}] vision asked ahead failed: {err}")
            return None
        self._log(f"[round {round_index}] vision was asked as the last path left the camera's view")
        return answer

    def _look_ahead(self) -> None:
        if self._looker is not None and self._next_answer is None:
            self._next_answer = self._looker.submit(self._vision)

    def _ask_vision(self, round_index: int) -> VisionAnswer | None:
        return ask_vision(self._vision, self._config.vision_attempts, self._config.vision_retry_wait_s,
                          self._sleep, lambda line: self._log(f"[round {round_index}] {line}"))

    def _obstacles(self, answer: VisionAnswer) -> list[Obstacle]:
        """What a look-again spot keeps clear of: everything vision saw (or, where it does not
        say, the blocks it returned, each as large as its longest possible class)."""
        if answer.objects:
            return list(answer.objects)
        return [Obstacle(b.position_m[:2], places.block_radius_m(b.class_name, b.possible_classes or (b.class_name,)))
                for b in answer.blocks]

    def _destination(self, block: DetectedBlock, answer: VisionAnswer | None
                     ) -> tuple[str, Place | None, str, tuple[float, float] | None]:
        """(destination, place, note, look spot the block stands on): "slot" (place None),
        "look_again" or "reject" with their place, or "skip" with the reason in note."""
        spot_now = self._look_spot_of(block)
        looks = self._at_look[spot_now][0] if spot_now is not None else 0
        if block.sure:
            if block.class_name in self._filled:
                return "skip", None, (f"its slot is filled (a block placed in round {self._filled[block.class_name]}); "
                                      f"left on the table: misclassified, or a second {block.class_name}"), spot_now
            return "slot", None, "", spot_now
        possible = ", ".join(block.possible_classes)
        if self._plan_place is None:
            return "skip", None, (f"vision is not sure of its class ({possible}) and the movement server cannot "
                                  "set a block down elsewhere than its slot: left on the table"), spot_now
        radius = places.block_radius_m(block.class_name, block.possible_classes)
        if looks < self._config.max_looks:
            seen = self._obstacles(answer) if answer is not None else []
            # not this block, nor those this round has moved away already
            mine = [o for o in seen if not any(_holds(o, b) for b in [block] + self._moved_this_round)]
            others = [Obstacle(xy, r) for xy, (_, r) in self._at_look.items() if xy != spot_now]
            spot = spot_now if spot_now is not None else places.choose_look_spot(mine + others, radius,
                                                                                 self._config.look_spots)
            if spot is None:
                return "skip", None, (f"vision is not sure of its class ({possible}) and no look-again spot is "
                                      "free: left on the table"), spot_now
            place = places.rest_place(spot, block.class_name, places.look_yaw_rad(spot, looks))
            return "look_again", place, (f"not sure of its class ({possible}): look again "
                                         f"{looks + 1}/{self._config.max_looks}"), spot_now
        free = [xy for xy in self._config.reject_spots if xy not in self._rejects_used]
        if not free:
            return "skip", None, (f"still not sure of its class ({possible}) after {looks} looks and the reject "
                                  "tray is full: left on the table"), spot_now
        return "reject", places.reject_place(free[0], block.class_name), (
            f"still not sure of its class ({possible}) after {looks} looks: rejected"), spot_now

    def _look_spot_of(self, block: DetectedBlock) -> tuple[float, float] | None:
        """The look-again spot the block stands on (its position within 5 cm of it), if any."""
        for xy in self._at_look:
            if math.hypot(block.position_m[0] - xy[0], block.position_m[1] - xy[1]) < 0.05:
                return xy
        return None

    def _move_one(self, round_index: int, block: DetectedBlock, ahead: Future | None,
                  following: DetectedBlock | None, last: bool = False,
                  answer: VisionAnswer | None = None, owed: bool = False) -> tuple[BlockRecord, Future | None]:
        """Plan (or take the plan made ahead), execute (with `owed`, making the owed strip look
        during the path); returns the record and the plan of `following` started while this
        block's path ran (None when there is none to use)."""
        destination, place, note, spot_now = self._destination(block, answer)
        slot = _slot_of(block.class_name) if place is None else place.position_m
        record = BlockRecord(round_index, block, slot, placed=False,
                             destination=destination if destination != "skip" else "slot")
        line = format_move(block, slot, destination)
        if destination == "skip":
            record.message = note
            self._log(f"[round {round_index}] {line}  SKIPPED ({record.message})")
            return record, None
        started = time.monotonic()
        try:
            path = None
            if ahead is not None:
                try:
                    path, record.planned_ahead = ahead.result(), True
                except PlanFailed:   # planned again from where the arm stands, which says why
                    path = None
            if path is None:
                path = self._plan(block) if place is None else self._plan_place(grasped_as(block), place)
        except PlanFailed as err:
            record.message = f"plan failed: {err}"
            self._log(f"[round {round_index}] {line}  SKIPPED ({record.message})")
            return record, None
        record.plan_wall_s = time.monotonic() - started
        next_plan = None
        if (self._ahead and following is not None and following.sure
                and following.class_name not in self._filled):
            next_plan = self._ahead.submit(self._plan_after, following, path)
        calls: dict[str, Any] = {}
        if last and self._config.vision_ahead and self._looker is not None:
            calls["on_view_clear"] = self._look_ahead
        if owed and self._owed is not None and self._looks_during_paths:
            self._owed.tried = True
            index = block_classes.CLASS_NAMES.index
            calls["on_slots_clear"] = ({index(n) for n in self._owed.judged}, self._ask_strip_during_path)
        try:
            done = self._robot.execute(path, **calls)
        except ExecutionFailed as err:
            record.message = f"execution failed: {err}"
            self._log(f"[round {round_index}] {line}  FAILED ({record.message})")
            self._drop_answer_asked_ahead()
            if spot_now is not None:   # where the block is now, nobody knows
                self._at_look.pop(spot_now, None)
            return record, None   # the arm is not where the path ends: the next is planned anew
        record.placed, record.motion_s, record.held_at_release = True, done.motion_s, done.held_at_release
        self._moved_this_round.append(block)
        looks = self._at_look.pop(spot_now)[0] if spot_now is not None else 0
        if destination == "slot" and done.held_at_release:
            self._filled[block.class_name] = round_index
        elif destination == "look_again":
            spot = (place.position_m[0], place.position_m[1])
            self._at_look[spot] = (looks + 1, places.block_radius_m(block.class_name, block.possible_classes))
            record.message = note
        elif destination == "reject":
            self._rejects_used.append((place.position_m[0], place.position_m[1]))
            record.message = note
        extra = f"  ({note})" if note else ""
        fell = "  (nothing held at the release: it fell on the way)" if done.held_at_release is False else ""
        self._log(f"[round {round_index}] {line}  {record.motion_s:5.2f} s{extra}{fell}")
        return record, next_plan


def ask_vision(vision: Callable[[], VisionAnswer], attempts: int, retry_wait_s: float,
               sleep: Callable[[float], None], log: Callable[[str], None]) -> VisionAnswer | None:
    """vision()'s answer, calling it up to `attempts` times `retry_wait_s` apart (wall s) while it
    raises VisionFailed, each failure logged; None when every attempt failed."""
    for attempt in range(1, attempts + 1):
        try:
            return vision()
        except VisionFailed as err:
            log(f"vision failed (attempt {attempt}/{attempts}): {err}")
            if attempt < attempts:
                sleep(retry_wait_s)
    return None


def _parameters(fn: Callable) -> set[str]:
    try:
        return set(inspect.signature(fn).parameters)
    except (TypeError, ValueError):
        return set()


def held_back(answer: VisionAnswer) -> list[str]:
    """What vision saw on the table and did not return (its objects holding no returned block),
    each as 'an object at (x, y) vision did not return: why' (world, m; why as vision says)."""
    return [f"an object at ({o.centre_xy_m[0]:.3f}, {o.centre_xy_m[1]:.3f}) vision did not return"
            + (f": {o.note}" if o.note else "")
            for o in answer.objects if not any(_holds(o, b) for b in answer.blocks)]


def _holds(obstacle: Obstacle, block: DetectedBlock) -> bool:
    """True when the obstacle is (or contains) the block itself: its centre within its radius."""
    return math.hypot(block.position_m[0] - obstacle.centre_xy_m[0],
                      block.position_m[1] - obstacle.centre_xy_m[1]) <= obstacle.radius_m


def _slot_of(class_name: str) -> tuple[float, float, float]:
    try:
        return block_class(class_name).slot_position_m()
    except ValueError:
        return (math.nan, math.nan, math.nan)


def format_move(block: DetectedBlock, slot: Sequence[float], destination: str = "slot") -> str:
    """'X1-Y2-Z1  (0.312, 0.541) yaw  23.1 deg -> slot (0.136, 0.075)' (metres, world);
    "look again at" / "reject tray at" for the other destinations."""
    x, y, _ = block.position_m
    where = {"look_again": "look again at", "reject": "reject tray at"}.get(destination, "slot")
    return (f"{block.class_name:<20} ({x:.3f}, {y:.3f}) yaw {math.degrees(block.yaw_rad):6.1f} deg"
            f" -> {where} ({slot[0]:.3f}, {slot[1]:.3f})")


def summary_lines(result: EpisodeResult) -> list[str]:
    """The end-of-episode summary, one line each."""
    placed = result.placed
    lines = [f"episode {'finished: the table is empty' if result.finished else 'ended: ' + result.reason}",
             f"  vision rounds: {result.rounds}",
             f"  blocks moved:  {len(placed)}  (attempts {len(result.records)})",
             f"  motion time:   {sum(r.motion_s for r in placed):.1f} s",
             f"  looked again:  {len(result.looks_again)}",
             f"  rejected:      {len(result.rejected)}"
             + (f"  ({', '.join(r.block.class_name for r in result.rejected)})" if result.rejected else "")]
    if result.strip_looks:
        filled = len(result.confirmed) + len(result.unconfirmed)
        again = sum(r.set_again and r.placed for r in result.records)
        lines.append(f"  confirmed:     {len(result.confirmed)} of {filled} placed blocks seen right in their slot "
                     f"by the camera ({result.strip_looks} looks at the strip, {again} set again)")
        for name, why in result.unconfirmed.items():
            lines.append(f"  not confirmed: {name}: {why}")
    failed = [r for r in result.records if not r.placed]
    for r in failed:
        lines.append(f"  skipped in round {r.round_index}: {r.block.class_name}: {r.message}")
    if result.blocks_left:
        lines.append(f"  blocks left: {', '.join(result.blocks_left)}")
    return lines
