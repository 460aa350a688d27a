"""The vision node's decisions without a master: which camera frames are fresh, which image goes
with the cloud, the camera's calibration read from its CameraInfo (and which intrinsics go with
an image), and the GetBlocks answer built from a vision result."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from ur5_block_sorter import frames
from ur5_block_sorter.camera_model import Intrinsics, intrinsics_for_image
from ur5_block_sorter.ros.messages import blocks_response, camera_info, intrinsics_from_camera_info
from ur5_block_sorter.ros.vision_server import frame_pair, frames_after
from ur5_block_sorter.vision.pipeline import BlockEstimate, TableObject


def msg(stamp: float, name: str = ""):
    return SimpleNamespace(header=SimpleNamespace(stamp=stamp), name=name)


def test_only_frames_stamped_after_the_request_are_fresh():
    images, cloud = [msg(1.0, "a"), msg(2.0, "b"), msg(3.0, "c")], msg(2.0)
    fresh_images, fresh_cloud = frames_after(images, cloud, 1.5)
    assert [m.name for m in fresh_images] == ["b", "c"] and fresh_cloud is cloud
    assert frames_after(images, cloud, 2.0)[1] is None      # the cloud of the request's own time is old
    assert frames_after(images, None, 0.0)[1] is None


def test_the_image_of_the_clouds_stamp_goes_with_it_else_the_latest():
    images = [msg(2.0, "b"), msg(3.0, "c")]
    assert frame_pair(images, msg(2.0))[0].name == "b"
    assert frame_pair(images, msg(2.5))[0].name == "c"
    assert frame_pair([], msg(2.0)) is None and frame_pair(images, None) is None


def test_a_camera_info_reads_back_as_the_intrinsics_it_was_written_from():
    for k in (Intrinsics.zed_left(1280, 720), Intrinsics(640, 480, 612.3, 611.9, 318.2, 241.7)):
        msg = camera_info(k, 0.0)
        assert list(msg.K) == k.k() and (msg.P[0], msg.P[2], msg.P[5], msg.P[6]) == (k.fx, k.cx, k.fy, k.cy)
        assert intrinsics_from_camera_info(msg) == k
    # the vision node's choice with a message off the wire: of the image's size, it is used
    msg = camera_info(Intrinsics(1280, 720, 531.0, 531.0, 650.0, 350.0), 0.0)
    assert intrinsics_for_image(intrinsics_from_camera_info(msg), 1280, 720) == (
        Intrinsics(1280, 720, 531.0, 531.0, 650.0, 350.0), False)


def _info(**fields):
    msg = camera_info(Intrinsics.zed_left(1280, 720), 0.0)
    for name, value in fields.items():
        if name.startswith("roi_"):
            setattr(msg.roi, name[4:], value)
        else:
            setattr(msg, name, value)
    return msg


@pytest.mark.parametrize("fields, match", [
    (dict(K=[0.0] * 9), "K is all zeros"),
    (dict(K=[527.0, 0.0, 639.5, 0.0, 527.0, 359.5, 0.0, 0.0, 0.0]), r"K\[2\]\[2\] is 0, expected 1"),
    (dict(width=0), "image width 0 px is not usable"),
    (dict(height=20000), "image height 20000 px is not usable"),
    (dict(binning_x=2), "binning_x is 2, expected 0 or 1"),
    (dict(roi_width=640, roi_height=360), "roi is x_offset 0, y_offset 0, width 640, height 360, expected the full image"),
])
def test_a_camera_info_that_cannot_be_used_is_refused_naming_the_field(fields, match):
    with pytest.raises(ValueError, match=match):
        intrinsics_from_camera_info(_info(**fields))


def test_a_roi_of_the_whole_image_is_no_roi():
    assert intrinsics_from_camera_info(_info(roi_width=1280, roi_height=720)) == Intrinsics.zed_left(1280, 720)


class Result:
    def __init__(self, blocks, finished=False, objects=()):
        self.blocks, self.finished, self._objects = blocks, finished, list(objects)

    def objects(self):
        return self._objects


def test_the_answer_holds_the_reports_fields_then_the_possible_classes_and_the_objects():
    blocks = [BlockEstimate("X1-Y2-Z2", (0.3, 0.5, 0.88875), 0.4, 0.9, "fit", ("X1-Y2-Z2",)),
              BlockEstimate("X1-Y1-Z2", (0.8, 0.6, 0.88875), -1.0, 0.7, "fit",
                            ("X1-Y1-Z2", "X1-Y2-Z2-CHAMFER"))]
    answer = blocks_response(Result(blocks, objects=[TableObject((0.3, 0.5, 0.93), 0.04)]))
    assert answer.blocks_id == ["X1-Y2-Z2", "X1-Y1-Z2"] and answer.n_blocks == 2 and answer.finished is False
    q = answer.poses[1].orientation
    assert frames.quaternion_to_yaw(q.x, q.y, q.z, q.w) == pytest.approx(-1.0)
    assert (answer.poses[0].position.x, answer.poses[0].position.z) == pytest.approx((0.3, 0.88875))
    assert [list(p.names) for p in answer.possible_classes] == [["X1-Y2-Z2"], ["X1-Y1-Z2", "X1-Y2-Z2-CHAMFER"]]
    assert (answer.objects[0].x, answer.objects[0].z, answer.object_radii_m[0]) == pytest.approx((0.3, 0.93, 0.04))


def test_an_empty_table_answers_finished_with_nothing():
    answer = blocks_response(Result([], finished=True))
    assert answer.finished is True and answer.n_blocks == 0 and not answer.poses and not answer.objects
