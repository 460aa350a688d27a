"""Fusion of zed blocks with detector boxes (report section 1.3), alone and through the pipeline
on synthetic clouds with a perfect (or deliberately wrong) detector."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes
from ur5_block_sorter.camera_model import Intrinsics
from ur5_block_sorter.vision import fusion
from ur5_block_sorter.vision.pipeline import PipelineConfig, VisionPipeline
from ur5_block_sorter.testing.synthetic import (OracleDetector, SynthBlock, SynthDetection,
                                               box_of_block, render)

pytestmark = pytest.mark.timeout(120)

W, H = 1280, 720
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _cand(k, status="linked", conf=0.9, sides_ok=True, one_side=False, x=0.5, centre=(0.5, 0.5)):
    link = fusion.Link(0 if status == "linked" else None, status)
    return fusion.Candidate(k, link, "X1-Y2-Z2" if status == "linked" else None, conf,
                            np.array(centre) if centre is not None else None, 0.0, sides_ok, one_side, x)


def test_centre_inside_one_box_links_to_it():
    quads = [SQUARE, SQUARE + [2.0, 0.0]]
    (link,) = fusion.link_blocks([np.array([2.5, 0.5])], quads)
    assert link.status == "linked" and link.box_index == 1


def test_centre_inside_two_boxes_is_held_back():
    quads = [SQUARE, SQUARE + [0.5, 0.0]]
    (link,) = fusion.link_blocks([np.array([0.75, 0.5])], quads)
    assert link.status == "ambiguous" and link.box_index is None and link.boxes_containing == [0, 1]


def test_centre_in_no_box_has_no_class():
    (link,) = fusion.link_blocks([np.array([5.0, 5.0])], [SQUARE])
    assert link.status == "no_box" and link.box_index is None


def test_point_in_quad_takes_either_winding():
    assert fusion.point_in_quad(np.array([0.5, 0.5]), SQUARE[::-1])
    assert not fusion.point_in_quad(np.array([1.5, 0.5]), SQUARE[::-1])


def test_well_detected_needs_confidence_above_threshold_and_matching_sides():
    cands = [_cand(0, conf=0.9), _cand(1, conf=0.6), _cand(2, sides_ok=False), _cand(3, status="ambiguous")]
    chosen, rule = fusion.select_blocks(cands)
    assert rule == "well_detected" and [c.cluster_index for c in chosen] == [0]


def test_special_cases_choose_the_block_nearest_the_camera():
    # Nothing well detected: a low-confidence block with matching sides and a one-side block;
    # the one with the smaller vertex x wins, alone.
    cands = [_cand(0, conf=0.5, x=0.6), _cand(1, one_side=True, x=0.3), _cand(2, conf=0.5, sides_ok=False, x=0.1)]
    chosen, rule = fusion.select_blocks(cands)
    assert rule == "special_one_side" and [c.cluster_index for c in chosen] == [1]
    chosen, rule = fusion.select_blocks([cands[0], cands[2]])
    assert rule == "special_low_confidence" and [c.cluster_index for c in chosen] == [0]
    chosen, rule = fusion.select_blocks([cands[2], _cand(3, status="ambiguous", x=0.0)])
    assert chosen == [] and rule == "none"


def test_box_corners_through_the_cloud_enclose_the_block_centre():
    block = SynthBlock("X1-Y3-Z2", 0.7, 0.3, 0.8)
    frame = render([block])
    box = box_of_block(block, frame.intrinsics)
    quad = fusion.box_quad_world(box, frame.points_cam, 0.879, frame.intrinsics)
    assert fusion.point_in_quad(np.array([block.x_m, block.y_m]), quad)
    # A NaN corner falls back on the pinhole ray of the box's corner (not of the pixel's centre)
    # and gives the same corner within the pixel's footprint (up to 8 mm along world x far away).
    cloud_nan = frame.points_cam.copy()
    cloud_nan[int(round(box[1])), int(round(box[0]))] = np.nan
    quad2 = fusion.box_quad_world(box, cloud_nan, 0.879, frame.intrinsics)
    assert np.allclose(quad, quad2, atol=0.008)


SCENE = [SynthBlock("X1-Y2-Z2", 0.30, 0.35, 0.4), SynthBlock("X1-Y4-Z2", 0.55, 0.60, -0.3),
         SynthBlock("X2-Y2-Z2-FILLET", 0.75, 0.40, 1.0), SynthBlock("X1-Y1-Z2", 0.45, 0.50, 0.2)]


@pytest.fixture(scope="module")
def scene_frame():
    return render(SCENE, noise_sigma_m=0.002, rng=np.random.default_rng(21))


def _run(frame, detector, method="fit", **config):
    pipe = VisionPipeline(detector, PipelineConfig(method=method, **config))
    try:
        return pipe.process(frame.rgb, frame.points_cam, frame.intrinsics)
    finally:
        pipe.close()


def _nearest(block_estimate, blocks):
    d = [math.hypot(block_estimate.position_m[0] - b.x_m, block_estimate.position_m[1] - b.y_m) for b in blocks]
    return blocks[int(np.argmin(d))], min(d)


@pytest.mark.parametrize("method", ["fit", "report"])
def test_pipeline_returns_every_well_seen_block_with_z_from_its_class(scene_frame, method):
    result = _run(scene_frame, OracleDetector(SCENE, W, H), method)
    assert result.rule == "well_detected" and not result.finished
    assert len(result.blocks) >= (4 if method == "fit" else 3)
    for est in result.blocks:
        truth, dist = _nearest(est, SCENE)
        assert est.class_name == truth.class_name
        assert dist < (0.002 if method == "fit" else 0.005)
        assert est.position_m[2] == pytest.approx(block_classes.block_class(truth.class_name).rest_centre_z_m)
        assert math.degrees(block_classes.yaw_error_rad(est.yaw_rad, truth.yaw_rad,
                                                        truth.cls.yaw_symmetry_rad)) < 3.0


def _loose_box(frame, name: str, conf: float = 0.7) -> SynthDetection:
    """A box around blocks 0 and 3 together: both their centres lie inside two boxes."""
    b0 = box_of_block(SCENE[0], frame.intrinsics)
    b3 = box_of_block(SCENE[3], frame.intrinsics)
    return SynthDetection(name, conf, (min(b0[0], b3[0]), min(b0[1], b3[1]), max(b0[2], b3[2]), max(b0[3], b3[3])))


def test_block_under_two_boxes_waits_for_a_later_round(scene_frame):
    result = _run(scene_frame, OracleDetector(SCENE, W, H, extra=[_loose_box(scene_frame, "X1-Y4-Z2")]), "report")
    names = sorted(b.class_name for b in result.blocks)
    assert names == sorted([SCENE[1].class_name, SCENE[2].class_name])
    held = [c.candidate.link.status for c in result.clusters]
    assert held.count("ambiguous") == 2


def test_fit_resolves_two_boxes_when_one_class_fits_the_footprint(scene_frame):
    # The loose box says X1-Y4: it fits neither block, so each keeps the class of its own box.
    result = _run(scene_frame, OracleDetector(SCENE, W, H, extra=[_loose_box(scene_frame, "X1-Y4-Z2")]))
    assert len(result.blocks) == 4
    assert sorted(c.candidate.link.status for c in result.clusters).count("resolved") == 2
    for est in result.blocks:
        truth, dist = _nearest(est, SCENE)
        assert est.class_name == truth.class_name and dist < 0.002


def test_fit_holds_back_when_two_fitting_boxes_disagree_on_the_class(scene_frame):
    # A CHAMFER box has the footprint and height of block 0 (X1-Y2-Z2) and covers it too: with
    # the top's shape left out of the check, both classes fit its points. Which is right?
    result = _run(scene_frame, OracleDetector(SCENE, W, H, extra=[_loose_box(scene_frame, "X1-Y2-Z2-CHAMFER")]),
                  top_shape_check=False)
    statuses = {_nearest_cluster(c, SCENE): c.candidate.link.status for c in result.clusters}
    assert statuses[0] == "ambiguous"
    assert all(_nearest(b, SCENE)[0] is not SCENE[0] for b in result.blocks)


def test_top_shape_resolves_two_boxes_of_one_footprint(scene_frame):
    # The same two boxes with the top checked: block 0's flat top (no low end) fits only the
    # X1-Y2-Z2 box, so the block is returned with that class.
    result = _run(scene_frame, OracleDetector(SCENE, W, H, extra=[_loose_box(scene_frame, "X1-Y2-Z2-CHAMFER")]))
    statuses = {_nearest_cluster(c, SCENE): c.candidate.link.status for c in result.clusters}
    assert statuses[0] == "resolved"
    (est,) = [b for b in result.blocks if _nearest(b, SCENE)[0] is SCENE[0]]
    assert est.class_name == "X1-Y2-Z2" and _nearest(est, SCENE)[1] < 0.002


def _nearest_cluster(info, blocks) -> int:
    d = [math.hypot(info.reference_xy[0] - b.x_m, info.reference_xy[1] - b.y_m) for b in blocks]
    return int(np.argmin(d))


def test_wrong_class_with_mismatched_sides_is_not_returned(scene_frame):
    # The detector calls the X1-Y1 an X1-Y4: the measured sides contradict it.
    det = OracleDetector(SCENE, W, H, overrides={3: ("X1-Y4-Z2", 0.9)})
    result = _run(scene_frame, det)
    assert all(_nearest(b, SCENE)[0] is not SCENE[3] for b in result.blocks)
    assert len(result.blocks) == 3


def test_low_confidence_only_returns_the_block_nearest_the_camera(scene_frame):
    det = OracleDetector(SCENE, W, H, confidence=0.5)
    for method in ("fit", "report"):
        result = _run(scene_frame, det, method)
        assert result.rule == "special_low_confidence", method
        assert len(result.blocks) == 1
        truth, dist = _nearest(result.blocks[0], SCENE)
        assert truth is SCENE[0] and dist < 0.005  # x = 0.30 is the nearest the camera


def test_single_side_block_is_returned_by_the_special_case_of_the_report_method():
    block = SynthBlock("X1-Y4-Z1", 0.5, 0.59, 0.0)
    frame = render([block], noise_sigma_m=0.002, rng=np.random.default_rng(22))
    result = _run(frame, OracleDetector([block], W, H), "report")
    assert result.rule == "special_one_side" and len(result.blocks) == 1
    assert _nearest(result.blocks[0], [block])[1] < 0.004
    result = _run(frame, OracleDetector([block], W, H), "fit")
    assert result.rule == "well_detected" and _nearest(result.blocks[0], [block])[1] < 0.002


def test_empty_table_is_finished_with_no_block():
    frame = render([], noise_sigma_m=0.002, rng=np.random.default_rng(23))
    result = _run(frame, OracleDetector([], W, H))
    assert result.finished and result.blocks == []


def test_image_and_cloud_of_different_sizes_are_refused(scene_frame):
    pipe = VisionPipeline(OracleDetector([], W, H))
    try:
        with pytest.raises(ValueError, match="same size"):
            pipe.process(scene_frame.rgb[:360], scene_frame.points_cam, scene_frame.intrinsics)
    finally:
        pipe.close()


def test_intrinsics_of_another_image_or_unusable_are_refused(scene_frame):
    pipe = VisionPipeline(OracleDetector([], W, H))
    f = scene_frame
    try:
        with pytest.raises(ValueError, match="intrinsics are of a 640 x 360 image, the image is 1280 x 720"):
            pipe.process(f.rgb, f.points_cam, Intrinsics.zed_left(640, 360))
        with pytest.raises(ValueError, match="intrinsics: focal length fx 0.0 px"):
            pipe.process(f.rgb, f.points_cam, dataclasses.replace(f.intrinsics, fx=0.0))
        with pytest.raises(ValueError, match="must be a camera_model.Intrinsics, got tuple"):
            pipe.process(f.rgb, f.points_cam, (527.0, 527.0, 640.0, 360.0))
    finally:
        pipe.close()


def test_a_detection_started_early_gives_the_same_answer_and_must_be_of_the_same_image(scene_frame):
    det = OracleDetector(SCENE, W, H)
    pipe = VisionPipeline(det)
    f = scene_frame
    try:
        plain = pipe.process(f.rgb, f.points_cam, f.intrinsics)
        early = pipe.process(f.rgb, f.points_cam, f.intrinsics, detection=pipe.start_detection(f.rgb))
        assert [(b.class_name, b.position_m, b.yaw_rad) for b in early.blocks] == \
            [(b.class_name, b.position_m, b.yaw_rad) for b in plain.blocks] and plain.blocks
        with pytest.raises(ValueError, match="another image"):
            pipe.process(f.rgb, f.points_cam, f.intrinsics, detection=pipe.start_detection(f.rgb.copy()))
    finally:
        pipe.close()


def test_plausible_fit_is_the_last_special_case_and_needs_confidence():
    partial = _cand(0, sides_ok=False, x=0.2)
    partial.plausible = True
    chosen, rule = fusion.select_blocks([partial, _cand(1, conf=0.5, sides_ok=False, x=0.1)])
    assert rule == "special_plausible_fit" and chosen == [partial]
    partial.confidence = 0.5
    assert fusion.select_blocks([partial]) == ([], "none")


def test_class_of_another_height_is_not_returned(scene_frame):
    # The detector calls the X1-Y2-Z2 (38 mm tall) an X1-Y2-Z1 (19 mm): same footprint, wrong height.
    result = _run(scene_frame, OracleDetector(SCENE, W, H, overrides={0: ("X1-Y2-Z1", 0.9)}))
    assert all(_nearest(b, SCENE)[0] is not SCENE[0] for b in result.blocks)
    assert len(result.blocks) == 3


def test_box_reaching_above_the_horizon_holds_no_block_and_fails_nothing(scene_frame):
    sky = SynthDetection("X1-Y1-Z2", 0.9, (600.0, 0.0, 700.0, 40.0))
    assert fusion.box_quad_world(sky.box_xyxy, scene_frame.points_cam, 0.879, scene_frame.intrinsics) is None
    result = _run(scene_frame, OracleDetector(SCENE, W, H, extra=[sky]))
    assert len(result.blocks) == 4


def test_fit_names_a_misclassified_block_when_only_one_class_fits_its_points():
    # Alone on the table, an X1-Y1-Z2 called X1-Y4-Z2: no well-detected block, no report's
    # special case; of the 11 classes only X1-Y1-Z2 fits the cluster (footprint and height).
    lone = [SynthBlock("X1-Y1-Z2", 0.45, 0.50, 0.2)]
    frame = render(lone, noise_sigma_m=0.002, rng=np.random.default_rng(5))
    result = _run(frame, OracleDetector(lone, W, H, overrides={0: ("X1-Y4-Z2", 0.9)}))
    assert result.rule == "special_geometry_class"
    assert [b.class_name for b in result.blocks] == ["X1-Y1-Z2"]
    assert _nearest(result.blocks[0], lone)[1] < 0.002
    # The report's method keeps the report's rules: nothing is returned.
    assert _run(frame, OracleDetector(lone, W, H, overrides={0: ("X1-Y4-Z2", 0.9)}), "report").blocks == []


def test_fit_does_not_name_a_block_whose_footprint_several_classes_share():
    # An X1-Y2-Z2 called X1-Y4-Z2, the top's shape left out: X1-Y2-Z2, its CHAMFER and its
    # TWINFILLET all fit its points, so the cloud cannot name it: it is returned, not sure, with
    # all three possible (the client looks at it again), never as a class it is sure of.
    lone = [SynthBlock("X1-Y2-Z2", 0.45, 0.50, 0.2)]
    frame = render(lone, noise_sigma_m=0.002, rng=np.random.default_rng(6))
    result = _run(frame, OracleDetector(lone, W, H, overrides={0: ("X1-Y4-Z2", 0.9)}), top_shape_check=False)
    assert result.rule == "special_unsure" and not result.finished
    (got,) = result.blocks
    assert {"X1-Y2-Z2", "X1-Y2-Z2-CHAMFER", "X1-Y2-Z2-TWINFILLET"} <= set(got.possible_classes)
    assert "X1-Y4-Z2" not in got.possible_classes


@pytest.mark.parametrize("true_name, called, yaw", [
    ("X1-Y2-Z2-CHAMFER", "X1-Y2-Z2", 0.3),           # slope towards +x: away from the camera
    ("X1-Y2-Z2-CHAMFER", "X1-Y2-Z2", 0.3 + math.pi),  # slope towards the camera
    ("X1-Y2-Z2", "X1-Y2-Z2-CHAMFER", 1.2),
    ("X1-Y2-Z2-TWINFILLET", "X1-Y2-Z2-CHAMFER", -0.7),
    ("X1-Y2-Z2-CHAMFER", "X1-Y2-Z2-TWINFILLET", 2.0),
    ("X1-Y3-Z2-FILLET", "X1-Y3-Z2", 0.1),
    ("X1-Y3-Z2", "X1-Y3-Z2-FILLET", 0.8),
    ("X2-Y2-Z2-FILLET", "X2-Y2-Z2", 1.9),
    ("X2-Y2-Z2", "X2-Y2-Z2-FILLET", 0.4),
])
def test_top_shape_renames_a_block_the_detector_calls_by_its_sibling(true_name, called, yaw):
    # Same footprint and height, another top: the detected class fails the measurement (its
    # low ends), the one sibling whose top the points show names the block, well detected.
    lone = [SynthBlock(true_name, 0.55, 0.45, yaw)]
    frame = render(lone, noise_sigma_m=0.002, rng=np.random.default_rng(7))
    result = _run(frame, OracleDetector(lone, W, H, overrides={0: (called, 0.9)}))
    assert result.rule == "well_detected"
    assert [b.class_name for b in result.blocks] == [true_name]
    assert result.clusters[0].candidate.renamed_from == called
    assert _nearest(result.blocks[0], lone)[1] < 0.003
    # Without the top check the detector's class stands.
    assert [b.class_name for b in _run(frame, OracleDetector(lone, W, H, overrides={0: (called, 0.9)}),
                                       top_shape_check=False).blocks] == [called]
    truthful = _run(frame, OracleDetector(lone, W, H))
    assert [b.class_name for b in truthful.blocks] == [true_name]
    assert truthful.clusters[0].candidate.renamed_from is None


def test_an_unsure_box_is_not_renamed_by_the_top():
    # Below the report's threshold the box does not vouch for the footprint: no sibling named.
    lone = [SynthBlock("X1-Y2-Z2-CHAMFER", 0.55, 0.45, 0.3 + math.pi)]
    frame = render(lone, noise_sigma_m=0.002, rng=np.random.default_rng(7))
    result = _run(frame, OracleDetector(lone, W, H, overrides={0: ("X1-Y2-Z2", 0.5)}))
    assert result.clusters[0].candidate.renamed_from is None
    assert all(b.class_name != "X1-Y2-Z2" for b in result.blocks)
