"""The simulated world refuses what would break it (a huge scene, a block thrown at 1e308 m/s,
a block put off the table), with the field, the value and the allowed range, and stays sane."""
from __future__ import annotations

import time

import numpy as np
import pytest

from ur5_block_sorter import block_classes, gripper
from ur5_block_sorter.sim import SimConfig, SimWorld, spawner


@pytest.fixture(scope="module")
def sim():
    w = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    yield w
    w.close()


def _sane(sim):
    for b in sim.ground_truth():
        assert np.all(np.isfinite(b.position_m))
        assert b.position_m[2] == pytest.approx(block_classes.block_class(b.class_name).rest_centre_z_m, abs=0.002)


@pytest.mark.parametrize("n", [2**31 - 1, 10**7, spawner.MAX_BLOCKS + 1, -1])
def test_a_scene_too_big_to_spawn_is_refused_at_once(sim, n):
    sim.reset(seed=1, n_blocks=3)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=rf"n_blocks = {n} is out of range; allowed 0 \.\. {spawner.MAX_BLOCKS}"):
        sim.reset(seed=1, n_blocks=n)
    assert time.perf_counter() - t0 < 0.1
    assert sim.n_blocks == 3          # nothing changed
    _sane(sim)


def test_a_huge_class_name_is_cut_in_the_message(sim):
    with pytest.raises(ValueError) as exc:
        sim.reset(seed=1, classes=["X" * 1_000_000])
    assert len(str(exc.value)) < 400 and "1000002 characters" in str(exc.value)


@pytest.mark.parametrize("v", [(1e308, 0, 0), (0, 0, -6.0), (4.0, 4.0, 0)])
def test_a_push_faster_than_the_limit_is_refused_and_the_world_stays_sane(sim, v):
    sim.reset(seed=2, n_blocks=4)
    with pytest.raises(ValueError, match=r"velocity: speed .* m/s is out of range; allowed 0 \.\. 5\.0 m/s"):
        sim.push_block(1, v)
    sim.step(240)
    _sane(sim)
    sim.push_block(1, (0.3, 0.0, 0.0))          # a sane knock is served
    sim.step(480)
    assert np.all(np.isfinite(sim.ground_truth()[1].position_m))


@pytest.mark.parametrize("x, y, z, field", [(1.05, 0.4, None, "x"), (-0.05, 0.4, None, "x"),
                                            (0.3, 0.85, None, "y"), (0.3, 0.4, 5.0, "z"), (0.3, 0.4, 0.5, "z")])
def test_a_place_off_the_table_is_refused(sim, x, y, z, field):
    sim.reset(seed=3, n_blocks=2)
    before = sim.ground_truth()[0].position_m.copy()
    with pytest.raises(ValueError, match=rf"^{field} = .* m is out of range; allowed"):
        sim.place_block(0, x, y, 0.0, z_m=z)
    assert np.allclose(sim.ground_truth()[0].position_m, before)


def test_the_measured_finger_positions_stay_within_their_joint_range(sim):
    sim.reset(seed=0, n_blocks=0)
    q, _ = sim.arm_state()
    sim.set_arm_command(q, [gripper.FINGER_MAX_M, gripper.FINGER_MAX_M])
    for _ in range(20):
        sim.step(12)
        fingers = sim.arm.positions_velocities()[0][6:]
        assert np.all(fingers <= gripper.FINGER_MAX_M) and np.all(fingers >= 0.0)


def test_a_world_broken_by_a_non_finite_state_is_detected_kept_as_it_is_and_rebuilt_by_reset():
    import pybullet as pb
    sim = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    try:
        sim.reset(seed=4, n_blocks=4)
        t0 = sim.time_s
        assert sim.broken_reason() is None
        body = sim.ground_truth()[2].body_id
        pb.resetBaseVelocity(body, [1e308, 0, 0], [0, 0, 0], physicsClientId=sim.client)  # past the checks
        sim.step(240)
        reason = sim.broken_reason()
        assert reason.startswith("block 2 (") and reason.endswith(") has a non-finite pose"), reason
        # The world never resets itself: it stays broken, its blocks where the physics left them
        # (not back at the scene's start), until a reset asks for a scene.
        sim.step(24)
        assert sim.broken_reason() is not None and not hasattr(sim, "recover")
        assert not np.all(np.isfinite(sim.ground_truth()[2].position_m))   # told as it is
        sim.reset(seed=4, n_blocks=4)                      # rebuilt, and the scene asked for
        assert sim.broken_reason() is None
        _sane(sim)
        sim.reset(seed=5, n_blocks=6)                      # and later scenes stand too
        sim.step(240)
        _sane(sim)
        assert sim.time_s > t0                              # the clock never goes back
    finally:
        sim.close()
