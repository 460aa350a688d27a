"""Which face of a block is down, from its attitude (pure functions, no simulation).

A block's frame (block_classes): local x along the long side, y along the short side, z up
through the studs when it stands upright. Its faces are named by where they sit in that frame:
"bottom" (the open underside, normal -z), "top" (the studded top, normal +z) and the four lateral
"side"s (normals +-x: the ends, +-y: the long sides). The face down is the one whose outward
normal points most nearly along world -z.
"""
from __future__ import annotations

import math
from typing import Sequence

#: The faces a block can rest on, as face_down names them.
BOTTOM, SIDE, TOP = "bottom", "side", "top"
FACES: tuple[str, ...] = (BOTTOM, SIDE, TOP)

#: Scene poses: "upright" (every block on its bottom) or "any" (each block on its bottom, a lateral
#: side or its top, drawn with the seed).
UPRIGHT, ANY = "upright", "any"
POSES: tuple[str, ...] = (UPRIGHT, ANY)


def check_poses(value: str) -> str:
    """`value` when it is one of POSES; ValueError naming the field, the value and what is allowed."""
    if value not in POSES:
        shown = repr(value) if len(str(value)) <= 40 else f"{str(value)[:40]!r}... ({len(str(value))} characters)"
        raise ValueError(f"poses = {shown} is not allowed; allowed: {' | '.join(POSES)}")
    return value


def world_z_in_block(quaternion_xyzw: Sequence[float]) -> tuple[float, float, float]:
    """World z (up) written in the block's frame: the last row of world_R_block, from a
    quaternion (x, y, z, w) that need not be of unit length. ValueError for a non-finite or zero one."""
    x, y, z, w = (float(v) for v in quaternion_xyzw)
    norm2 = x * x + y * y + z * z + w * w
    if not (math.isfinite(norm2) and norm2 > 1e-12):
        raise ValueError(f"quaternion {tuple(quaternion_xyzw)!r} is not a finite, non-zero rotation")
    s = 2.0 / norm2
    return s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)


def face_down(quaternion_xyzw: Sequence[float]) -> str:
    """The face a block with this attitude (world_R_block as a quaternion x, y, z, w) rests on:
    "bottom" (upright), "top" (upside down) or "side" (on one of its four lateral faces: a long
    side or an end). A face's normal that is nearest world -z wins; at an exact tie (45 degrees)
    bottom and top win over the sides."""
    ux, uy, uz = world_z_in_block(quaternion_xyzw)
    # The bottom's outward normal is -z_block: it points down as far as world z has along +z_block.
    if abs(uz) >= max(abs(ux), abs(uy)):
        return BOTTOM if uz > 0 else TOP
    return SIDE
