"""Judging an episode from the simulation's ground truth (tests, benchmarks and the demo report
only; vision, movement and the client never see ground truth).

A block succeeds when it stands upright (on its bottom: block_pose.face_down) on the strip
within 1 cm of its class slot's centre (xy) and 5 degrees of the slot's yaw, modulo the block's
symmetry; a block lying on a side or upside down in its slot is not placed (a Z1 or X1-Y1 block
on its side rests within 1 cm of the upright height). A block resting on the strip nearer
another class's slot centre (along the strip) than its own is in the wrong slot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from ur5_block_sorter.block_classes import CLASS_NAMES, SLOT_YAW_RAD, block_class
from ur5_block_sorter.block_pose import BOTTOM, face_down
from ur5_block_sorter.frames import quaternion_to_yaw

SLOT_TOLERANCE_M: float = 0.01
YAW_TOLERANCE_RAD: float = math.radians(5.0)
REST_TOLERANCE_M: float = 0.01   # |z - resting height on the strip|


@dataclass(frozen=True)
class TruePose:
    """A block's ground truth: class, body-centre position (m, world), yaw (rad) and the face
    it rests on (block_pose.FACES)."""

    class_name: str
    position_m: tuple[float, float, float]
    yaw_rad: float
    face: str = BOTTOM


def true_poses(class_names: Sequence[str], poses: Sequence[Any]) -> list[TruePose]:
    """TruePoses from the fields of a /sim/ground_truth answer (geometry_msgs/Pose-like
    objects: .position.x/y/z, .orientation.x/y/z/w)."""
    return [TruePose(name, (p.position.x, p.position.y, p.position.z),
                     quaternion_to_yaw(p.orientation.x, p.orientation.y, p.orientation.z,
                                       p.orientation.w),
                     _face(p.orientation))
            for name, p in zip(class_names, poses)]


def _face(q: Any) -> str:
    """block_pose.face_down of a geometry_msgs/Quaternion-like q; "" for a non-finite one."""
    try:
        return face_down((q.x, q.y, q.z, q.w))
    except ValueError:
        return ""


@dataclass(frozen=True)
class SlotVerdict:
    class_name: str
    slot_position_m: tuple[float, float, float]
    final_position_m: tuple[float, float, float]
    slot_error_m: float          # xy distance from the slot centre
    yaw_error_rad: float         # modulo the class's symmetry
    on_strip: bool
    success: bool
    upright: bool = True         # on its bottom face


def judge_block(final: TruePose) -> SlotVerdict:
    """The verdict on one block's final pose."""
    cls = block_class(final.class_name)
    slot = cls.slot_position_m()
    x, y, z = final.position_m
    slot_error = math.hypot(x - slot[0], y - slot[1])
    d = (final.yaw_rad - SLOT_YAW_RAD) % cls.yaw_symmetry_rad
    yaw_error = min(d, cls.yaw_symmetry_rad - d)
    on_strip = abs(z - slot[2]) <= REST_TOLERANCE_M
    upright = final.face == BOTTOM
    success = upright and on_strip and slot_error <= SLOT_TOLERANCE_M and yaw_error <= YAW_TOLERANCE_RAD
    return SlotVerdict(cls.name, slot, (x, y, z), slot_error, yaw_error, on_strip, success, upright)


def success_rate(finals: Sequence[TruePose]) -> float:
    """Share of blocks that succeed (1.0 for an empty scene)."""
    if not finals:
        return 1.0
    return sum(judge_block(f).success for f in finals) / len(finals)


def slot_reached(final: TruePose) -> str | None:
    """The class whose slot a block rests in: on the strip (at its own resting height there),
    the slot whose centre is nearest along the strip (slots are 1/11 m apart); None when the
    block does not rest on the strip."""
    cls = block_class(final.class_name)
    x, _, z = final.position_m
    if abs(z - cls.slot_position_m()[2]) > REST_TOLERANCE_M:
        return None
    return min(CLASS_NAMES, key=lambda name: abs(x - block_class(name).slot_position_m()[0]))


def in_wrong_slot(final: TruePose) -> bool:
    """True when the block rests in another class's slot."""
    reached = slot_reached(final)
    return reached is not None and reached != final.class_name
