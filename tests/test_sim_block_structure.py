"""The collision of the project's hollow models (sim.block_structure) is true to their shell:
rays from every side, from above, from below and inside the cells agree within 0.3 mm."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter import block_classes
from ur5_block_sorter.sim import block_models, block_structure, collision_check

pytestmark = pytest.mark.timeout(300)


@pytest.mark.parametrize("name", block_classes.CLASS_NAMES)
def test_the_collision_agrees_with_the_shell(name):
    model = block_models.build_model(block_classes.block_class(name))
    devs = collision_check.measure(model.triangles, block_structure.polytopes(model.parts),
                                   block_structure.ray_box(model.structure))
    assert {d.ray_set for d in devs} >= {"from +x", "from -x", "from +y", "from -y", "from above", "from below",
                                         "from inside a cell"}
    assert all(d.n_rays > 100 for d in devs)
    worst = max(devs, key=lambda d: d.worst_m)
    assert worst.worst_m <= 0.0003, worst.describe()


def test_the_check_sees_a_wall_one_millimetre_out():
    model = block_models.build_model(block_classes.block_class("X1-Y2-Z2"))
    parts = model.parts
    wall = next(p for p in parts if isinstance(p, block_structure.Box) and p.what == "side wall")
    moved = block_structure.Box((wall.centre[0], wall.centre[1] + np.sign(wall.centre[1]) * 0.001, wall.centre[2]),
                                wall.size, wall.rpy, wall.what)
    parts = [moved if p is wall else p for p in parts]
    devs = collision_check.measure(model.triangles, block_structure.polytopes(parts),
                                   block_structure.ray_box(model.structure))
    assert max(d.worst_m for d in devs) >= 0.0009      # the outer face 1 mm out (and a slit inside)
    assert max(d.worst_m for d in devs if d.ray_set in ("from +y", "from -y")) >= 0.0009


def test_the_models_are_hollow_and_weigh_what_abs_shells_do():
    cls = block_classes.block_class("X1-Y2-Z2")
    model = block_models.build_model(cls)
    box_volume = cls.length_m * cls.width_m * cls.top_of_studs_m
    mass = block_models.block_mass_properties(model)
    assert 0.10 < mass.volume_m3 / box_volume < 0.16          # SPEC: the solid is 12-15 % of the box
    assert 0.013 < mass.mass_kg < 0.017                        # about 15 g of ABS
    assert model.structure.hollow and not model.structure.shallow_cells
    assert block_models.build_model(block_classes.block_class("X1-Y2-Z1")).structure.shallow_cells


def test_small_parts_sets():
    for cls in block_classes.BLOCK_CLASSES:
        parts = block_models.build_model(cls).parts
        assert len(parts) <= 45, (cls.name, len(parts))
        boxes = sum(isinstance(p, block_structure.Box) for p in parts)
        assert boxes >= len(parts) - len(block_models.build_model(cls).studs_xy)
