"""design.bill: what a scene must hold to build a design."""
from __future__ import annotations

from collections import Counter

import pytest

from ur5_block_sorter.design import bill_of_materials, design_path, load_design
from ur5_block_sorter.design.bill import scene_classes


def test_a_design_scene_holds_its_bill_of_materials_and_the_distractors_asked():
    design = load_design(design_path("castle"))
    classes = scene_classes(design, 3, seed=7)
    assert len(classes) == 12 + 3
    assert Counter(classes[:12]) == bill_of_materials(design)
    assert scene_classes(design, 3, seed=7) == classes            # the seed fixes them
    with pytest.raises(ValueError, match="distractors = 11 is out of range"):
        scene_classes(design, 11, seed=7)
