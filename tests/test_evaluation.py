"""The success rule of the end-to-end benchmark."""
from __future__ import annotations

import math

from ur5_block_sorter.block_classes import block_class
from ur5_block_sorter.evaluation import TruePose, judge_block, success_rate


def _at_slot(name, dx=0.0, dz=0.0, yaw=math.pi / 2):
    x, y, z = block_class(name).slot_position_m()
    return TruePose(name, (x + dx, y, z + dz), yaw)


def test_a_block_in_its_slot_succeeds_modulo_symmetry():
    assert judge_block(_at_slot("X1-Y2-Z1")).success
    assert judge_block(_at_slot("X1-Y2-Z1", yaw=-math.pi / 2)).success   # pi-symmetric
    assert judge_block(_at_slot("X2-Y2-Z2", yaw=0.0)).success            # square: pi/2


def test_off_by_more_than_a_centimetre_or_five_degrees_fails():
    assert not judge_block(_at_slot("X1-Y2-Z1", dx=0.011)).success
    assert judge_block(_at_slot("X1-Y2-Z1", dx=0.009)).success
    assert not judge_block(_at_slot("X1-Y2-Z1", yaw=math.pi / 2 + math.radians(6))).success
    assert not judge_block(_at_slot("X1-Y3-Z2", yaw=0.0)).success


def test_a_block_not_resting_on_the_strip_fails():
    verdict = judge_block(_at_slot("X1-Y4-Z2", dz=0.03))   # stacked or held in the air
    assert not verdict.on_strip and not verdict.success
    table = TruePose("X1-Y1-Z2", (0.3, 0.5, 0.889), 0.0)
    assert not judge_block(table).success
    assert success_rate([_at_slot("X1-Y1-Z2"), table]) == 0.5


def test_a_block_resting_nearer_another_class_slot_is_in_the_wrong_slot():
    from ur5_block_sorter.evaluation import in_wrong_slot, slot_reached
    own = _at_slot("X1-Y2-Z1")
    assert slot_reached(own) == "X1-Y2-Z1" and not in_wrong_slot(own)
    off = _at_slot("X1-Y2-Z1", dx=0.03)          # a failure, but in its own slot
    assert not judge_block(off).success and not in_wrong_slot(off)
    x, y, z = block_class("X1-Y3-Z2").slot_position_m()
    z_own = z - block_class("X1-Y3-Z2").height_m / 2 + block_class("X1-Y2-Z1").height_m / 2
    wrong = TruePose("X1-Y2-Z1", (x + 0.004, y, z_own), math.pi / 2)
    assert slot_reached(wrong) == "X1-Y3-Z2" and in_wrong_slot(wrong)
    table = TruePose("X1-Y1-Z2", (0.3, 0.5, 0.889), 0.0)
    assert slot_reached(table) is None and not in_wrong_slot(table)


def test_a_block_lying_or_upside_down_in_its_slot_is_not_placed():
    # X1-Y2-Z1 on a long side rests 6 mm above its upright height: within the height tolerance
    cls = block_class("X1-Y2-Z1")
    lying = _at_slot(cls.name, dz=cls.width_m / 2 - cls.height_m / 2)
    assert judge_block(lying).success        # what the height alone says
    for face in ("side", "top"):
        verdict = judge_block(TruePose(lying.class_name, lying.position_m, lying.yaw_rad, face))
        assert verdict.on_strip and not verdict.upright and not verdict.success


def test_true_poses_read_the_face_from_the_full_attitude():
    import types
    from ur5_block_sorter.evaluation import true_poses

    def pose(x, y, z, w):
        return types.SimpleNamespace(position=types.SimpleNamespace(x=0.3, y=0.5, z=0.9),
                                     orientation=types.SimpleNamespace(x=x, y=y, z=z, w=w))
    h = math.sqrt(0.5)
    poses = [pose(0, 0, 0.38, 0.925), pose(h, 0, 0, h), pose(0, 1, 0, 0), pose(float("nan"), 0, 0, 1)]
    assert [t.face for t in true_poses(["X1-Y2-Z1"] * 4, poses)] == ["bottom", "side", "top", ""]
