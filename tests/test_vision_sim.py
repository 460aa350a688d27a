"""The vision pipeline on frames rendered by the PyBullet simulation, scored against its ground
truth (the test reads ground truth; vision does not): a perfect detector from the segmentation
isolates the geometry, and the figures must meet the issue's targets on a few scenes."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ur5_block_sorter import block_classes
from ur5_block_sorter.vision.pipeline import PipelineConfig, VisionPipeline
from ur5_block_sorter.testing.synthetic import SegmentationOracle

pytestmark = pytest.mark.timeout(240)

SEEDS = (101, 102, 103)
NOISY_SEEDS = (301, 302, 303, 304)


def _render_scenes(noise_m: float, seeds, empty_too: bool = False) -> list:
    """(frame, ground truth) of 8-block scenes rendered at depth noise noise_m, one per seed, and
    with empty_too an empty table last."""
    sim = pytest.importorskip("ur5_block_sorter.sim")
    world = sim.SimWorld(sim.SimConfig(depth_noise_sigma_m=noise_m, with_arm=False))
    try:
        frames = []
        for seed, n_blocks in [(seed, 8) for seed in seeds] + ([(0, 0)] if empty_too else []):
            world.reset(seed=seed, n_blocks=n_blocks)
            frames.append((world.capture(), world.ground_truth()))
        return frames
    finally:
        world.close()


@pytest.fixture(scope="module")
def sim_frames():
    return _render_scenes(0.002, SEEDS, empty_too=True)


@pytest.fixture(scope="module")
def noisy_sim_frames():
    """Rendered scenes at the course simulator's depth noise (7 mm)."""
    return _render_scenes(0.007, NOISY_SEEDS)


def _blocks(frame, truth, config):
    pipe = VisionPipeline(SegmentationOracle(frame.segmentation, [t.class_name for t in truth]), config)
    try:
        return pipe.process(frame.rgb, frame.points_cam, frame.intrinsics).blocks
    finally:
        pipe.close()


def _score(frames, method):
    centre_err, yaw_err, returned, total, wrong = [], [], 0, 0, 0
    for frame, truth in frames:
        if not truth:
            continue
        total += len(truth)
        for block in _blocks(frame, truth, PipelineConfig(method=method)):
            d = [math.hypot(block.position_m[0] - t.position_m[0], block.position_m[1] - t.position_m[1])
                 for t in truth]
            t = truth[int(np.argmin(d))]
            if min(d) > 0.02 or t.class_name != block.class_name:
                wrong += 1
                continue
            returned += 1
            centre_err.append(min(d))
            sym = block_classes.block_class(t.class_name).yaw_symmetry_rad
            yaw_err.append(math.degrees(block_classes.yaw_error_rad(block.yaw_rad, t.yaw_rad, sym)))
            assert block.position_m[2] == pytest.approx(t.position_m[2], abs=0.002)
    return np.array(centre_err), np.array(yaw_err), returned / total, wrong


def test_footprint_fit_meets_the_targets_on_rendered_scenes(sim_frames):
    centre, yaw, recall, wrong = _score(sim_frames, "fit")
    assert wrong == 0
    assert recall >= 0.8
    assert np.median(centre) <= 0.002 and np.percentile(centre, 95) <= 0.005
    assert np.median(yaw) <= 1.0 and np.percentile(yaw, 95) <= 3.0


def test_refining_the_poses_along_the_rays_lowers_the_yaw_error_at_7mm_noise(noisy_sim_frames):
    """The returned poses are refined along the camera's rays; the class checks use the plain
    fit, so the same blocks come back with the same classes."""
    plain_err, refined_err = [], []
    for frame, truth in noisy_sim_frames:
        plain = _blocks(frame, truth, PipelineConfig(ray_refine=False))
        refined = _blocks(frame, truth, PipelineConfig())
        assert [b.class_name for b in refined] == [b.class_name for b in plain] and len(plain) >= 6
        for p, r in zip(plain, refined):
            t = min(truth, key=lambda t: math.hypot(p.position_m[0] - t.position_m[0], p.position_m[1] - t.position_m[1]))
            sym = block_classes.block_class(t.class_name).yaw_symmetry_rad
            plain_err.append(math.degrees(block_classes.yaw_error_rad(p.yaw_rad, t.yaw_rad, sym)))
            refined_err.append(math.degrees(block_classes.yaw_error_rad(r.yaw_rad, t.yaw_rad, sym)))
    assert np.mean(refined_err) < 0.95 * np.mean(plain_err)
    assert np.median(refined_err) <= np.median(plain_err)


def test_report_method_finds_blocks_on_rendered_scenes(sim_frames):
    centre, yaw, recall, wrong = _score(sim_frames, "report")
    assert wrong == 0
    assert recall >= 0.5
    assert np.median(centre) <= 0.004


def test_rendered_empty_table_is_finished(sim_frames):
    frame, truth = sim_frames[-1]
    assert truth == []
    pipe = VisionPipeline(SegmentationOracle(frame.segmentation, []))
    try:
        result = pipe.process(frame.rgb, frame.points_cam, frame.intrinsics)
    finally:
        pipe.close()
    assert result.finished and result.blocks == []


def _weights_available() -> bool:
    try:
        from ur5_block_sorter.detector import DEFAULT_WEIGHTS
    except Exception:
        return False
    return DEFAULT_WEIGHTS.exists()


@pytest.fixture(scope="module")
def sim_and_vision(ros_master, rospy_node, tmp_path_factory):
    import rosgraph
    from ur5_block_sorter.testing.ros_harness import NodeProcess, python_node, script
    rosgraph.Master("/pytest_vision_sim", master_uri=ros_master.uri).setParam("/use_sim_time", True)
    log_dir = tmp_path_factory.mktemp("vision_sim_logs")
    nodes = []
    try:
        nodes.append(NodeProcess(python_node(script("sim_node"), "_blocks:=4", "_seed:=5", "_camera_rate:=5"),
                                 ros_master.env, log_dir / "sim_node.log", name="sim_node").start())
        nodes[-1].wait_for_service("/sim/reset", 120)
        nodes.append(NodeProcess(python_node(script("vision_node"), "__name:=vision_node_sim_test", "_timeout_s:=20",
                                             "_image_topic:=/ur5/zed_node/left/image_rect_color",
                                             "_cloud_topic:=/ur5/zed_node/point_cloud/cloud_registered"), ros_master.env,
                                 log_dir / "vision_node.log", name="vision_node").start())
        nodes[-1].wait_for_service("/vision", 120)
        yield nodes
    finally:
        for node in reversed(nodes):
            node.stop()
        rosgraph.Master("/pytest_vision_sim", master_uri=ros_master.uri).deleteParam("/use_sim_time")


def _truth(rospy):
    from ur5_block_sorter.frames import quaternion_to_yaw
    from ur5_block_sorter.srv import SimGroundTruth
    gt = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)()
    return [(n, p.position.x, p.position.y, quaternion_to_yaw(p.orientation.x, p.orientation.y,
                                                             p.orientation.z, p.orientation.w))
            for n, p in zip(gt.class_names, gt.poses)]


def test_node_answers_from_simulated_frames_from_rospy(rospy_node, sim_and_vision):
    from ur5_block_sorter.srv import GetBlocks
    vision = rospy_node.ServiceProxy("/vision", GetBlocks)
    if not _weights_available():
        # The frames arrive and parse (those checks come first); only the detector is missing.
        with pytest.raises(rospy_node.ServiceException, match="detector not available"):
            vision()
        return
    truth = _truth(rospy_node)
    res = vision()
    assert not res.finished and res.n_blocks == len(res.poses) >= 1
    for pose, name in zip(res.poses, res.blocks_id):
        d = [math.hypot(pose.position.x - t[1], pose.position.y - t[2]) for t in truth]
        k = int(np.argmin(d))
        assert d[k] < 0.005 and truth[k][0] == name
        assert pose.position.z == pytest.approx(block_classes.block_class(name).rest_centre_z_m)


def test_node_serves_the_simulations_frames_with_the_simulations_camera_info(ros_master, rospy_node, sim_and_vision):
    from ur5_block_sorter.testing.ros_harness import RosoutWatch
    from ur5_block_sorter.srv import GetBlocks
    if not _weights_available():
        pytest.skip("no detector weights: a call fails before the intrinsics are chosen")
    vision_node = sim_and_vision[-1]
    watch = RosoutWatch(rospy_node, "/vision_node_sim_test", ros_master.uri).wait_connected()
    try:
        rospy_node.ServiceProxy("/vision", GetBlocks)()
        assert watch.wait_for("; intrinsics from camera_info on /ur5/zed_node/left/camera_info") is not None, \
            [m.msg for m in watch.messages]
    finally:
        watch.close()
    # never SPEC's numbers assumed, not even on the node's first call (the simulation sends the
    # camera_info just after the cloud; the node waits for the first one)
    assert "SPEC's ZED intrinsics assumed" not in vision_node.log(10 ** 7)


def test_node_answers_from_the_shell(ros_master, sim_and_vision):
    from ur5_block_sorter.testing.ros_harness import rosservice_call
    out = rosservice_call("/vision", "", ros_master.env, timeout_s=60)
    if not _weights_available():
        assert out.returncode != 0 and "detector not available" in out.stdout + out.stderr
        return
    assert out.returncode == 0, out.stderr
    assert "n_blocks" in out.stdout and "blocks_id" in out.stdout and "finished: False" in out.stdout
