"""The order to build a design in, and the grasp of each placement.

A block is placed only after every block it rests on (structure.supports_of), and only when the
gripper can set it down clear of every block already standing (clearance.hits, at one of
clearance.grasp_yaws_rad). Standing blocks never go away, so a block whose every grasp is hit by
a standing block can never be placed: the search drops such an order at once.

Among the blocks that may come next the order prefers, in turn:
1. the lowest bottom level: a finger's plate reaches from the pads up to the housing, so a block
   standing higher beside a low one is in the way of the low one's fingers, not the reverse;
2. the one farthest from the arm's base axis: the forearm and wrist come over the structure from
   the base's side, so setting the far blocks first keeps the arm's links over empty table;
3. the file's order.
The first block so preferred that has a clear grasp is placed, with the first clear grasp of
clearance.grasp_yaws_rad; when that leads to a block no grasp can reach, the search goes back and
tries the next (depth first, remembering the sets of placed blocks that led nowhere).
"""
from __future__ import annotations

import dataclasses
import math

from ur5_block_sorter import gripper, world
from ur5_block_sorter.design import clearance, structure
from ur5_block_sorter.design.format import Design, DesignError, PlacedBlock

#: How far above where it will rest each block of a structure is let go (m; the planner's
#: release_above_m), not at the slots' 5 mm. Dropped 5 mm, a block's walls land at 0.3 m/s,
#: 1.3 mm a physics step, and sink into the lower block's 1.2 mm top plate; the contact there
#: pushes the block sideways, and it tilts and shoves its neighbours, 0.75 mm away. The grasp's
#: height is exact (vision gives a table block's centre height from its class), so 1.5 mm clears
#: the blocks below.
RELEASE_ABOVE_BLOCKS_M: float = 0.0015

#: The most the pads may lean off upright at the grasp of a structure's block (rad; the
#: planner's max_pad_tilt_rad, with no fallback), 0.3 deg. Picked near the base axis the tool
#: leans; between pads that lean 2 deg (the planner's default) a block turns to them in the
#: grasp and arrives 2 deg tilted. Its cells (28.6 mm) then meet the studs below (26.6 mm)
#: with their rim, it slides up in the 10 N grasp and is let go up to 37 mm high. The planner
#: leans about the fingers' closing line instead, where it can, which keeps the pads upright.
MAX_PAD_TILT_ON_BLOCKS_RAD: float = 0.005

#: Sets of placed blocks the search may visit before it gives up (a design of a few dozen blocks
#: needs a few hundred at most; the limit only bounds an adversarial one).
MAX_SEARCH_STATES = 20000


class _Plan:
    """The blocks, which block each one rests on, and which standing blocks each grasp hits."""

    def __init__(self, blocks: list[PlacedBlock]):
        self.blocks = blocks
        index = {b.id: k for k, b in enumerate(blocks)}
        self.supports = [frozenset(index[s] for s in b.supports) for b in blocks]
        self.grasps = [clearance.grasp_yaws_rad(b) for b in blocks]
        # hit_by[c][g]: the blocks that would be in the way of placing c with grasp g
        self.hit_by = [[frozenset(k for k, s in enumerate(blocks) if k != c and clearance.hits(s, blocks[c], g))
                        for g in self.grasps[c]] for c in range(len(blocks))]
        bx, by = world.BASE_AXIS_XY_M
        self.preference = sorted(range(len(blocks)), key=lambda k: (
            blocks[k].level, -round(math.hypot(blocks[k].centre_m[0] - bx, blocks[k].centre_m[1] - by), 6), k))

    def clear_grasp(self, c: int, placed: frozenset[int]) -> int | None:
        """The first grasp of c that no placed block is in the way of, or None."""
        return next((g for g, hit in enumerate(self.hit_by[c]) if not hit & placed), None)


class _Search:
    def __init__(self, plan: _Plan):
        self.plan = plan
        self.failed: set[frozenset[int]] = set()
        self.states = 0
        self.stuck: tuple[int, int, frozenset[int]] | None = None   # (placed count, block, placed) of the deepest dead end

    def run(self, placed: frozenset[int], steps: list[tuple[int, int]]) -> list[tuple[int, int]] | None:
        plan = self.plan
        if len(placed) == len(plan.blocks):
            return steps
        if placed in self.failed:
            return None
        self.states += 1
        if self.states > MAX_SEARCH_STATES:
            return None
        for c in plan.preference:
            if c not in placed and plan.clear_grasp(c, placed) is None:
                self._note_stuck(c, placed)
                self.failed.add(placed)
                return None
        for c in plan.preference:
            if c in placed or not plan.supports[c] <= placed:
                continue
            g = plan.clear_grasp(c, placed)
            found = self.run(placed | {c}, steps + [(c, g)])
            if found is not None:
                return found
        self.failed.add(placed)
        return None

    def _note_stuck(self, c: int, placed: frozenset[int]) -> None:
        if self.stuck is None or len(placed) > self.stuck[0]:
            self.stuck = (len(placed), c, placed)


def _refusal(design: Design, plan: _Plan, search: _Search) -> DesignError:
    n = len(plan.blocks)
    if search.stuck is None:
        return DesignError(f"design {design.name!r}: no build order found within {MAX_SEARCH_STATES} tries")
    count, c, placed = search.stuck
    block = plan.blocks[c]
    in_the_way = []
    for g, hit in zip(plan.grasps[c], plan.hit_by[c]):
        names = ", ".join(repr(plan.blocks[k].id) for k in sorted(hit & placed))
        in_the_way.append(f"at grasp yaw {math.degrees(g):.0f} deg the fingers hit {names}")
    limit = " (search limit reached)" if search.states > MAX_SEARCH_STATES else ""
    return DesignError(
        f"design {design.name!r}, block {block.id!r}: no build order places it: the order that got "
        f"farthest placed {count} of {n} blocks{limit}, and then the gripper could not set {block.id!r} "
        f"down ({'; '.join(in_the_way)}); allowed: a block whose long faces (where the opened fingers come "
        f"down, {gripper.OPEN_MARGIN_M * 1e3:.0f} mm beyond each face and "
        f"{gripper.PAD_THICKNESS_M * 1e3:.0f} mm thick) are clear of the blocks placed before it")


def build_order(design: Design) -> list[PlacedBlock]:
    """The design's blocks in the order to place them (each after the blocks it rests on, each
    grasp clear of the blocks standing), each with the grasp yaw found clear. DesignError naming
    the block when no order works."""
    plan = _Plan(structure.resolve(design))
    search = _Search(plan)
    steps = search.run(frozenset(), [])
    if steps is None:
        raise _refusal(design, plan, search)
    return [dataclasses.replace(plan.blocks[c], grasp_yaw_rad=plan.grasps[c][g]) for c, g in steps]
