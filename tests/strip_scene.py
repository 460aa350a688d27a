"""A rendered scene of the elevated strip for the strip-vision tests: every class on its slot
(yaw pi/2) but three: the X1-Y2-Z2-CHAMFER 2 cm off its slot along world x, the
X1-Y3-Z2-FILLET turned 8 degrees on its slot, and the X1-Y4-Z1 set 35 mm off its slot towards
the next, beyond vision.strip.SLOT_CAPTURE_M (on no slot: its slot reads empty, the block is
off the slots; 25 mm from its neighbour, which at 7 mm of depth noise a gap of 14 mm, half-way
between two slots, is not: the two read as one unknown object)."""
from __future__ import annotations

import math

import pytest

from ur5_block_sorter import block_classes, world

MOVED = "X1-Y2-Z2-CHAMFER"
MOVED_DX_M = 0.02
TURNED = "X1-Y3-Z2-FILLET"
TURNED_RAD = math.radians(8.0)
BETWEEN = "X1-Y4-Z1"
BETWEEN_DX_M = 0.035


def _target(name: str) -> tuple[float, float, float, float]:
    """World (x, y, z, yaw) where the scene sets the block of class `name`."""
    cls = block_classes.block_class(name)
    x, y, z = cls.slot_position_m()
    yaw = math.pi / 2 + (TURNED_RAD if name == TURNED else 0.0)
    x += MOVED_DX_M if name == MOVED else BETWEEN_DX_M if name == BETWEEN else 0.0
    return x, y, z + 1e-4, yaw


def render_strip_scene(noise_m: float):
    """(camera frame, ground truth: [(class, (x, y, z), yaw)]) of the scene, settled."""
    sim = pytest.importorskip("ur5_block_sorter.sim")
    sim_world = sim.SimWorld(sim.SimConfig(depth_noise_sigma_m=noise_m, with_arm=False))
    try:
        sim_world.reset(seed=1, classes=list(block_classes.CLASS_NAMES))
        for i, state in enumerate(sim_world.ground_truth()):
            x, y, z, yaw = _target(state.class_name)
            sim_world.place_block(i, x, y, yaw, z)
        sim_world.step(60)   # a quarter second of simulated time: the blocks come to rest
        truth = [(t.class_name, tuple(float(v) for v in t.position_m), float(t.yaw_rad))
                 for t in sim_world.ground_truth()]
        assert all(abs(p[2] - world.STRIP_TOP_Z_M - block_classes.block_class(n).height_m / 2) < 0.002
                   for n, p, _ in truth), truth   # every block rests on the strip's top
        return sim_world.capture(), truth
    finally:
        sim_world.close()
