"""Vision of the strip (vision.strip) on frames the PyBullet simulation renders (strip_scene):
blocks set on their slots are found with their class within a few mm and degrees, a block
2 cm off its slot reads 2 cm off, a block 35 mm off its slot is reported off the slots and its
slot reads empty; with the detector's boxes (a perfect detector from the segmentation) and
without any box (the cloud alone). A cloud that shows no strip fails, saying so."""
from __future__ import annotations

import math

import numpy as np
import pytest

from strip_scene import BETWEEN, BETWEEN_DX_M, MOVED, MOVED_DX_M, TURNED, TURNED_RAD, render_strip_scene
from ur5_block_sorter import block_classes, world
from ur5_block_sorter.vision import strip
from ur5_block_sorter.vision.pipeline import VisionPipeline
from ur5_block_sorter.testing.synthetic import SegmentationOracle

pytestmark = pytest.mark.timeout(240)


class NoBoxes:
    """A detector that sees nothing: the strip is read from the cloud alone."""

    def predict(self, image_rgb):
        return []


#: per depth noise (m): the largest centre (m) and yaw (deg) error of a block. (At 7 mm, the
#: course simulator's, the depth median bridges the 25-28 mm gaps between the far slots'
#: blocks, seen along the strip, and two neighbours read as one unknown object: not yet met.)
TOLERANCES = {0.002: (0.004, 3.0)}


@pytest.fixture(scope="module", params=sorted(TOLERANCES), ids=["noise_2mm"])
def scene(request):
    """(frame, truth, (centre tolerance m, yaw tolerance deg))."""
    return render_strip_scene(request.param) + (TOLERANCES[request.param],)


def _read(frame, detector) -> strip.StripResult:
    pipe = VisionPipeline(detector)
    try:
        return strip.read_strip(pipe, frame.rgb, frame.points_cam, frame.intrinsics)
    finally:
        pipe.close()


def _errors(block: strip.StripBlock, truth) -> tuple[float, float]:
    """(centre error m, yaw error deg) of a read block against its class's true pose."""
    _, position, yaw = next(t for t in truth if t[0] == block.class_name)
    sym = block_classes.block_class(block.class_name).yaw_symmetry_rad
    return (math.hypot(block.position_m[0] - position[0], block.position_m[1] - position[1]),
            math.degrees(block_classes.yaw_error_rad(block.yaw_rad, yaw, sym)))


@pytest.mark.parametrize("boxes", [True, False], ids=["detector_boxes", "cloud_alone"])
def test_blocks_on_their_slots_are_found_with_class_and_pose(scene, boxes):
    frame, truth, (tol_m, tol_deg) = scene
    detector = SegmentationOracle(frame.segmentation, [t[0] for t in truth]) if boxes else NoBoxes()
    result = _read(frame, detector)
    assert len(result.slots) == len(block_classes.CLASS_NAMES)
    centre_err, yaw_err = [], []
    for k, (name, block) in enumerate(zip(block_classes.CLASS_NAMES, result.slots)):
        if name == BETWEEN:
            assert block is None, block    # its block stands 35 mm off it
            continue
        assert block is not None and block.class_name == name and block.nearest_slot == k, (k, block)
        cls = block_classes.block_class(name)
        assert block.position_m[2] == pytest.approx(world.STRIP_TOP_Z_M + cls.height_m / 2)
        c, y = _errors(block, truth)
        centre_err.append(c)
        yaw_err.append(y)
        assert c <= tol_m and y <= tol_deg, (name, c, y)
        if boxes:
            assert block.rule in ("box", "slot_class") and block.fit_rms_m < 0.0025
    assert np.median(centre_err) <= tol_m / 2 and np.median(yaw_err) <= tol_deg / 3


def test_offsets_from_the_slots_are_measured(scene):
    frame, truth, (tol_m, tol_deg) = scene
    result = _read(frame, SegmentationOracle(frame.segmentation, [t[0] for t in truth]))
    by_class = {b.class_name: b for b in result.slots if b is not None}
    moved = by_class[MOVED]
    assert moved.offset_m == pytest.approx(MOVED_DX_M, abs=tol_m)
    assert math.degrees(moved.offset_rad) <= tol_deg
    turned = by_class[TURNED]
    assert turned.offset_m <= tol_m
    assert math.degrees(turned.offset_rad) == pytest.approx(math.degrees(TURNED_RAD), abs=tol_deg)
    for name, block in by_class.items():
        if name not in (MOVED, TURNED):
            assert block.offset_m <= tol_m and math.degrees(block.offset_rad) <= tol_deg, block


def test_a_block_beyond_its_slot_is_reported_off_the_slots(scene):
    frame, truth, (tol_m, _) = scene
    result = _read(frame, SegmentationOracle(frame.segmentation, [t[0] for t in truth]))
    assert [b.class_name for b in result.off_slot] == [BETWEEN]
    off = result.off_slot[0]
    k = block_classes.block_class(BETWEEN).index
    assert off.nearest_slot == k
    assert off.offset_m == pytest.approx(BETWEEN_DX_M, abs=tol_m)
    assert _errors(off, truth)[0] <= tol_m


def test_a_cloud_without_the_strip_fails_saying_so(scene):
    frame, _, _ = scene
    blank = np.full_like(frame.points_cam, np.nan)
    with pytest.raises(ValueError, match="too little of the strip"):
        _read(type(frame)(**{**frame.__dict__, "points_cam": blank}), NoBoxes())
    with pytest.raises(ValueError, match="1280x720 but the image is 640x720"):
        pipe = VisionPipeline(NoBoxes())
        try:
            strip.read_strip(pipe, frame.rgb[:, :640], frame.points_cam, frame.intrinsics)
        finally:
            pipe.close()


def test_a_box_of_a_longer_class_on_a_slot_is_read_as_the_slot_class_that_explains_the_points(scene):
    """The network may box a block as a longer class whose rectangle holds its points (the far
    end hidden): on a slot whose own class fits the points in full, the slot's class is read."""
    import dataclasses

    frame, truth, (tol_m, tol_deg) = scene
    oracle = SegmentationOracle(frame.segmentation, [t[0] for t in truth])
    oracle.detections = [dataclasses.replace(d, class_name="X1-Y3-Z2") if d.class_name == "X1-Y2-Z2" else d
                         for d in oracle.detections]
    block = _read(frame, oracle).slots[block_classes.block_class("X1-Y2-Z2").index]
    assert block is not None and block.class_name == "X1-Y2-Z2" and block.rule == "slot_class"
    assert len(block.possible_classes) == 2         # the class the box led to is kept second
    c, y = _errors(block, truth)
    assert c <= tol_m and y <= tol_deg


def test_blocks_standing_on_their_slots_fit_them_the_moved_one_does_not(scene):
    frame, truth, _ = scene
    result = _read(frame, SegmentationOracle(frame.segmentation, [t[0] for t in truth]))
    by_class = {b.class_name: b for b in list(result.slots) + list(result.off_slot) if b is not None}
    assert not by_class[MOVED].fits_slot                  # 2 cm off its slot: its points say so
    assert not by_class[BETWEEN].fits_slot                # 35 mm off, on no slot
    fitting = [name for name, b in by_class.items() if b.fits_slot]
    assert len(fitting) >= 7, fitting                     # of the 8 that stand on their slots


def test_fits_slot_reads_the_points_against_the_slots_footprint():
    k = block_classes.block_class("X1-Y3-Z2-FILLET").index
    cls = block_classes.BLOCK_CLASSES[k]
    centre = strip.slot_centre_xy(k)
    rng = np.random.default_rng(0)
    # points over the block's footprint standing in its slot (long side along world y)
    pts = np.column_stack([centre[0] + rng.uniform(-cls.width_m / 2, cls.width_m / 2, 2000),
                           centre[1] + rng.uniform(-cls.length_m / 2, cls.length_m / 2, 2000),
                           np.zeros(2000)])
    assert strip.fits_slot(pts, k)
    assert strip.fits_slot(pts + [0.0, 0.006, 0.0], k)        # 6 mm off: within the tolerance
    assert not strip.fits_slot(pts + [0.0, 0.016, 0.0], k)    # 16 mm along its length
    assert not strip.fits_slot(pts + [0.015, 0.0, 0.0], k)    # 15 mm along the strip
    assert not strip.fits_slot(pts[:, :][np.abs(pts[:, 1] - centre[1]) < 0.01], k)   # a fragment
