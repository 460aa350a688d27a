"""bench/e2e_bench.py's per-face figures from episode reports (no ROS): how many blocks started on
each face and the share of each placed."""
from __future__ import annotations

import sys

from ur5_block_sorter import paths

sys.path.insert(0, str(paths.repo_root() / "bench"))

import e2e_bench  # noqa: E402


def _report(*blocks):
    return {"blocks": [{"true_start": {"face": face}, "success": ok} for face, ok in blocks]}


def test_faces_are_counted_and_their_success_shared():
    reports = [_report(("bottom", True), ("side", False), ("side", True)), _report(("bottom", True), ("top", False))]
    assert e2e_bench.start_faces(reports) == {"bottom": 2, "side": 2, "top": 1}
    assert e2e_bench.success_by_start_face(reports) == {"bottom": 1.0, "side": 0.5, "top": 0.0}


def test_a_face_no_block_started_on_has_no_share():
    assert e2e_bench.success_by_start_face([_report(("bottom", False))]) == {"bottom": 0.0, "side": None, "top": None}
