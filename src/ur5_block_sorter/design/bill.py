"""The blocks a design needs, by class: what a scene must hold to build it."""
from __future__ import annotations

from collections import Counter

from ur5_block_sorter.design.format import Design


def bill_of_materials(design: Design) -> Counter:
    """Class name -> how many blocks of that class the design uses."""
    return Counter(b.class_name for b in design.blocks)
