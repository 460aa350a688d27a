"""camera_model without ROS: the Intrinsics type (SPEC's ZED camera, a camera matrix K, the
projection, what is refused and why) and the vision node's choice of intrinsics for an image."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import frames
from ur5_block_sorter.camera_model import MAX_SIZE_PX, Intrinsics, intrinsics_for_image
from ur5_block_sorter.testing import synthetic


def test_zed_left_is_specs_camera_with_pixel_centres_at_integer_indices():
    for w, h in ((1280, 720), (640, 360), (321, 17)):
        k = Intrinsics.zed_left(w, h)
        assert (k.width, k.height) == (w, h)
        assert k.fx == k.fy == frames.camera_focal_px(w)      # exactly the numbers of before
        assert (k.cx, k.cy) == (w / 2 - 0.5, h / 2 - 0.5)
        assert k.problem() is None
    assert Intrinsics.zed_left(1280, 720).fx == pytest.approx(527, abs=0.5)


def test_the_synthetic_camera_keeps_its_own_convention():
    k = synthetic.intrinsics(1280, 720)
    assert isinstance(k, Intrinsics)
    assert (k.fx, k.fy, k.cx, k.cy) == (frames.camera_focal_px(1280), frames.camera_focal_px(1280), 640.0, 360.0)
    assert synthetic.render([], 64, 36).intrinsics == synthetic.intrinsics(64, 36)


def test_from_k_reads_a_row_major_camera_matrix_and_k_writes_it_back():
    k = Intrinsics.from_k(1280, 720, [530.5, 0, 641.2, 0, 529.9, 355.1, 0, 0, 1])
    assert k == Intrinsics(1280, 720, 530.5, 529.9, 641.2, 355.1)
    assert Intrinsics.from_k(1280, 720, k.k()) == k
    assert Intrinsics.from_k(1280, 720, np.array(k.k()).reshape(3, 3)) == k
    zed = Intrinsics.zed_left(1280, 720)
    assert Intrinsics.from_k(1280, 720, zed.k()) == zed


@pytest.mark.parametrize("k, match", [
    ([530, 0, 640, 0, 530, 360, 0, 0], "9 numbers"),
    ("not a matrix", "9 numbers"),
    ([530, 0, 640, 0, math.nan, 360, 0, 0, 1], r"K\[1\]\[1\] is nan, expected a finite number"),
    ([0.0] * 9, "all zeros .*not calibrated"),
    ([530, 0.5, 640, 0, 530, 360, 0, 0, 1], r"K\[0\]\[1\] \(skew\) is 0.5, expected 0"),
    ([530, 0, 640, 0, 530, 360, 0, 0, 2], r"K\[2\]\[2\] is 2, expected 1"),
    ([530, 0, 640, 1, 530, 360, 0, 0, 1], r"K\[1\]\[0\] is 1, expected 0"),
    ([0, 0, 640, 0, 530, 360, 0, 0, 1], r"fx 0.0 px .*finite and > 0"),
    ([530, 0, 640, 0, -530, 360, 0, 0, 1], r"fy -530.0 px"),
    ([530, 0, 2561, 0, 530, 360, 0, 0, 1], r"cx 2561.0 px .*-1280 to 2560"),
    ([530, 0, 640, 0, 530, -721, 0, 0, 1], r"cy -721.0 px .*-720 to 1440"),
])
def test_from_k_refuses_what_is_not_a_usable_pinhole_and_says_why(k, match):
    with pytest.raises(ValueError, match=match):
        Intrinsics.from_k(1280, 720, k)


@pytest.mark.parametrize("width, height, match", [(0, 720, "width 0 px .*1 to 10000"),
                                                  (1280, MAX_SIZE_PX + 1, "height 10001 px .*1 to 10000"),
                                                  (1280.5, 720, "width 1280.5 px .*an integer")])
def test_an_image_size_out_of_range_is_refused(width, height, match):
    with pytest.raises(ValueError, match=match):
        Intrinsics.from_k(width, height, [530, 0, 640, 0, 530, 360, 0, 0, 1])
    assert Intrinsics(width, height, 530.0, 530.0, 1.0, 1.0).problem() is not None


def test_problem_names_the_field_its_value_and_the_allowed_range():
    ok = Intrinsics(1280, 720, 530.0, 530.0, 640.0, 360.0)
    assert ok.problem() is None
    # the principal point may lie outside the image by up to the image's size (a crop's camera)
    assert Intrinsics(1280, 720, 530.0, 530.0, -1280.0, 1440.0).problem() is None
    assert "fx inf px" in Intrinsics(1280, 720, math.inf, 530.0, 640.0, 360.0).problem()
    assert "cx nan px" in Intrinsics(1280, 720, 530.0, 530.0, math.nan, 360.0).problem()
    assert "fy 'x'" in Intrinsics(1280, 720, 530.0, "x", 640.0, 360.0).problem()


def test_numbers_of_any_kind_become_plain_ints_and_floats():
    k = Intrinsics(np.int64(1280), np.uint32(720), np.float32(530.5), 530, np.float64(640.0), 360)
    assert type(k.width) is int and type(k.height) is int
    assert all(type(v) is float for v in (k.fx, k.fy, k.cx, k.cy))
    assert k == Intrinsics(1280, 720, 530.5, 530.0, 640.0, 360.0) and hash(k) == hash(Intrinsics(1280, 720, 530.5, 530.0, 640.0, 360.0))
    with pytest.raises(AttributeError):
        k.fx = 1.0   # frozen


def test_project_is_the_pinhole_on_any_leading_shape():
    k = Intrinsics(1280, 720, 500.0, 400.0, 640.0, 360.0)
    assert k.project([0.0, 0.0, 2.0]).tolist() == [640.0, 360.0]
    pts = np.array([[[0.2, -0.1, 1.0], [1.0, 1.0, 4.0]], [[0.0, 0.3, 0.5], [-2.0, 0.0, 8.0]]])
    uv = k.project(pts)
    assert uv.shape == (2, 2, 2)
    np.testing.assert_allclose(uv[..., 0], 500.0 * pts[..., 0] / pts[..., 2] + 640.0)
    np.testing.assert_allclose(uv[..., 1], 400.0 * pts[..., 1] / pts[..., 2] + 360.0)
    # the synthetic renderer's boxes are this projection of the blocks' corners
    block = synthetic.SynthBlock("X1-Y2-Z2", 0.4, 0.5, 0.3)
    s = synthetic.intrinsics(1280, 720)
    uv = s.project(frames.world_to_camera(block.corners_world()))
    assert synthetic.box_of_block(block, s) == (uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())


# --- the vision node's choice -------------------------------------------------------------------

def test_no_camera_info_ever_received_assumes_specs_zed_camera():
    assert intrinsics_for_image(None, 1280, 720) == (Intrinsics.zed_left(1280, 720), True)
    assert intrinsics_for_image(None, 640, 360) == (Intrinsics.zed_left(640, 360), True)


def test_the_latest_camera_info_of_the_images_size_is_used():
    own = Intrinsics(1280, 720, 531.2, 530.8, 645.0, 352.5)
    assert intrinsics_for_image(own, 1280, 720) == (own, False)


@pytest.mark.parametrize("width, height, field, value, expected", [(640, 720, "width", 1280, 640),
                                                                   (1280, 360, "height", 720, 360)])
def test_a_camera_info_of_another_size_is_refused_naming_field_value_and_expected(width, height, field, value,
                                                                                  expected):
    with pytest.raises(ValueError) as info:
        intrinsics_for_image(Intrinsics.zed_left(1280, 720), width, height, source="camera_info on /cam/info")
    text = str(info.value)
    assert text.startswith(f"camera_info on /cam/info {field} is {value} px, expected the image's {expected} px")
    assert f"1280 x 720 image, the image is {width} x {height}" in text


def test_a_refused_or_unusable_camera_info_is_refused_not_replaced_by_specs_camera():
    with pytest.raises(ValueError, match="^camera_info refused: K is all zeros"):
        intrinsics_for_image("K is all zeros (the camera is not calibrated)", 1280, 720)
    with pytest.raises(ValueError, match=r"^camera_info refused: focal length fx -1.0 px"):
        intrinsics_for_image(Intrinsics(1280, 720, -1.0, 530.0, 640.0, 360.0), 1280, 720)
