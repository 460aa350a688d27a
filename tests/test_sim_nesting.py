"""Hollow blocks nest (sim.block_structure): a block set on another of its class takes the lower
studs into its cells and rests on the lower body's top, and a tower of three stands, with the
project's models and with course-like hollow meshes loaded through --block-meshes."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ur5_block_sorter import block_classes, world
from ur5_block_sorter.sim import SimConfig, SimWorld

from ur5_block_sorter.testing.ros_harness import REPO_ROOT

pytestmark = pytest.mark.timeout(600)

#: How far above the lower body's top a block may rest (m), and how far it may tilt (rad).
REST_TOL_M = 0.0005
TILT_TOL_RAD = np.radians(1.0)


@pytest.fixture(scope="module")
def course_like(tmp_path_factory):
    out = tmp_path_factory.mktemp("course_like")
    subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "make_course_like_meshes"), str(out), "--seed", "11"],
                   check=True, capture_output=True)
    return out


def tower_classes(name: str, levels: int = 3) -> list[str]:
    """A tower of `levels` blocks of one class; a sloped top (it has studs on one part only)
    crowns a tower of the plain class of its footprint, as the course's towers have it."""
    cls = block_classes.block_class(name)
    if cls.top == "STUDS":
        return [name] * levels
    return [f"X{cls.nx}-Y{cls.ny}-Z{cls.nz}"] * (levels - 1) + [name]


def _tower_errors(cfg: SimConfig, name: str, levels: int = 3, settle_s: float = 10.0) -> list[tuple[float, float]]:
    """Build a tower (tower_classes; each block set 1 mm above where it should rest), let it
    stand settle_s of simulated time; per level above the first: (height above the lower body's
    top in m, tilt in rad)."""
    cls = block_classes.block_class(name)      # the tower's classes share its footprint and height
    with SimWorld(cfg) as sim:
        sim.reset(seed=1, classes=tower_classes(name, levels))
        x, y = 0.5, 0.55
        for k in range(levels):
            sim.place_block(k, x, y, 0.0, world.TABLE_TOP_Z_M + cls.height_m * (k + 0.5) + 0.001 * (k + 1))
            sim.step(int(0.5 * sim.cfg.physics_hz))
        sim.step(int(settle_s * sim.cfg.physics_hz))
        gt = sim.ground_truth()
    out = []
    for k in range(1, levels):
        lower, upper = gt[k - 1], gt[k]
        gap = (upper.position_m[2] - cls.height_m / 2) - (lower.position_m[2] + cls.height_m / 2)
        off_xy = float(np.hypot(*(upper.position_m[:2] - lower.position_m[:2])))
        assert off_xy < 0.002, f"{name}: level {k} slid {1e3 * off_xy:.1f} mm off the one below"
        out.append((float(gap), float(upper.tilt_rad)))
    return out


@pytest.mark.parametrize("name", block_classes.CLASS_NAMES)
def test_a_tower_of_three_stands_on_the_studs(name):
    for gap, tilt in _tower_errors(SimConfig(renderer="tiny", image_width=64, image_height=36, with_arm=False), name):
        assert -0.0002 < gap < REST_TOL_M and tilt < TILT_TOL_RAD, (name, gap, tilt)


def test_towers_of_course_like_meshes_stand_too(course_like, tmp_path):
    cfg = SimConfig(renderer="tiny", image_width=64, image_height=36, with_arm=False,
                    block_meshes=str(course_like), block_mesh_cache=str(tmp_path / "cache"))
    for name in ("X1-Y2-Z1", "X1-Y4-Z2", "X2-Y2-Z2", "X1-Y2-Z2-CHAMFER"):
        for gap, tilt in _tower_errors(cfg, name):
            assert -0.0003 < gap < REST_TOL_M and tilt < TILT_TOL_RAD, (name, gap, tilt)
