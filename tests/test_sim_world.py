"""SimWorld without ROS: scenes, the arm's servo, malformed commands, the camera."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes, frames, world
from ur5_block_sorter.sim import CommandError, SimConfig, SimWorld, spawner
from ur5_block_sorter.camera_model import Intrinsics


@pytest.fixture(scope="module")
def sim():
    # The module's one EGL world: PyBullet's EGL plugin keeps one window for the process, and
    # closing a second EGL world destroys it under this one (extra worlds use the tiny renderer).
    w = SimWorld(SimConfig(depth_noise_sigma_m=0.002))
    yield w
    w.close()


def _scene_tuple(states):
    return [(s.class_name, tuple(np.round(s.position_m, 6)), round(s.yaw_rad, 6), s.colour_rgba)
            for s in states]


def test_the_same_seed_gives_the_same_scene_in_a_fresh_world(sim):
    a = sim.reset(seed=5, n_blocks=8)
    other = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    try:
        b = other.reset(seed=5, n_blocks=8)
    finally:
        other.close()
    assert _scene_tuple(a) == _scene_tuple(b)
    assert _scene_tuple(sim.reset(seed=5, n_blocks=8)) == _scene_tuple(a)
    assert _scene_tuple(sim.reset(seed=6, n_blocks=8)) != _scene_tuple(a)


def test_random_classes_are_distinct_up_to_eleven_and_repeat_beyond():
    rng = np.random.default_rng(0)
    for n in (1, 8, 11):
        names = spawner.choose_classes(rng, n)
        assert len(set(names)) == n
    assert len(spawner.choose_classes(rng, 15)) == 15


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_spawned_blocks_are_upright_apart_and_reachable(sim, seed):
    states = sim.reset(seed=seed, n_blocks=11)
    corners = []
    for s in states:
        cls = block_classes.block_class(s.class_name)
        assert s.tilt_rad < 0.01
        assert s.position_m[2] == pytest.approx(cls.rest_centre_z_m, abs=1.5e-3)
        x, y = s.position_m[:2]
        assert 0.05 <= x <= 0.95 and 0.2 <= y <= 0.75
        assert math.hypot(x - world.BASE_AXIS_XY_M[0], y - world.BASE_AXIS_XY_M[1]) >= 0.12
        c = spawner.footprint_corners(cls.length_m, cls.width_m, x, y, s.yaw_rad)
        assert c[:, 0].min() > 0.0 and c[:, 0].max() < 1.0 and c[:, 1].max() < 0.8
        assert c[:, 1].min() > world.STRIP_CENTRE_M[1] + world.STRIP_SIZE_M[1] / 2
        corners.append(c)
    for i in range(len(corners)):
        for j in range(i):
            assert spawner.rectangles_apart(corners[i], corners[j], 0.0099)


def test_given_classes_are_spawned_in_order_and_unknown_ones_refused(sim):
    names = ["X2-Y2-Z2", "X1-Y1-Z2", "X1-Y1-Z2"]
    assert [s.class_name for s in sim.reset(seed=1, classes=names)] == names
    before = _scene_tuple(sim.ground_truth())
    with pytest.raises(ValueError, match="unknown block class"):
        sim.reset(seed=1, classes=["X9-Y9-Z9"])
    with pytest.raises(ValueError, match="unknown block class .red brick"):
        sim.reset(seed=1, classes=["red brick"])
    with pytest.raises(ValueError, match="seed"):
        sim.reset(seed=-3)
    assert _scene_tuple(sim.ground_truth()) == before


def test_a_commanded_configuration_is_reached_within_a_milliradian(sim):
    sim.reset(seed=0, n_blocks=0)
    target = np.array([0.3, -1.2, -1.9, -1.6, -1.4, 2.5])
    fingers = np.array([0.02, 0.04])
    t0 = sim.time_s
    sim.set_arm_command(target, fingers)
    q0 = np.asarray(world.HOME_Q_RAD)
    while sim.arm_moving() and sim.time_s - t0 < 5.0:
        sim.step(1)
    elapsed = sim.time_s - t0
    # The slowest joint sets the pace: no faster than the speed limit allows.
    assert elapsed >= np.abs(target - q0).max() / world.MAX_JOINT_SPEED_RAD_S - 2 * sim.dt
    sim.step(48)
    q, f = sim.arm_state()
    assert np.abs(q - target).max() < 1e-3
    assert np.abs(f - fingers).max() < 5e-4


@pytest.mark.parametrize("q, fingers, reason", [
    ([0.0] * 5, [0.01, 0.01], "6 arm joint"),
    ([0.0] * 6, [0.01], "2 finger"),
    ([0.0, -1.0, float("nan"), 0.0, 0.0, 0.0], [0.01, 0.01], "non-finite"),
    ([0.0, 0.5, 0.0, 0.0, 0.0, 0.0], [0.01, 0.01], "shoulder_lift_joint"),
    ([7.0, -1.0, 0.0, 0.0, 0.0, 0.0], [0.01, 0.01], "shoulder_pan_joint"),
    ([0.0, -1.0, 0.0, 0.0, 0.0, 0.0], [0.01, 0.2], "finger_right_joint"),
])
def test_malformed_commands_are_refused_and_the_arm_stays(sim, q, fingers, reason):
    sim.reset(seed=0, n_blocks=0)
    before, _ = sim.arm_state()
    with pytest.raises(CommandError, match=reason):
        sim.set_arm_command(q, fingers)
    sim.step(60)
    after, _ = sim.arm_state()
    assert not sim.arm_moving()
    assert np.abs(after - before).max() < 1e-4


def test_pinhole_matches_the_rendered_blocks(sim):
    states = sim.reset(seed=2, n_blocks=8)
    frame = sim.capture()
    pin = frame.intrinsics
    assert pin == Intrinsics.zed_left(1280, 720) and sim.intrinsics == pin
    assert (pin.fx, pin.fy, pin.cx, pin.cy) == (pytest.approx(frames.camera_focal_px(1280)),
                                                pytest.approx(frames.camera_focal_px(1280)), 639.5, 359.5)
    import cv2
    for i, s in enumerate(states):
        cls = block_classes.block_class(s.class_name)
        hx, hy, hz = cls.length_m / 2, cls.width_m / 2, cls.height_m / 2
        local = np.array([[a * hx, b * hy, c] for a in (-1, 1) for b in (-1, 1)
                          for c in (-hz, hz + block_classes.STUD_HEIGHT_M)])
        r = np.array([[math.cos(s.yaw_rad), -math.sin(s.yaw_rad), 0],
                      [math.sin(s.yaw_rad), math.cos(s.yaw_rad), 0], [0, 0, 1]])
        uv = pin.project(frames.world_to_camera(local @ r.T + s.position_m)).astype(np.float32)
        hull = cv2.convexHull(uv)
        vs, us = np.nonzero(frame.segmentation == i)
        assert len(us) > 30, f"block {i} hardly visible"
        dist = np.array([cv2.pointPolygonTest(hull, (float(u), float(v)), True) for u, v in zip(us, vs)])
        # Every rendered pixel centre of the block lies inside its projected cuboid (1 px slack)
        assert dist.min() > -1.0, f"block {i}: a pixel {-dist.min():.2f} px outside its projection"
        # ... and the block fills most of the projected hull that is not hidden.
        assert len(us) > 0.5 * cv2.contourArea(hull)


def test_cloud_in_the_world_puts_the_table_at_its_height_and_blocks_at_their_poses(sim):
    states = sim.reset(seed=4, n_blocks=8)
    frame = sim.capture()
    assert frame.points_cam.shape == (720, 1280, 3) and frame.points_cam.dtype == np.float32
    assert frame.rgb.shape == (720, 1280, 3) and frame.rgb.dtype == np.uint8
    p = frames.camera_to_world(frame.points_cam.astype(np.float64))
    seen = ~np.isnan(p[..., 2])
    on_table = seen & (frame.segmentation < 0) & (np.abs(p[..., 2] - 0.87) < 0.05) \
        & (p[..., 0] > 0.02) & (p[..., 0] < 0.98) & (p[..., 1] > 0.2) & (p[..., 1] < 0.78)
    assert on_table.sum() > 50000
    assert np.median(p[on_table][:, 2]) == pytest.approx(0.87, abs=0.002)
    # Depth noise: sigma on camera z, so the table's scatter is near sigma * |dz_world/dz_cam|.
    assert 0.0005 < np.std(p[on_table][:, 2]) < 0.004
    for i, s in enumerate(states):
        cls = block_classes.block_class(s.class_name)
        pts = p[frame.segmentation == i] - s.position_m
        c, si = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        local = pts @ np.array([[c, -si, 0], [si, c, 0], [0, 0, 1]])
        tol = 0.008
        inside = ((np.abs(local[:, 0]) < cls.length_m / 2 + tol)
                  & (np.abs(local[:, 1]) < cls.width_m / 2 + tol)
                  & (local[:, 2] > -cls.height_m / 2 - tol)
                  & (local[:, 2] < cls.height_m / 2 + block_classes.STUD_HEIGHT_M + tol))
        assert inside.mean() > 0.99, f"block {i} ({s.class_name}): points off its pose"
    assert np.isnan(frame.points_cam[0, 0]).all()      # sky in the top-left corner


def test_course_depth_noise_is_selectable_and_capture_rng_jitters_the_view(sim):
    sim.reset(seed=3, n_blocks=4)
    # the tiny renderer: PyBullet's EGL plugin keeps one window for the process, and closing a
    # second EGL world destroys it under the first (the module's world renders after this test)
    noisy = SimWorld(SimConfig(depth_noise_sigma_m=0.007, image_width=320, image_height=180, renderer="tiny"))
    try:
        noisy.reset(seed=3, n_blocks=4)
        a = noisy.capture()
        noisy.push_block(0, (0.0, 0.0, 0.0))   # an event of the scene (the block does not move): new noise
        b = noisy.capture()
        dz = (a.points_cam[..., 2] - b.points_cam[..., 2])[~np.isnan(a.points_cam[..., 2])]
        assert np.std(dz) == pytest.approx(0.007 * math.sqrt(2), rel=0.1)
        r1 = noisy.capture(rng=np.random.default_rng(1))
        r2 = noisy.capture(rng=np.random.default_rng(2))
        assert not np.array_equal(r1.segmentation, r2.segmentation) or not np.array_equal(r1.rgb, r2.rgb)
        r, t = noisy.camera_pose(np.random.default_rng(3))
        assert np.linalg.norm(t - frames.WORLD_P_CAMERA) < 0.01
        angle = math.acos(min(1.0, (np.trace(r @ np.linalg.inv(frames.WORLD_R_CAMERA)) - 1) / 2))
        assert angle < math.radians(0.5)
    finally:
        noisy.close()


def test_push_and_place_move_a_block(sim):
    states = sim.reset(seed=1, n_blocks=3)
    sim.place_block(0, 0.2, 0.65, 0.3)
    sim.step(30)
    s = sim.ground_truth()[0]
    assert s.position_m[:2] == pytest.approx([0.2, 0.65], abs=1e-3)
    before = sim.ground_truth()[1].position_m
    sim.push_block(1, [0.8, 0.0, 0.0])
    sim.step(240)
    assert sim.ground_truth()[1].position_m[0] > before[0] + 0.02
    with pytest.raises(ValueError, match="out of range"):
        sim.push_block(7, [0, 0, 0])
    assert len(states) == 3


def test_capture_without_segmentation_gives_the_same_cloud_and_image(sim):
    sim.reset(seed=8, n_blocks=5)
    a = sim.capture()
    b = sim.capture(segmentation=False)
    assert b.segmentation is None
    assert np.array_equal(a.rgb, b.rgb)
    same = np.isnan(a.points_cam[..., 2]) == np.isnan(b.points_cam[..., 2])
    assert same.mean() > 0.999


def test_a_prepared_render_serves_the_next_capture_until_the_scene_changes(sim):
    sim.reset(seed=9, n_blocks=4)
    sim.reset_arm(world.HOME_Q_RAD, [0.02, 0.02])   # earlier tests may have left it over the table
    sim.step(120)
    assert sim.prepare_render() is True
    assert sim.prepare_render() is False            # nothing moved: the render still shows it
    prepared = sim.capture(segmentation=False)
    sim.place_block(0, 0.75, 0.3, 1.2)              # the scene changes: a new render is due
    sim.step(60)
    assert sim.prepare_render() is True
    moved = sim.capture(segmentation=False)
    assert not np.array_equal(prepared.rgb, moved.rgb)
    # what a capture gets from a prepared render is what it would have rendered itself
    sim._render_cache_key = None   # forget the render (private: no public way to, nor need)
    fresh = sim.capture(segmentation=False)
    assert np.array_equal(fresh.rgb, moved.rgb)
    assert np.array_equal(np.isnan(fresh.points_cam[..., 2]), np.isnan(moved.points_cam[..., 2]))


def _z(frame) -> np.ndarray:
    return frame.points_cam[..., 2]


def test_a_prepared_frame_serves_a_capture_and_the_noise_follows_the_scene_not_the_frame_count(sim):
    sim.reset(seed=10, n_blocks=3)
    sim.reset_arm(world.HOME_Q_RAD, [0.02, 0.02])
    sim.step(120)
    sim.prepare_render()
    sim.step(5)
    first = sim.capture(segmentation=False)            # the prepared frame, stamped now
    assert first.stamp_s == pytest.approx(sim.time_s)
    second = sim.capture(segmentation=False)           # the same render, the same scene's noise
    assert np.array_equal(first.rgb, second.rgb)
    both = np.isfinite(_z(first)) & np.isfinite(_z(second))
    assert both.mean() > 0.5 and np.array_equal(_z(first)[both], _z(second)[both])
    sim.prepare_render()
    sim.place_block(0, 0.7, 0.35, 0.4)                 # changed after the preparing: not served
    sim.step(60)
    moved = sim.capture(segmentation=False)
    assert not np.array_equal(moved.rgb, first.rgb)
    # an event (the place) draws new noise: the table far from the moved block differs too
    table = np.isfinite(_z(first)) & np.isfinite(_z(moved))
    assert not np.allclose(_z(first)[table], _z(moved)[table])


def test_a_frame_s_noise_does_not_depend_on_how_many_frames_came_before(sim):
    # a busy machine renders fewer frames while the arm moves: the frame after the same
    # events must show the same noise
    frames_after = []
    for frames_before in (1, 4):
        sim.reset(seed=11, n_blocks=3)
        for k in range(4):                             # the same physics, more or fewer frames
            if k < frames_before:
                sim.capture(segmentation=False)
            sim.step(12)
        sim.place_block(1, 0.6, 0.4, 0.2)
        sim.step(60)
        frames_after.append(_z(sim.capture(segmentation=False)))
    a, b = frames_after
    both = np.isfinite(a) & np.isfinite(b)
    assert both.mean() > 0.5 and np.array_equal(a[both], b[both])


