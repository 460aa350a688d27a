"""The point-cloud stages of vision on synthetic clouds: boxes ray-cast from the SPEC camera pose.

Covers the slice, DBSCAN, the report's vertex method (both sides seen, one side seen), the
footprint fit, blocks close together, stray points and the empty table."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes, frames, world
from ur5_block_sorter.vision import cloud, clustering, footprint_fit, vertices
from ur5_block_sorter.testing.synthetic import SynthBlock, render

pytestmark = pytest.mark.timeout(120)


def _clusters(frame, source: str = "slice", median_px: int = -1):
    pc = cloud.prepare(frame.points_cam, cloud.CloudConfig(median_px=median_px))
    pts = pc.slice_points if source == "slice" else pc.object_points
    return pc, pts, clustering.cluster_xy(pts)


def _yaw_err_deg(est: float, block: SynthBlock) -> float:
    return math.degrees(block_classes.yaw_error_rad(est, block.yaw_rad, block.cls.yaw_symmetry_rad))


def test_the_table_region_is_where_the_camera_sees_the_table_top():
    from ur5_block_sorter import frames, world
    from ur5_block_sorter.camera_model import Intrinsics
    spec = Intrinsics.zed_left(1280, 720)
    u0, v0, u1, v1 = cloud.table_region(spec, margin_px=0)
    # SPEC.md: at 1280 x 720 the table top spans about u 459-1148, v 274-604; the work area
    # (y >= 0.165: no strip, no slots) is its left part, the tops of far blocks stand higher.
    assert abs(u0 - 424) <= 2 and abs(u1 - 1038) <= 2 and abs(v0 - 250) <= 2 and abs(v1 - 600) <= 2
    # Every place a block can stand (the spawn area, x 0.05-0.95 x y 0.2-0.78, up to a Z2 block's
    # studs) is inside the region.
    corners = np.array([(x, y, world.TABLE_TOP_Z_M + z) for x in (0.05, 0.95) for y in (0.2, 0.78)
                        for z in (0.0, 0.058)])
    uv = spec.project(frames.world_to_camera(corners))
    assert np.all((uv[:, 0] >= u0) & (uv[:, 0] < u1) & (uv[:, 1] >= v0) & (uv[:, 1] < v1))
    # Half the size: half the region; a principal point moved by 40 px moves the region with it.
    h0, hv0, h1, hv1 = cloud.table_region(Intrinsics.zed_left(640, 360), margin_px=0)
    assert abs(h0 - u0 / 2) <= 1 and abs(h1 - u1 / 2) <= 1 and abs(hv0 - v0 / 2) <= 1 and abs(hv1 - v1 / 2) <= 1
    moved = cloud.table_region(Intrinsics(1280, 720, spec.fx, spec.fy, spec.cx + 40, spec.cy), margin_px=0)
    assert moved == (u0 + 40, v0, u1 + 40, v1)


def test_a_camera_that_does_not_see_the_table_is_refused():
    from ur5_block_sorter.camera_model import Intrinsics
    looking_away = Intrinsics(1280, 720, 527.0, 527.0, 5000.0, 360.0)   # principal point far off
    with pytest.raises(ValueError, match="not in this camera's view"):
        cloud.prepare(np.full((720, 1280, 3), np.nan, dtype=np.float32), intrinsics=looking_away)
    with pytest.raises(ValueError, match="intrinsics are of a 640x360"):
        cloud.prepare(np.zeros((720, 1280, 3), np.float32), intrinsics=Intrinsics.zed_left(640, 360))


def test_bad_cloud_shape_is_refused_with_its_shape():
    with pytest.raises(ValueError, match="organised"):
        cloud.prepare(np.zeros((100, 3), dtype=np.float32))
    with pytest.raises(ValueError, match="same size"):
        cloud.check_cloud(np.zeros((10, 20, 3)), width=30, height=10)


def test_empty_table_has_no_cluster_even_at_7mm_noise():
    for sigma in (0.002, 0.007):
        frame = render([], noise_sigma_m=sigma, rng=np.random.default_rng(3))
        _, _, slice_clusters = _clusters(frame, "slice")
        _, _, object_clusters = _clusters(frame, "object")
        assert slice_clusters == [] and object_clusters == []


def test_auto_median_follows_the_measured_noise():
    low = cloud.prepare(render([], noise_sigma_m=0.002).points_cam)
    high = cloud.prepare(render([], noise_sigma_m=0.007).points_cam)
    assert low.median_px == 3 and high.median_px == 5
    assert 0.0005 < low.table_noise_m < 0.002 < high.table_noise_m < 0.006


def test_slice_holds_only_side_faces_of_a_low_block():
    block = SynthBlock("X1-Y2-Z1", 0.5, 0.45, 0.3)
    frame = render([block])
    pc = cloud.prepare(frame.points_cam)
    z = pc.slice_points[:, 2]
    assert len(z) > 50
    assert z.min() >= 0.874 and z.max() <= 0.884  # below the Z1 top at 0.889


def test_two_visible_sides_give_centre_yaw_and_right_angle():
    block = SynthBlock("X1-Y2-Z2", 0.5, 0.45, 0.5)
    frame = render([block], noise_sigma_m=0.002, rng=np.random.default_rng(1))
    _, pts, clusters = _clusters(frame, "slice")
    assert len(clusters) == 1
    est = vertices.estimate_vertices(pts[clusters[0]])
    assert est.n_sides == 2
    assert np.linalg.norm(est.centre_xy - [block.x_m, block.y_m]) < 0.003
    assert _yaw_err_deg(est.yaw_rad, block) < 2.0
    assert est.accuracy > 0.9
    assert vertices.sides_match(est, block.cls.length_m, block.cls.width_m, 0.012)
    assert not vertices.sides_match(est, 0.124, 0.031, 0.012)  # an X1-Y4 would not fit


def test_side_square_to_the_line_of_sight_is_one_side_completed_by_the_class():
    # Camera at world y = 0.59 looking along +x: a block at y = 0.59 with yaw 0 shows only its
    # short front face; its long faces are edge-on.
    block = SynthBlock("X1-Y4-Z1", 0.5, 0.59, 0.0)
    frame = render([block], noise_sigma_m=0.002, rng=np.random.default_rng(2))
    _, pts, clusters = _clusters(frame, "slice")
    assert len(clusters) == 1
    est = vertices.estimate_vertices(pts[clusters[0]])
    assert est.n_sides == 1 and est.centre_xy is None
    assert abs(est.side_lengths_m[0] - 0.031) < 0.006
    pose = vertices.one_side_pose(est, block.cls.length_m, block.cls.width_m, 0.012)
    assert pose is not None
    centre, yaw = pose
    assert np.linalg.norm(centre - [block.x_m, block.y_m]) < 0.004
    assert _yaw_err_deg(yaw, block) < 3.0
    # A class whose sides are all longer than what is seen does not match.
    assert vertices.one_side_pose(est, 0.124, 0.062, 0.012) is None


def test_two_blocks_12mm_apart_are_two_clusters():
    a = SynthBlock("X1-Y2-Z2", 0.5, 0.40, 0.0)
    b = SynthBlock("X1-Y2-Z2", 0.5, 0.40 + 0.031 + 0.012, 0.0)
    frame = render([a, b], noise_sigma_m=0.002, rng=np.random.default_rng(4))
    for source in ("slice", "object"):
        _, pts, clusters = _clusters(frame, source)
        assert len(clusters) == 2, source
        centres = sorted(pts[c][:, 1].mean() for c in clusters)
        assert centres[0] < 0.42 < centres[1]


def test_stray_points_add_no_block():
    blocks = [SynthBlock("X1-Y3-Z2", 0.35, 0.5, 1.0), SynthBlock("X2-Y2-Z2", 0.7, 0.35, 0.2)]
    frame = render(blocks, noise_sigma_m=0.002, rng=np.random.default_rng(5), stray_points=400)
    for source in ("slice", "object"):
        _, _, clusters = _clusters(frame, source)
        assert len(clusters) == 2, source


#: Gap between two blocks' half lengths along their centre line, as the simulation's spawner
#: prefers (SimConfig.min_gap_m): at 7 mm of depth noise two blocks much
#: closer than that can merge into one cluster (which vision then holds back, unclassified).
SCENE_GAP_M = 0.03


def _random_scene(rng: np.random.Generator, n: int = 8) -> list[SynthBlock]:
    blocks: list[SynthBlock] = []
    while len(blocks) < n:
        cls = block_classes.BLOCK_CLASSES[int(rng.integers(11))]
        cand = SynthBlock(cls.name, rng.uniform(0.08, 0.92), rng.uniform(0.22, 0.72), rng.uniform(-math.pi, math.pi))
        if all(math.hypot(cand.x_m - o.x_m, cand.y_m - o.y_m) > (cls.length_m + o.cls.length_m) / 2 + SCENE_GAP_M
               for o in blocks):
            blocks.append(cand)
    return blocks


def _fit_errors(frame, blocks):
    _, pts, clusters = _clusters(frame, "object")
    errs, yaws, report_errs = [], [], []
    pc = cloud.prepare(frame.points_cam)
    in_slice = pc.in_slice[pc.is_object]
    for c in clusters:
        p = pts[c]
        d = [math.hypot(*(p[:, :2].mean(axis=0) - [b.x_m, b.y_m])) for b in blocks]
        block = blocks[int(np.argmin(d))]
        fit = footprint_fit.fit_footprint(p, block.cls.length_m, block.cls.width_m,
                                          footprint_fit.side_band_height_m(block.cls))
        errs.append(np.linalg.norm(fit.centre_xy - [block.x_m, block.y_m]))
        yaws.append(_yaw_err_deg(fit.yaw_rad, block))
        est = vertices.estimate_vertices(p[in_slice[c]])
        if est.n_sides == 2:
            report_errs.append(np.linalg.norm(est.centre_xy - [block.x_m, block.y_m]))
    return np.array(errs), np.array(yaws), np.array(report_errs), len(clusters)


def test_footprint_fit_is_sub_millimetre_and_beats_the_vertex_method():
    rng = np.random.default_rng(11)
    blocks = _random_scene(rng)
    frame = render(blocks, noise_sigma_m=0.002, rng=rng)
    errs, yaws, report_errs, n = _fit_errors(frame, blocks)
    assert n == len(blocks)
    assert np.median(errs) < 0.001 and errs.max() < 0.003
    assert np.median(yaws) < 0.5 and yaws.max() < 2.0
    assert np.median(errs) < np.median(report_errs)


def test_footprint_fit_at_7mm_noise_stays_within_the_targets():
    rng = np.random.default_rng(12)
    blocks = _random_scene(rng)
    frame = render(blocks, noise_sigma_m=0.007, rng=rng)
    errs, yaws, _, n = _fit_errors(frame, blocks)
    assert n == len(blocks)
    assert np.median(errs) < 0.002 and np.percentile(errs, 95) < 0.005
    assert np.median(yaws) < 1.0


def test_ray_weights_trust_a_grazing_face_more_than_one_seen_head_on():
    # A block at the origin, yaw 0: its +x face has the normal (1, 0).
    half = np.array([0.031, 0.0155])
    xy = np.array([[0.031, 0.0], [0.031, 0.0]])
    head_on = np.array([[1.0, 0.0], [0.0, 1.0]])      # ray xy parts: along the normal, along the face
    is_side = np.array([True, True])
    _, _, w = footprint_fit._residuals_and_jacobian(np.zeros(3), xy, is_side, half, head_on)
    floor = footprint_fit.RAY_WEIGHT_FLOOR
    assert w[0] == pytest.approx(1 / (1 + floor ** 2)) and w[1] == pytest.approx(1 / floor ** 2)
    _, _, unweighted = footprint_fit._residuals_and_jacobian(np.zeros(3), xy, is_side, half)
    assert unweighted is None   # all alike


def test_refining_along_the_camera_rays_lowers_the_yaw_error_at_7mm_noise():
    """Depth noise moves points along their rays: weighted by that, the same points give a
    better yaw than the plain fit they start from (six synthetic scenes of 8 blocks)."""
    plain, refined = [], []
    for seed in (20, 23, 28, 29, 31, 33):   # the scenes of 20-33 where each block is one cluster
        rng = np.random.default_rng(seed)
        blocks = _random_scene(rng)
        frame = render(blocks, noise_sigma_m=0.007, rng=rng)
        _, pts, clusters = _clusters(frame, "object")
        assert len(clusters) == len(blocks)
        for c in clusters:
            p = pts[c]
            block = blocks[int(np.argmin([math.hypot(*(p[:, :2].mean(axis=0) - [b.x_m, b.y_m])) for b in blocks]))]
            band = footprint_fit.side_band_height_m(block.cls)
            fit = footprint_fit.fit_footprint(p, block.cls.length_m, block.cls.width_m, band)
            _, yaw = footprint_fit.refine_along_rays(p, block.cls.length_m, block.cls.width_m, band,
                                                     fit.centre_xy, fit.yaw_rad, frames.WORLD_P_CAMERA)
            plain.append(_yaw_err_deg(fit.yaw_rad, block))
            refined.append(_yaw_err_deg(yaw, block))
    assert np.mean(refined) < 0.9 * np.mean(plain)
    assert max(refined) < max(plain)


def test_fit_of_a_square_block_reports_extents_of_its_sides():
    block = SynthBlock("X2-Y2-Z2", 0.45, 0.5, 0.4)
    frame = render([block], noise_sigma_m=0.002, rng=np.random.default_rng(6))
    _, pts, clusters = _clusters(frame, "object")
    fit = footprint_fit.fit_footprint(pts[clusters[0]], 0.062, 0.062, 0.038 - 0.004)
    assert fit.sides_match(0.062, 0.062, 0.012)
    assert not fit.sides_match(0.124, 0.031, 0.012)
    assert _yaw_err_deg(fit.yaw_rad, block) < 1.0


def test_fit_refuses_too_few_points():
    with pytest.raises(ValueError, match="at least 5 points"):
        footprint_fit.fit_footprint(np.zeros((3, 3)), 0.062, 0.031, 0.03)


def test_the_3x3_solve_matches_numpy():
    rng = np.random.default_rng(2)
    for _ in range(20):
        m = rng.normal(size=(3, 3))
        h, g = m @ m.T + 0.1 * np.eye(3), rng.normal(size=3)
        assert np.allclose(footprint_fit._solve3(h, g), np.linalg.solve(h, g), rtol=1e-9, atol=1e-12)


def test_fit_jacobian_matches_finite_differences():
    rng = np.random.default_rng(8)
    xy = rng.uniform(-0.05, 0.05, size=(200, 2))
    is_side = rng.random(200) < 0.5
    half = np.array([0.031, 0.0155])
    params = np.array([0.004, -0.003, 0.3])
    r, jac, _ = footprint_fit._residuals_and_jacobian(params, xy, is_side, half)
    for k, step in enumerate((1e-7, 1e-7, 1e-6)):
        p = params.copy()
        p[k] += step
        r2, _, _ = footprint_fit._residuals_and_jacobian(p, xy, is_side, half)
        numeric = (r2 - r) / step
        close = np.abs(numeric - jac[:, k]) < 1e-3
        assert close.mean() > 0.97  # all but points sitting on a kink of the distance


def test_fit_of_a_block_whose_far_part_is_hidden_finds_its_centre():
    """A far X1-Y3-Z2-FILLET (e2e seed 6) shows its near end face, the near 60 % of one long side
    and of its top: its studs hide the fillet behind them. Started from the visible part's centre
    the fit stopped 17 mm short; it also starts from there moved by the hidden length."""
    cls = block_classes.block_class("X1-Y3-Z2-FILLET")
    length, width = cls.length_m, cls.width_m
    rng = np.random.default_rng(3)
    z0 = world.TABLE_TOP_Z_M
    # block frame: x along the long side from the near end (x = 0) on
    end = np.column_stack([np.zeros(60), rng.uniform(-width / 2, width / 2, 60), rng.uniform(0.005, 0.03, 60)])
    side = np.column_stack([rng.uniform(0, 0.6 * length, 60), np.full(60, -width / 2), rng.uniform(0.005, 0.03, 60)])
    top = np.column_stack([rng.uniform(0, 0.6 * length, 200), rng.uniform(-width / 2, width / 2, 200),
                           np.full(200, cls.height_m)])
    local = np.vstack([end, side, top]) + rng.normal(0, 0.0005, (320, 3)) * [1, 1, 0]
    yaw, centre = 0.17, np.array([0.673, 0.648])
    c, s = math.cos(yaw), math.sin(yaw)
    near_end = centre - length / 2 * np.array([c, s])
    xy = local[:, :2] @ np.array([[c, s], [-s, c]]) + near_end
    pts = np.column_stack([xy, local[:, 2] + z0])
    fit = footprint_fit.fit_footprint(pts, length, width, footprint_fit.side_band_height_m(cls))
    assert np.hypot(*(fit.centre_xy - centre)) < 0.002
    assert abs(math.degrees(block_classes.yaw_error_rad(fit.yaw_rad, yaw, math.pi))) < 1.0
