"""The client's check of its own work: what the camera sees on the strip against what it placed.

After a placement beside an occupied slot, and before an episode ends, the client asks vision
for the strip (vision/strip: the block on each class slot, its class and pose, and the blocks
on no slot) and judges each slot it has filled:

- confirmed: a block of the slot's class stands on it within SLOT_TOLERANCE_M of the slot's
  centre and SLOT_TOLERANCE_DEG of its yaw (the success test of the benchmarks);
- off its slot: the class's block stands on the strip, but further off (on its slot, on another
  slot or on none): it is picked from the strip and set again;
- gone: the slot is empty and no block of its class is on the strip: it fell to the table,
  where the next round finds it, or off the table (reported by name at the end);
- unread: a block stands on its slot that vision does not read as the class: not confirmed;
  misplaced when vision rules the class out (the block was misread on the table, or is
  misread on the strip): the client takes it off the slot to a look-again spot on the table,
  where vision reads it again before it is placed.

A slot the arm hides from the camera (camera_view.hidden_slots of the pose it stands in) is not
judged. World frame, metres and radians; no ROS here.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ur5_block_sorter import block_classes

if TYPE_CHECKING:                     # cascade imports this module
    from ur5_block_sorter.client.cascade import DetectedBlock

#: A block counts as set in its slot within this of the slot's centre (world xy, m) ...
SLOT_TOLERANCE_M: float = 0.01
#: ... and this of the slot's yaw, modulo the class's symmetry (degrees).
SLOT_TOLERANCE_DEG: float = 5.0
#: A class's block is looked for this many slots either side of its own (a knock moves a block
#: 4-19 cm): a reading of the class further along the strip is another block or a fragment
#: of one (part of a neighbour's cloud read as a small class), not the one placed.
NEAR_SLOTS: int = 2


@dataclass(frozen=True)
class StripBlockView:
    """A block vision sees on the strip: the block (class, centre on the strip, yaw), its offset
    from the nearest slot (m, degrees modulo the class's symmetry), and whether its points lie
    within the slot class's footprint at the slot's pose (vision.strip.fits_slot); class_name ""
    when vision could not read it."""

    block: DetectedBlock
    nearest_slot: int
    offset_m: float
    offset_deg: float
    fits_slot: bool = False      # its points lie within its class's footprint at the slot's pose


@dataclass(frozen=True)
class StripView:
    """One answer of vision/strip: per slot (class index order) the block on it or None, and
    the blocks on no slot."""

    slots: tuple[StripBlockView | None, ...]
    off_slot: tuple[StripBlockView, ...] = ()

    def blocks(self) -> list[StripBlockView]:
        return [b for b in self.slots if b is not None] + list(self.off_slot)


@dataclass
class StripVerdict:
    """What one look at the strip says of the slots the client filled."""

    confirmed: list[str] = field(default_factory=list)          # classes standing right in their slot
    to_set_again: list[DetectedBlock] = field(default_factory=list)   # blocks on the strip to set again
    gone: list[str] = field(default_factory=list)               # filled classes not on the strip
    unreadable: list[str] = field(default_factory=list)         # notes: blocks on the strip vision could not read
    not_seen: list[str] = field(default_factory=list)           # filled classes whose slot the arm hides
    unread: list[str] = field(default_factory=list)             # filled classes whose slot holds a block
                                                                # vision does not read as the class
    misplaced: list[tuple[str, DetectedBlock]] = field(default_factory=list)   # (slot's class, the block
                                                                # on it that vision rules out of that class)

    def describe(self) -> str:
        parts = [f"confirmed {len(self.confirmed)}"]
        if self.to_set_again:
            parts.append("to set again: " + ", ".join(b.class_name for b in self.to_set_again))
        if self.gone:
            parts.append("not on the strip: " + ", ".join(self.gone))
        if self.not_seen:
            parts.append("hidden by the arm: " + ", ".join(self.not_seen))
        if self.unread:
            parts.append("not read as their class: " + ", ".join(self.unread))
        if self.unreadable:
            parts.append("unreadable: " + "; ".join(self.unreadable))
        return ", ".join(parts)


def in_place(view: StripBlockView, slot_index: int) -> bool:
    """True when the block stands on slot `slot_index` within the tolerances: its fitted centre
    within SLOT_TOLERANCE_M of the slot's, or its points within the slot's footprint (a fit can
    slide into a part of the block the camera does not see; setting such a block again would
    grasp it off its centre and leave it off its slot), and its yaw within SLOT_TOLERANCE_DEG."""
    return (view.nearest_slot == slot_index and (view.offset_m <= SLOT_TOLERANCE_M or view.fits_slot)
            and abs(view.offset_deg) <= SLOT_TOLERANCE_DEG)


def _could_be(view: StripBlockView, name: str) -> bool:
    """True when the reading is of class `name`, or vision is not sure and `name` is among the
    classes it cannot rule out."""
    b = view.block
    return b.class_name == name or (not b.sure and name in b.possible_classes)


def _is(view: StripBlockView, name: str) -> bool:
    """True when vision reads the block as class `name` and is sure of it."""
    return view.block.class_name == name and view.block.sure


def judge(view: StripView, filled: set[str], hidden_slots: set[int] = frozenset(),
          judged: set[str] | None = None) -> StripVerdict:
    """The verdict on the classes in `judged` (default: every filled class) of those the client
    filled (`filled`), from one strip answer; slots in hidden_slots are not judged (nor blocks
    vision saw on them).

    The client knows what it placed: a reading of a filled class, or one vision is not sure of
    whose possible classes hold it, within NEAR_SLOTS of its slot, is that class's block (one
    standing right in its slot first, then one vision is sure of, then the nearest to the slot;
    each reading serves one class). Readings of classes the client did not place are noted,
    never acted on (a knocked block seen in part, on its side, reads as a smaller class)."""
    judged = set(filled) if judged is None else set(judged) & set(filled)
    verdict = StripVerdict()
    index = {name: k for k, name in enumerate(block_classes.CLASS_NAMES)}
    readings = [b for b in view.blocks() if b.nearest_slot not in hidden_slots]
    used: set[int] = set()
    for name in sorted(judged, key=index.get):
        k = index[name]
        if k in hidden_slots:
            verdict.not_seen.append(name)
            continue
        cands = [i for i, b in enumerate(readings) if i not in used and b.block.class_name and _could_be(b, name)
                 and abs(b.nearest_slot - k) <= NEAR_SLOTS]
        if not cands:
            on_slot = view.slots[k]
            if on_slot is not None:
                # Something stands on its slot that vision does not read as the class: neither
                # confirmed nor gone. Read as other classes only (the class ruled out), it is a
                # block the client misread on the table and set in the wrong slot.
                verdict.unread.append(name)
                b = on_slot.block
                if b.class_name and name not in (b.possible_classes or (b.class_name,)):
                    verdict.misplaced.append((name, b))
            else:
                verdict.gone.append(name)
            continue
        # A block standing right in the class's slot is the class's block before any reading
        # elsewhere, even one vision is sure of: a neighbour misread as this class beside it
        # must not send the arm to "set again" a block that stands where it should. Then sure
        # readings before unsure ones, the slot's own before its neighbours'.
        best = min(cands, key=lambda i: (not in_place(readings[i], k), not _is(readings[i], name),
                                         readings[i].nearest_slot != k, readings[i].offset_m))
        used.add(best)
        if in_place(readings[best], k):
            verdict.confirmed.append(name)
        else:
            b = readings[best].block
            verdict.to_set_again.append(dataclasses.replace(b, class_name=name, possible_classes=()))
    judged_slots = [index[n] for n in judged]
    for i, b in enumerate(readings):
        if i in used or b.block.class_name in filled and b.block.sure:
            continue
        if not judged_slots or min(abs(b.nearest_slot - k) for k in judged_slots) > 1:
            continue          # beside no slot judged now: it says nothing of them
        x, y, _ = b.block.position_m
        if not b.block.class_name:
            why = "vision cannot read it (tilted, or touching another)"
        elif not b.block.sure:
            why = f"vision is not sure of its class ({', '.join(b.block.possible_classes)})"
        else:
            why = f"read as {b.block.class_name}, a class not placed"
        verdict.unreadable.append(f"a block at ({x:.3f}, {y:.3f}) near slot {b.nearest_slot}: {why}")
    return verdict


def neighbour_slots(class_name: str) -> list[str]:
    """The classes of the slots beside this class's slot."""
    k = block_classes.CLASS_NAMES.index(class_name)
    return [block_classes.CLASS_NAMES[j] for j in (k - 1, k + 1) if 0 <= j < len(block_classes.CLASS_NAMES)]

