"""Vision says the table is empty only on a frame that shows the table: a cloud without depth, a
cloud of something else or a blank image fail the request with the reason instead."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter.vision.pipeline import UntrustedFrame, VisionPipeline
from ur5_block_sorter.testing.synthetic import OracleDetector, SynthBlock, render


def _process(frame, rgb=None, points=None):
    pipe = VisionPipeline(OracleDetector([], 1280, 720))
    try:
        return pipe.process(frame.rgb if rgb is None else rgb, frame.points_cam if points is None else points,
                            frame.intrinsics)
    finally:
        pipe.close()


@pytest.fixture(scope="module")
def empty_table():
    return render([], noise_sigma_m=0.002, rng=np.random.default_rng(1))


def test_an_empty_table_is_finished(empty_table):
    result = _process(empty_table)
    assert result.finished and result.blocks == []
    assert result.prepared.table_seen_share > 0.7


def test_a_cloud_without_depth_cannot_say_the_table_is_empty(empty_table):
    with pytest.raises(UntrustedFrame, match=r"too little of the table \(0% .* at least 50% expected\)"):
        _process(empty_table, points=np.full_like(empty_table.points_cam, np.nan))


def test_a_cloud_of_something_else_cannot_say_the_table_is_empty(empty_table):
    # every point a metre nearer the camera than the table: no table in it
    with pytest.raises(UntrustedFrame, match="too little of the table"):
        _process(empty_table, points=empty_table.points_cam * np.float32(0.4))


def test_a_blank_image_cannot_say_the_table_is_empty(empty_table):
    with pytest.raises(UntrustedFrame, match="one flat colour"):
        _process(empty_table, rgb=np.zeros_like(empty_table.rgb))


def test_blocks_in_a_frame_are_returned_whatever_the_image(empty_table):
    frame = render([SynthBlock("X1-Y2-Z2", 0.4, 0.5, 0.3)], noise_sigma_m=0.002, rng=np.random.default_rng(2))
    result = _process(frame, rgb=np.zeros_like(frame.rgb))
    assert not result.finished          # the cloud shows a block: not finished, nothing untrusted
