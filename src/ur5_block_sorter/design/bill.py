"""The blocks a design needs, by class: what a scene must hold to build it."""
from __future__ import annotations

from collections import Counter

import numpy as np

from ur5_block_sorter.block_classes import CLASS_NAMES
from ur5_block_sorter.design.format import Design

#: Distractors a scene may add to a design's materials at most.
MAX_DISTRACTORS = 10


def bill_of_materials(design: Design) -> Counter:
    """Class name -> how many blocks of that class the design uses."""
    return Counter(b.class_name for b in design.blocks)


def scene_classes(design: Design, distractors: int, seed: int) -> list[str]:
    """The classes of a scene to build `design` in: its bill of materials, then `distractors`
    blocks of classes drawn with `seed` (any class, repeats allowed: blocks the build leaves
    alone). ValueError for a count out of 0 .. MAX_DISTRACTORS."""
    if not 0 <= distractors <= MAX_DISTRACTORS:
        raise ValueError(f"distractors = {distractors} is out of range; allowed 0 .. {MAX_DISTRACTORS}")
    bill = [name for name, n in sorted(bill_of_materials(design).items()) for _ in range(n)]
    rng = np.random.default_rng(seed)
    return bill + [CLASS_NAMES[int(i)] for i in rng.integers(0, len(CLASS_NAMES), size=distractors)]
