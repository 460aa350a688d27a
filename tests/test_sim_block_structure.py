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
    """At most 32 convex parts a class; a plate holed under its studs (Z1) takes four corner
    boxes per hole beyond that (an octagon is the fewest sides that both clear a lower stud and
    stay under the stud above it): X1-Y4-Z1 has 34."""
    for cls in block_classes.BLOCK_CLASSES:
        model = block_models.build_model(cls)
        parts = model.parts
        assert len(parts) <= (34 if model.structure.shallow_cells else 32), (cls.name, len(parts))
        hulls = sum(isinstance(p, block_structure.Hull) for p in parts)
        assert hulls == len(model.studs_xy)                 # the rest are primitives, margin inside


def test_a_fillet_is_an_arc_a_chamfer_is_not():
    for name in ("X1-Y2-Z2-TWINFILLET", "X2-Y2-Z2-FILLET"):
        spec = block_models.build_model(block_classes.block_class(name)).structure
        assert len(spec.arcs) == (2 if "TWIN" in name else 1)
        walls_along_x = 2 + len(spec.unit_y) - 1          # the sides and the cross walls between rows
        assert (sum(isinstance(p, block_structure.Cylinder) for p in collision_parts_of(name))
                == walls_along_x * len(spec.arcs))
    chamfer = block_models.build_model(block_classes.block_class("X1-Y2-Z2-CHAMFER")).structure
    assert chamfer.arcs == []
    # A slope a circle fits only 0.5 mm off: chords, not a cylinder.
    x = np.linspace(0.0, 0.02, 40)
    bumpy = np.column_stack([x, 0.02 - 0.02 * (x / 0.02) ** 2 + 0.0005 * np.sin(x / 0.02 * 3 * np.pi)])
    profile = np.vstack([[[-0.02, 0.02]], bumpy])
    assert block_structure.profile_arcs(profile, 0.02, -0.02) == []


def collision_parts_of(name):
    return block_models.build_model(block_classes.block_class(name)).parts


def test_the_cylinders_load_as_primitives():
    """PyBullet makes a URDF cylinder a 32-sided hull with its margin outside unless told."""
    import pybullet as pb

    from ur5_block_sorter import paths

    client = pb.connect(pb.DIRECT)
    try:
        urdf = str(paths.block_urdf_path("X2-Y2-Z2-FILLET"))
        for flags, cylinders in ((0, 0), (block_structure.CYLINDER_URDF_FLAGS, 3)):
            body = pb.loadURDF(urdf, flags=flags, physicsClientId=client)
            kinds = [shape[2] for shape in pb.getCollisionShapeData(body, -1, physicsClientId=client)]
            assert kinds.count(pb.GEOM_CYLINDER) == cylinders     # the side walls and the cross wall
            # The side wall under the fillet, from +y: the primitive's face is the wall's (31.5 mm).
            hit = pb.rayTest([-0.025, 0.1, 0.012], [-0.025, -0.1, 0.012], physicsClientId=client)[0][3]
            assert abs(hit[1] - 0.0315) < (2e-4 if cylinders else 2e-3)
            pb.removeBody(body, physicsClientId=client)
    finally:
        pb.disconnect(client)
