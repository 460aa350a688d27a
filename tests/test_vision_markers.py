"""vision.markers without ROS: each returned block outlined at its pose in its class's colour and
labelled with its class and confidence, a block not sure of its class ringed with its possible
classes, what vision held back circled with why, the strip's slots and the spots drawn where
they are."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from ur5_block_sorter import block_classes, world
from ur5_block_sorter.vision import markers
from ur5_block_sorter.vision.pipeline import BlockEstimate, TableObject


@dataclass
class FakeResult:
    """What block_shapes reads of a pipeline.VisionResult: blocks and objects()."""

    blocks: list
    table_objects: list = field(default_factory=list)

    def objects(self):
        return self.table_objects


def _block(name: str, x: float, y: float, yaw: float, conf: float = 0.9, possible=()) -> BlockEstimate:
    cls = block_classes.block_class(name)
    return BlockEstimate(name, (x, y, cls.rest_centre_z_m), yaw, conf, "box", tuple(possible) or (name,))


def _in_world(shape: markers.Shape) -> np.ndarray:
    c, s = math.cos(shape.yaw_rad), math.sin(shape.yaw_rad)
    pts = np.array(shape.points_m)
    return np.c_[c * pts[:, 0] - s * pts[:, 1], s * pts[:, 0] + c * pts[:, 1], pts[:, 2]] + shape.position_m


def test_each_block_is_outlined_at_its_pose_in_its_class_colour_and_labelled():
    result = FakeResult([_block("X1-Y4-Z2", 0.3, 0.5, 0.4, 0.87), _block("X2-Y2-Z2", 0.7, 0.6, -0.2, 0.93)])
    shapes = markers.block_shapes(result)
    outlines = [s for s in shapes if s.ns == "blocks"]
    labels = [s for s in shapes if s.ns == "labels"]
    assert len(outlines) == len(labels) == 2 and not [s for s in shapes if s.ns == "not_sure"]
    for block, outline, label in zip(result.blocks, outlines, labels):
        cls = block_classes.block_class(block.class_name)
        corners = _in_world(outline)
        assert outline.kind == "line_strip" and np.allclose(corners[0], corners[-1])   # closed
        assert np.allclose(corners[:4, :2].mean(axis=0), block.position_m[:2])
        assert np.allclose(corners[:, 2], block.position_m[2] + cls.height_m / 2)       # at the body's top
        sides = np.linalg.norm(np.diff(corners[:3, :2], axis=0), axis=1)
        assert sorted(sides) == pytest.approx(sorted([cls.length_m, cls.width_m]))
        along = corners[0, :2] - corners[1, :2]            # the long side lies along the block's yaw
        assert abs(math.remainder(math.atan2(along[1], along[0]) - block.yaw_rad, math.pi)) < 1e-9
        assert outline.rgba[:3] == markers.CLASS_COLOURS_RGB[cls.index]
        assert label.kind == "text" and label.text == f"{block.class_name} {block.confidence:.2f}"
        assert label.position_m[2] > block.position_m[2] + cls.height_m / 2
    assert len({(s.ns, s.id) for s in shapes}) == len(shapes)


def test_a_block_not_sure_of_its_class_is_ringed_with_its_possible_classes():
    unsure = _block("X1-Y1-Z2", 0.4, 0.4, 0.0, 0.6, ("X1-Y1-Z2", "X1-Y2-Z2-CHAMFER"))
    shapes = markers.block_shapes(FakeResult([unsure]))
    ring, text = [s for s in shapes if s.ns == "not_sure"]
    radii = np.linalg.norm(np.array(ring.points_m)[:, :2], axis=1)
    cls = block_classes.block_class("X1-Y1-Z2")
    assert np.all(radii > 0.5 * math.hypot(cls.length_m, cls.width_m))   # around the whole block
    assert ring.position_m[:2] == unsure.position_m[:2]
    assert text.text == "not sure: X1-Y1-Z2 | X1-Y2-Z2-CHAMFER"


def test_what_vision_held_back_is_circled_with_why_and_long_notes_are_cut():
    note = "its points fit no single class " + "x" * 200
    result = FakeResult([], [TableObject((0.5, 0.5, 0.9), 0.04, note), TableObject((0.2, 0.3, 0.9), 0.03, "")])
    shapes = markers.block_shapes(result)
    circle, text = shapes                                   # the returned object draws nothing here
    assert circle.ns == text.ns == "held_back"
    assert np.allclose(np.linalg.norm(np.array(circle.points_m)[:, :2], axis=1), 0.04)
    assert text.text.startswith("its points fit no single class") and len(text.text) == markers.MAX_TEXT_CHARS


def test_the_slots_and_spots_are_drawn_where_they_are():
    spots = ((0.13, 0.59), (0.2, 0.51))
    shapes = markers.place_shapes(spots)
    slots = [s for s in shapes if s.ns == "slots" and s.kind == "line_strip"]
    names = [s.text for s in shapes if s.ns == "slots" and s.kind == "text"]
    assert names == list(block_classes.CLASS_NAMES)
    for cls, slot in zip(block_classes.BLOCK_CLASSES, slots):
        assert slot.position_m[:2] == pytest.approx(cls.slot_position_m()[:2])
        assert slot.position_m[2] == pytest.approx(world.STRIP_TOP_Z_M, abs=0.002)
    look = [s.position_m[:2] for s in shapes if s.ns == "look_again_spots"]
    reject = [s.position_m[:2] for s in shapes if s.ns == "reject_spots"]
    assert look == [pytest.approx(p) for p in spots]
    assert reject == [pytest.approx(p) for p in world.REJECT_SPOTS_XY_M]


def test_strip_blocks_off_their_slot_are_red_and_say_how_far():
    @dataclass
    class StripBlockLike:
        class_name: str
        position_m: tuple
        yaw_rad: float
        fits_slot: bool
        offset_m: float = 0.0
        offset_rad: float = 0.0
        nearest_slot: int = 0

    @dataclass
    class StripResultLike:
        slots: list
        off_slot: list

    on = StripBlockLike("X1-Y1-Z2", (0.045, 0.08, 0.97), 0.0, True)
    off = StripBlockLike("X1-Y2-Z1", (0.16, 0.09, 0.96), 0.1, False, 0.022, math.radians(6), 1)
    shapes = markers.strip_shapes(StripResultLike([on, None, *[None] * 9], [off]))
    outlines = [s for s in shapes if s.kind == "line_strip"]
    assert [s.rgba[:3] for s in outlines] == [markers.class_colour("X1-Y1-Z2"), markers.OFF_SLOT_RGB]
    (text,) = [s for s in shapes if s.kind == "text"]
    assert text.text == "X1-Y2-Z1: 22 mm, 6 deg off slot 1"


def test_class_colours_are_one_per_class_and_distinct():
    assert len(markers.CLASS_COLOURS_RGB) == len(block_classes.CLASS_NAMES)
    c = np.array(markers.CLASS_COLOURS_RGB) * 255
    gaps = [np.abs(a - b).max() for i, a in enumerate(c) for b in c[i + 1:]]
    assert min(gaps) > 24          # the capture check tells them apart at 12 per channel
    assert markers.class_colour("no such class") == markers.HELD_BACK_RGB
