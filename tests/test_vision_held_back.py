"""vision.held_back: why an object on the table was not returned, from its cluster's measures."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ur5_block_sorter import block_classes
from ur5_block_sorter.vision import fusion, held_back
from ur5_block_sorter.vision.pipeline import ClusterInfo


def cluster(top_above_table_m: float, candidate=None) -> ClusterInfo:
    from ur5_block_sorter import world
    pts = np.array([[0.4, 0.5, world.TABLE_TOP_Z_M + top_above_table_m]] * 20)
    info = ClusterInfo(pts, pts, None, np.array([0.4, 0.5]))
    info.candidate = candidate
    return info


def candidate(status="linked", name="X1-Y2-Z2", confidence=0.9, sides_ok=True) -> fusion.Candidate:
    return fusion.Candidate(0, fusion.Link(0 if status != "no_box" else None, status), name, confidence,
                            np.array([0.4, 0.5]), 0.0, sides_ok, False, 0.3)


Z2_TOP = block_classes.block_class("X1-Y2-Z2").top_of_studs_m


def test_a_returned_object_has_no_note():
    assert held_back.reason(cluster(Z2_TOP, candidate()), True, 0.65) == ""


def test_each_failed_test_is_named():
    assert "no class's height" in held_back.reason(cluster(0.012), False, 0.65)      # lying on its side
    assert "different classes" in held_back.reason(cluster(Z2_TOP, candidate("ambiguous")), False, 0.65)
    assert "no detector box" in held_back.reason(cluster(Z2_TOP, candidate("no_box", name=None)), False, 0.65)
    low = held_back.reason(cluster(Z2_TOP, candidate(confidence=0.4)), False, 0.65)
    assert "X1-Y2-Z2 at confidence 0.40" in low
    assert "sides do not match X1-Y2-Z2" in held_back.reason(cluster(Z2_TOP, candidate(sides_ok=False)), False, 0.65)
    assert "later round" in held_back.reason(cluster(Z2_TOP, candidate()), False, 0.65)
