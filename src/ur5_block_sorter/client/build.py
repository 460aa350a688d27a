"""Building a structure from a design with the blocks on the table: the client's build mode.

The order is the design's build order (design.build_order: every block after all that carry it,
each with the tool yaw whose opened fingers clear the blocks already standing). For each block
the builder takes a block of its class that vision returns, sure of its class, outside the
structure's site (design.site_rectangle_m: what stands there is the structure), the nearest to
where it goes first, and has it set at its design pose: on the table or on the blocks under it
(Place.on_blocks), with the order's tool yaw, let go RELEASE_ABOVE_BLOCKS_M above its rest.

A block of the needed class that vision is not sure of (its possible classes include the
needed one) is set down at a look-again spot clear of the site, as the sorting client does, and
looked at again there.

One vision answer serves as long as it holds a material for the next block: the materials do
not move while the arm works in the site. A block seen once outside the site that a later look
does not return, where the finished structure stands between it and the camera
(design.site.hidden_behind), is still there: the builder keeps it as the earlier look saw it,
until it is used, moved, or a path to it fails. The builder asks again after a failed path (the block
may lie elsewhere now) and when the answer it has holds no material of the class left unused. A
block of the design that cannot be placed stops the build: every block above it needs it. The
result says which one, and why.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ur5_block_sorter import frames, world
from ur5_block_sorter.client import places
from ur5_block_sorter.client.cascade import (DetectedBlock, ExecutionFailed, PlanFailed, Robot, RobotStopped,
                                             VisionAnswer, ask_vision, grasped_as, held_back)
from ur5_block_sorter.client.places import Obstacle, Place
from ur5_block_sorter.design import (MAX_PAD_TILT_ON_BLOCKS_RAD, RELEASE_ABOVE_BLOCKS_M, Design, PlacedBlock,
                                     build_order, site_rectangle_m)
from ur5_block_sorter.design.site import hidden_behind, structure_top_z_m


#: Where a block vision is not sure of may be set down to be looked at again (world x, y, m),
#: nearest the camera first: the sorting client's spots, then a grid over the table's reachable
#: part, since a structure's site and its materials may cover the spots near the camera.
BUILD_LOOK_SPOTS_XY_M: tuple[tuple[float, float], ...] = tuple(sorted(
    set(places.LOOK_SPOTS_XY_M) | {(float(round(x, 2)), float(round(y, 2))) for x in np.arange(0.10, 0.91, 0.08)
                                    for y in np.arange(0.30, 0.71, 0.08)
                                    if math.hypot(x - world.BASE_AXIS_XY_M[0], y - world.BASE_AXIS_XY_M[1]) > 0.25},
    key=lambda p: math.hypot(p[0] - frames.WORLD_P_CAMERA[0], p[1] - frames.WORLD_P_CAMERA[1])))


@dataclass(frozen=True)
class BuildConfig:
    attempts_per_block: int = 3       # paths tried for one design block (each after a fresh look)
    vision_attempts: int = 5          # calls before a look counts as failed
    vision_retry_wait_s: float = 1.0  # wall seconds between vision attempts
    site_margin_m: float = 0.03       # the site: the structure's footprint grown by this (m)
    max_looks: int = 2                # blocks set down to be looked at again, for one design block
    look_spots: tuple[tuple[float, float], ...] = BUILD_LOOK_SPOTS_XY_M


@dataclass
class BuildStep:
    """One design block: where it goes, the material used (None: none was found), whether it
    was set there, how (paths tried, the robot's time) and what went wrong, if anything."""

    block_id: str
    class_name: str
    level: int
    target_m: tuple[float, float, float]
    target_yaw_rad: float
    material: DetectedBlock | None = None
    placed: bool = False
    attempts: int = 0
    motion_s: float = 0.0
    message: str = ""


@dataclass
class BuildResult:
    design: str
    finished: bool                    # every block of the design was set
    steps: list[BuildStep] = field(default_factory=list)
    reason: str = ""
    vision_rounds: int = 0

    @property
    def placed(self) -> list[BuildStep]:
        return [s for s in self.steps if s.placed]


def in_site(xy, site: tuple[float, float, float, float]) -> bool:
    """Whether a world point (x, y, metres) lies in the site rectangle (x_min, y_min, x_max, y_max)."""
    return site[0] <= xy[0] <= site[2] and site[1] <= xy[1] <= site[3]


def _near(xy, others, within_m: float = 0.01) -> bool:
    """Whether world xy (m) lies within within_m of any of `others` (world x, y)."""
    return any(math.hypot(xy[0] - o[0], xy[1] - o[1]) < within_m for o in others)


def materials_for(block: PlacedBlock, answer: VisionAnswer, site, used: list[tuple[float, float]]
                  ) -> list[DetectedBlock]:
    """The blocks of `answer` that may serve as `block`: its class, vision sure of it, outside the
    site, not one already used (within 1 cm of a used material's position), nearest to the
    block's design place first."""
    found = [b for b in answer.blocks if b.class_name == block.class_name and b.sure
             and not in_site(b.position_m, site) and not _near(b.position_m, used)]
    return sorted(found, key=lambda b: math.hypot(b.position_m[0] - block.centre_m[0],
                                                  b.position_m[1] - block.centre_m[1]))


def unsure_materials_for(block: PlacedBlock, answer: VisionAnswer, site) -> list[DetectedBlock]:
    """The blocks of `answer` outside the site that vision is not sure of and may be of the
    block's class, nearest to the block's design place first."""
    found = [b for b in answer.blocks if not b.sure and block.class_name in b.possible_classes
             and not in_site(b.position_m, site)]
    return sorted(found, key=lambda b: math.hypot(b.position_m[0] - block.centre_m[0],
                                                  b.position_m[1] - block.centre_m[1]))


#: Height above the table (m) at which a block must be seen to be found: vision reads the slice
#: 4 .. 14 mm above the table top.
SEEN_AT_HEIGHT_M: float = 0.009


def hidden_by_structure(xy, site, top_z_m: float, camera_m=frames.WORLD_P_CAMERA) -> bool:
    """Whether the finished structure, taken as the box over the site rectangle (x_min, y_min,
    x_max, y_max; m) up to top_z_m (world z, m), stands between the camera and a block at world
    xy (m), at the height vision reads it."""
    return hidden_behind((xy[0], xy[1], world.TABLE_TOP_Z_M + SEEN_AT_HEIGHT_M),
                         (site[0], site[1], world.TABLE_TOP_Z_M), (site[2], site[3], top_z_m), camera_m)


def remembered(previous: VisionAnswer | None, fresh: VisionAnswer, site, top_z_m: float,
               forget: list[tuple[float, float]]) -> VisionAnswer:
    """The fresh answer plus the blocks of the previous one that it does not return, standing
    outside the site where the structure hides them from the camera, and not within 1 cm of a
    place in `forget` (materials used or moved, picks that failed)."""
    if previous is None:
        return fresh
    seen = [b.position_m[:2] for b in fresh.blocks]
    kept = tuple(b for b in previous.blocks
                 if not in_site(b.position_m, site) and hidden_by_structure(b.position_m, site, top_z_m)
                 and not _near(b.position_m, seen) and not _near(b.position_m, forget))
    if not kept:
        return fresh
    objects = fresh.objects + tuple(Obstacle(b.position_m[:2], places.block_radius_m(
        b.class_name, b.possible_classes or (b.class_name,)), "hidden by the structure") for b in kept) \
        if fresh.objects else ()
    return VisionAnswer(blocks=fresh.blocks + kept, finished=fresh.finished, objects=objects)


def site_obstacle(site) -> Obstacle:
    """The site as a look-again spot keeps clear of it: the circle around the rectangle."""
    cx, cy = (site[0] + site[2]) / 2, (site[1] + site[3]) / 2
    return Obstacle((cx, cy), math.hypot(site[2] - site[0], site[3] - site[1]) / 2, "the structure's site")


def place_of(block: PlacedBlock) -> Place:
    """Where and how the block is set: its design pose, on blocks above level 0, with the build
    order's tool yaw, let go just above its rest, grasped with upright pads (it must arrive
    upright to take the studs below, or stand square beside its neighbours)."""
    return Place(position_m=tuple(block.centre_m), yaw_rad=block.yaw_rad, on_blocks=block.level > 0,
                 tool_yaw_rad=block.grasp_yaw_rad, release_above_m=RELEASE_ABOVE_BLOCKS_M,
                 max_pad_tilt_rad=MAX_PAD_TILT_ON_BLOCKS_RAD)


class Builder:
    """Builds `design`: `vision()` -> VisionAnswer (VisionFailed), `plan_place(block, place)` ->
    a path for `robot.execute` (PlanFailed), `log(line)` for progress."""

    def __init__(self, design: Design, vision: Callable[[], VisionAnswer],
                 plan_place: Callable[[DetectedBlock, Place], Any], robot: Robot,
                 config: BuildConfig = BuildConfig(), log: Callable[[str], None] = print,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self._design = design
        self._vision = vision
        self._plan_place = plan_place
        self._robot = robot
        self._config = config
        self._log = log
        self._sleep = sleep
        self._site = site_rectangle_m(design, config.site_margin_m)
        self._top_z_m = structure_top_z_m(design)
        self._answer: VisionAnswer | None = None
        self._seen: VisionAnswer | None = None       # the latest look with what it could not see
        self._used: list[tuple[float, float]] = []   # where the materials set so far were picked
        self._forget: list[tuple[float, float]] = []  # where no block stands now: used, moved, missed

    def run(self) -> BuildResult:
        result = BuildResult(design=self._design.name, finished=False)
        order = build_order(self._design)
        self._log(f"[build {self._design.name}] {len(order)} blocks, site x {self._site[0]:.3f} .. "
                  f"{self._site[2]:.3f}, y {self._site[1]:.3f} .. {self._site[3]:.3f} m")
        for k, block in enumerate(order):
            step = BuildStep(block.id, block.class_name, block.level, tuple(block.centre_m), block.yaw_rad)
            result.steps.append(step)
            try:
                self._build_one(block, step, result)
            except RobotStopped as err:     # not a failed path: nothing more can be done
                step.message = f"the robot stopped: {err}"
            if not step.placed:
                left = ", ".join(b.id for b in order[k + 1:]) or "none"
                result.reason = f"{block.id} ({block.class_name}) not placed: {step.message}; not built after it: {left}"
                self._log(f"[build {self._design.name}] stopped: {result.reason}")
                return result
        result.finished = True
        result.reason = f"all {len(order)} blocks set"
        self._log(f"[build {self._design.name}] {result.reason}")
        return result

    def _build_one(self, block: PlacedBlock, step: BuildStep, result: BuildResult) -> None:
        place = place_of(block)
        looks = 0
        while step.attempts < self._config.attempts_per_block:
            candidates = self._candidates(block, result)
            if candidates is None:
                step.message = "vision failed"
                return
            if not candidates:
                step.message = (f"no {block.class_name} that vision is sure of on the table outside the site "
                                "(not counting the materials used)") + self._held_back_outside()
                if looks < self._config.max_looks and self._look_again(block):
                    looks += 1
                    continue
                return
            step.attempts += 1
            path, material, refusals = None, None, []
            for candidate in candidates:
                try:
                    path, material = self._plan_place(candidate, place), candidate
                    break
                except PlanFailed as err:
                    refusals.append(f"from ({candidate.position_m[0]:.3f}, {candidate.position_m[1]:.3f}): {err}")
            if path is None:
                step.message = "every material refused by the planner: " + "; ".join(refusals)
                return
            step.material = material
            line = (f"[build {self._design.name}] {block.id} ({block.class_name}, level {block.level}) from "
                    f"({material.position_m[0]:.3f}, {material.position_m[1]:.3f}) to ({block.centre_m[0]:.3f}, "
                    f"{block.centre_m[1]:.3f}, {block.centre_m[2]:.4f})")
            try:
                done = self._robot.execute(path)
            except ExecutionFailed as err:
                step.message = f"execution failed: {err}"
                self._log(f"{line}  FAILED ({err}); looking again")
                self._answer = None          # where the material is now, only a new look says
                self._forget.append(tuple(material.position_m[:2]))
                continue
            if done.held_at_release is False:
                step.message = "nothing held at the release: it fell on the way"
                self._log(f"{line}  FAILED ({step.message}); looking again")
                self._answer = None
                self._forget.append(tuple(material.position_m[:2]))
                continue
            self._used.append((material.position_m[0], material.position_m[1]))
            self._forget.append((material.position_m[0], material.position_m[1]))
            step.placed, step.motion_s, step.message = True, done.motion_s, ""
            self._log(f"{line}  {done.motion_s:5.2f} s")
            return

    def _held_back_outside(self) -> str:
        """What vision saw outside the site and did not return, as '; vision did not return N
        object(s) there: ...' with vision's reasons ('' when nothing): a material may be there,
        one vision could not name."""
        if self._answer is None:
            return ""
        outside = VisionAnswer(self._answer.blocks, self._answer.finished,
                               tuple(o for o in self._answer.objects if not in_site(o.centre_xy_m, self._site)))
        lines = held_back(outside)
        return f"; vision did not return {len(lines)} object(s) there: " + "; ".join(lines) if lines else ""

    def _look_again(self, block: PlacedBlock) -> bool:
        """Set a block that may be of the block's class, vision not sure, down at a look-again
        spot clear of the site and of what vision saw; whether one was moved."""
        answer = self._answer
        if answer is None:
            return False
        for candidate in unsure_materials_for(block, answer, self._site):
            radius = places.block_radius_m(candidate.class_name, candidate.possible_classes)
            seen = list(answer.objects) or [Obstacle(b.position_m[:2], places.block_radius_m(
                b.class_name, b.possible_classes or (b.class_name,))) for b in answer.blocks]
            mine = [o for o in seen if math.hypot(o.centre_xy_m[0] - candidate.position_m[0],
                                                  o.centre_xy_m[1] - candidate.position_m[1]) > 0.01]
            keep_clear = mine + [site_obstacle(self._site)]
            free = [xy for xy in self._config.look_spots if places.choose_look_spot(keep_clear, radius, [xy])]
            for spot in free:
                place = places.rest_place(spot, candidate.class_name, places.look_yaw_rad(spot, 0))
                try:
                    path = self._plan_place(grasped_as(candidate), place)
                except PlanFailed:
                    continue            # that spot out of reach from here: the next one
                line = (f"[build {self._design.name}] {candidate.class_name} (not sure: "
                        f"{' | '.join(candidate.possible_classes)}) from ({candidate.position_m[0]:.3f}, "
                        f"{candidate.position_m[1]:.3f}) to look again at ({spot[0]:.3f}, {spot[1]:.3f})")
                self._answer = None     # whatever happens, the next look says where it is
                self._forget.append(tuple(candidate.position_m[:2]))
                try:
                    done = self._robot.execute(path)
                except ExecutionFailed as err:
                    self._log(f"{line}  FAILED ({err})")
                    return True
                self._log(f"{line}  {done.motion_s:5.2f} s")
                return True
        return False

    def _candidates(self, block: PlacedBlock, result: BuildResult) -> list[DetectedBlock] | None:
        """Materials for the block from the answer in hand, or from a fresh look when it has
        none left (None: vision failed)."""
        if self._answer is not None:
            found = materials_for(block, self._answer, self._site, self._used)
            if found:
                return found
        self._answer = self._look(result)
        if self._answer is None:
            return None
        # a fresh look shows the used materials in the site (or gone): none is excluded by place
        self._used = []
        return materials_for(block, self._answer, self._site, self._used)

    def _look(self, result: BuildResult) -> VisionAnswer | None:
        try:
            self._robot.clear_view()
        except ExecutionFailed as err:
            self._log(f"[build {self._design.name}] could not clear the camera's view: {err}")
        prefix = f"[build {self._design.name}]"
        answer = ask_vision(self._vision, self._config.vision_attempts, self._config.vision_retry_wait_s,
                            self._sleep, lambda line: self._log(f"{prefix} {line}"))
        if answer is None:
            return None
        result.vision_rounds += 1
        fresh = len(answer.blocks)
        answer = self._seen = remembered(self._seen, answer, self._site, self._top_z_m, self._forget)
        seen = ", ".join(f"{b.class_name}{'' if b.sure else ' (not sure: ' + ' | '.join(b.possible_classes) + ')'}"
                         f"{' in the site' if in_site(b.position_m, self._site) else ''}"
                         f" at ({b.position_m[0]:.3f}, {b.position_m[1]:.3f})" for b in answer.blocks)
        kept = len(answer.blocks) - fresh
        hidden = f", and {kept} hidden by the structure, as seen before" if kept else ""
        self._log(f"{prefix} vision: {fresh} block(s){hidden}: {seen or 'none'}")
        return answer


def summary_lines(result: BuildResult) -> list[str]:
    """The build's summary for the terminal: one line overall, one per design block tried."""
    lines = [f"design {result.design}: {len(result.placed)} of {len(result.steps)} blocks tried set, "
             f"{result.vision_rounds} vision round(s); {result.reason}"]
    lines += [f"  {s.block_id:16s} {s.class_name:20s} level {s.level}: "
              f"{'set' if s.placed else 'NOT SET (' + s.message + ')'}" for s in result.steps]
    return lines
