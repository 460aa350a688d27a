"""The whole system under a private roscore with the real nodes: episodes end with every block
in its slot, even when the vision node is restarted mid-episode or a block is knocked out of
the gripper; start_system stops what it started and listens on loopback only."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
import rosgraph

from ur5_block_sorter.testing.ros_harness import REPO_ROOT, NodeProcess, RosMaster, python_node, script
from ur5_block_sorter import block_classes, paths
from ur5_block_sorter.evaluation import TruePose, judge_block, true_poses

pytestmark = pytest.mark.timeout(600)

EPISODE_TIMEOUT_S = 240.0


class System:
    """sim, movement and vision nodes against the session's master."""

    def __init__(self, master: RosMaster, log_dir: Path) -> None:
        self.master = master
        self.log_dir = log_dir
        self.nodes: dict[str, NodeProcess] = {}
        rosgraph.Master("/pytest_system", master_uri=master.uri).setParam("/use_sim_time", True)

    def start(self, name: str, *params: str) -> NodeProcess:
        params = (f"__name:=system_test_{name}",) + params
        node = NodeProcess(python_node(script(name), *params), self.master.env,
                           self.log_dir / f"{name}-{len(self.nodes)}.log", name=name).start()
        self.nodes[name] = node
        return node

    def stop(self) -> None:
        for node in reversed(list(self.nodes.values())):
            node.stop()
        # the master is the session's: later modules' nodes must not wait for a /clock
        try:
            rosgraph.Master("/pytest_system", master_uri=self.master.uri).deleteParam("/use_sim_time")
        except rosgraph.MasterError:   # already deleted (stopped twice)
            pass


@pytest.fixture(scope="module")
def system(ros_master, tmp_path_factory):
    sys_ = System(ros_master, tmp_path_factory.mktemp("system_logs"))
    try:
        sys_.start("sim_node", "_blocks:=2", "_seed:=1").wait_for_service("/sim/reset", 90)
        sys_.start("movement_node").wait_for_service("/movement_handler", 60)
        sys_.start("vision_node").wait_for_service("/vision", 120)
        yield sys_
    finally:
        sys_.stop()


# These tests are about the cascade (rounds, restarts, a lost block), not about telling a
# CHAMFER from a plain block of the same size: their scenes use classes whose footprints and
# heights differ, so that what they check does not hang on the detector's hardest calls.
# bench/e2e_bench.py measures random scenes of all 11 classes.
DISTINCT_CLASSES = ("X1-Y4-Z2", "X2-Y2-Z2", "X1-Y2-Z1", "X1-Y1-Z2", "X1-Y3-Z2")


def reset_scene(rospy, seed: int, n_blocks: int) -> None:
    from ur5_block_sorter.srv import SimReset
    classes = list(DISTINCT_CLASSES[seed % len(DISTINCT_CLASSES):] + DISTINCT_CLASSES)[:n_blocks]
    res = rospy.ServiceProxy("/sim/reset", SimReset)(seed=seed, n_blocks=n_blocks, classes=classes)
    assert res.ok, res.message


def ground_truth(rospy) -> list[TruePose]:
    from ur5_block_sorter.srv import SimGroundTruth
    res = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)()
    return true_poses(res.class_names, res.poses)


def start_client(system: System, tmp_path: Path, *params: str) -> tuple[NodeProcess, Path]:
    result = tmp_path / "client_result.json"
    client = system.start("client_node", f"_result_path:={result}", *params)
    return client, result


def wait_exit(node: NodeProcess, timeout_s: float) -> int:
    deadline = time.monotonic() + timeout_s
    while node.running():
        if time.monotonic() > deadline:
            node.stop()
            pytest.fail(f"{node.name} did not finish within {timeout_s} s; log:\n{node.log()}")
        time.sleep(0.5)
    return node.returncode


def assert_all_in_slots(rospy, client: NodeProcess) -> None:
    verdicts = [judge_block(t) for t in ground_truth(rospy)]
    failed = [v for v in verdicts if not v.success]
    assert not failed, f"blocks not in their slots: {failed}\nclient log:\n{client.log()}"


def test_two_block_episode_ends_with_both_in_their_slots(rospy_node, system, tmp_path):
    reset_scene(rospy_node, seed=101, n_blocks=2)
    client, result_path = start_client(system, tmp_path)
    assert wait_exit(client, EPISODE_TIMEOUT_S) == 0, client.log()
    result = json.loads(result_path.read_text())
    assert result["finished"], client.log()
    assert len([r for r in result["records"] if r["placed"]]) >= 2, client.log()
    assert_all_in_slots(rospy_node, client)


def test_episode_completes_when_the_vision_node_is_restarted(rospy_node, system, tmp_path):
    reset_scene(rospy_node, seed=102, n_blocks=2)
    client, _ = start_client(system, tmp_path, "_vision_attempts:=60")
    # Wait until the first block stands on the strip, then kill vision and bring it back.
    deadline = time.monotonic() + EPISODE_TIMEOUT_S
    while not any(judge_block(t).on_strip for t in ground_truth(rospy_node)):
        assert client.running(), client.log()
        assert time.monotonic() < deadline, "no block reached the strip"
        time.sleep(0.3)
    system.nodes["vision_node"].stop()
    time.sleep(1.0)
    system.start("vision_node").wait_for_service("/vision", 120)
    assert wait_exit(client, EPISODE_TIMEOUT_S) == 0, client.log()
    assert_all_in_slots(rospy_node, client)


def test_a_block_knocked_out_of_the_gripper_is_placed_in_a_later_round(rospy_node, system, tmp_path):
    from ur5_block_sorter.srv import SimGroundTruth, SimPushBlock
    truth = rospy_node.ServiceProxy("/sim/ground_truth", SimGroundTruth)
    push = rospy_node.ServiceProxy("/sim/push_block", SimPushBlock)
    # The knock must come while the block is held, and this test polls in wall time while the
    # simulation runs several times faster: the push can arrive after the release, or the
    # one-block episode can end between two polls (the carry is some 0.3 s of wall time). Then
    # the episode tells nothing of a lost block, and it is played again (up to three times).
    for attempt in range(3):
        reset_scene(rospy_node, seed=103, n_blocks=1)
        (tmp_path / f"attempt_{attempt}").mkdir()
        client, result_path = start_client(system, tmp_path / f"attempt_{attempt}")
        deadline = time.monotonic() + EPISODE_TIMEOUT_S
        knocked = False
        while client.running():  # until the block is held and lifted, then knock it onto the table
            assert time.monotonic() < deadline, "the block was never grasped"
            state = truth()
            if state.grasped_index >= 0 and state.poses[state.grasped_index].position.z > 0.93:
                res = push(index=state.grasped_index, mode="place", x=0.3, y=0.6, yaw=0.4)
                assert res.ok, res.message
                knocked = "taken out of the gripper" in res.message
                break
            time.sleep(0.05)
        if knocked:
            break
        wait_exit(client, EPISODE_TIMEOUT_S)
    else:
        pytest.fail("three times the knock did not come while the block was held")
    assert wait_exit(client, EPISODE_TIMEOUT_S) == 0, client.log()
    result = json.loads(result_path.read_text())
    attempts = [r for r in result["records"] if r["placed"]]
    assert len(attempts) >= 2, "the knocked block must be moved again in a later round"
    assert attempts[-1]["round_index"] > attempts[0]["round_index"]
    assert_all_in_slots(rospy_node, client)


def test_a_placed_block_knocked_off_its_slot_is_seen_on_the_strip_and_set_again(rospy_node, system, tmp_path):
    """The client checks its work: a block pushed along the strip after its placement is found
    off its slot by the camera (at the neighbour's placement or at the end) and set again."""
    from ur5_block_sorter.srv import SimGroundTruth, SimPushBlock, SimReset
    truth = rospy_node.ServiceProxy("/sim/ground_truth", SimGroundTruth)
    push = rospy_node.ServiceProxy("/sim/push_block", SimPushBlock)
    names = ["X1-Y4-Z2", "X2-Y2-Z2"]                       # neighbouring slots 8 and 9
    res = rospy_node.ServiceProxy("/sim/reset", SimReset)(seed=104, n_blocks=2, classes=names)
    assert res.ok, res.message
    client, result_path = start_client(system, tmp_path)
    deadline = time.monotonic() + EPISODE_TIMEOUT_S
    pushed = None
    while pushed is None:          # the first block in its slot, the other still to place
        assert client.running(), client.log()
        assert time.monotonic() < deadline, "no block reached its slot"
        state = truth()
        poses = true_poses(state.class_names, state.poses)
        placed = [i for i, p in enumerate(poses) if judge_block(p).success and i != state.grasped_index]
        if len(placed) == 1:
            pushed = placed[0]
        time.sleep(0.05)
    away = -1.0 if state.class_names[pushed] == names[0] else 1.0     # along the strip, from the other
    x, y, _ = block_classes.block_class(state.class_names[pushed]).slot_position_m()
    res = push(index=pushed, mode="place", x=x + 0.02 * away, y=y, yaw=math.pi / 2)   # 2 cm off its slot
    assert res.ok, res.message
    assert wait_exit(client, EPISODE_TIMEOUT_S) == 0, client.log()
    result = json.loads(result_path.read_text())
    again = [r for r in result["records"] if r.get("set_again") and r["placed"]]
    assert [r["block"]["class_name"] for r in again][:1] == [state.class_names[pushed]], client.log()
    assert sorted(result["confirmed"]) == sorted(names), client.log()
    assert_all_in_slots(rospy_node, client)


def _episode(rospy_node, system, tmp_path: Path, seed: int, busy_processes: int) -> tuple[dict, list[TruePose]]:
    """One episode of a 3-block scene with `busy_processes` spinning beside it: (the client's
    result, the blocks' final poses)."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(busy_processes)]
    try:
        reset_scene(rospy_node, seed=seed, n_blocks=3)
        client, result_path = start_client(system, tmp_path)
        assert wait_exit(client, EPISODE_TIMEOUT_S) == 0, client.log()
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()
    result = json.loads(result_path.read_text())
    assert result["finished"] and len(result["confirmed"]) == 3, client.log()
    assert_all_in_slots(rospy_node, client)
    return result, ground_truth(rospy_node)


def test_a_loaded_machine_gives_the_same_outcome(rospy_node, system, tmp_path):
    """The same scene idle and with two processes keeping both cores of a small machine busy:
    the paths (followed on the simulation's clock, the robot waiting for the measured arm
    itself) and the frames (their noise drawn from the scene's events, not from the count of
    frames a busy camera renders) give the same blocks read, the same moves and the same final
    poses."""
    idle, idle_end = _episode(rospy_node, system, tmp_path / "idle", seed=105, busy_processes=0)
    busy, busy_end = _episode(rospy_node, system, tmp_path / "busy", seed=105, busy_processes=2)

    def moves(result):
        return [(r["block"]["class_name"], r["destination"], r["placed"]) for r in result["records"]]
    assert moves(busy) == moves(idle)
    for a, b in zip(idle["records"], busy["records"]):
        assert math.dist(a["block"]["position_m"], b["block"]["position_m"]) < 0.001, (a, b)
        # each path's simulated time: only its two checks by the client (the grasp's lift, the
        # release) cost wall-time latency; a path cut at every wait took 1.8 s longer loaded
        assert abs(a["motion_s"] - b["motion_s"]) < 0.5, (a, b)
    for a, b in zip(idle_end, busy_end):
        assert a.class_name == b.class_name and math.dist(a.position_m, b.position_m) < 0.001, (a, b)


# ---- what a viewer sees: vision/markers, movement/tool_path and RViz itself ----------------------

class Latest:
    """The messages of one topic as they arrive, each with the wall time (time.monotonic) it came."""

    def __init__(self, rospy, topic: str, msg_type) -> None:
        self.got: list = []
        self.sub = rospy.Subscriber(topic, msg_type, lambda m: self.got.append((time.monotonic(), m)))

    def after(self, t0: float, timeout_s: float = 10.0, fits=lambda m: True):
        """(arrival, message) of the first one that came after t0 and fits."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            fresh = [(t, m) for t, m in self.got if t > t0 and fits(m)]
            if fresh:
                return fresh[0]
            time.sleep(0.01)
        pytest.fail(f"nothing on {self.sub.name} within {timeout_s} s; {len(self.got)} message(s) came")


def test_vision_markers_come_with_each_answer_and_replace_the_last(rospy_node, system):
    """Markers are measured to the answer by bench/viz_bench.py; here: they come with it, whole."""
    from visualization_msgs.msg import Marker, MarkerArray
    from ur5_block_sorter.client import places
    from ur5_block_sorter.srv import GetBlocks
    reset_scene(rospy_node, seed=106, n_blocks=2)
    markers = Latest(rospy_node, "/vision/markers", MarkerArray)
    markers.after(0.0)                                  # the latched last one, before this test's calls
    for _ in range(2):                                  # a second answer replaces the first
        t_call = time.monotonic()
        answer = rospy_node.ServiceProxy("/vision", GetBlocks)()
        t_answer = time.monotonic()
        t_markers, arr = markers.after(t_call)
        assert t_markers < t_answer + 1.0
        assert arr.markers[0].action == Marker.DELETEALL
        by_ns: dict[str, list] = {}
        for m in arr.markers[1:]:
            assert m.action == Marker.ADD and m.header.frame_id == "world"
            by_ns.setdefault(m.ns, []).append(m)
        outlines = by_ns["blocks"]
        assert len(outlines) == answer.n_blocks >= 1
        for pose, name, outline, label in zip(answer.poses, answer.blocks_id, outlines, by_ns["labels"]):
            assert (outline.pose.position.x, outline.pose.position.y) == pytest.approx((pose.position.x, pose.position.y))
            assert label.text.split()[0] == name and 0 < float(label.text.split()[1]) <= 1
        assert len([m for m in by_ns["slots"] if m.type == Marker.LINE_STRIP]) == len(block_classes.CLASS_NAMES)
        assert len(by_ns["look_again_spots"]) == len(places.LOOK_SPOTS_XY_M)
    markers.sub.unregister()


def test_movement_tool_path_is_the_tcps_way_through_the_served_path(rospy_node, system):
    from nav_msgs.msg import Path as NavPath
    from ur5_block_sorter import frames, ur5_motion
    from ur5_block_sorter.srv import GetBlocks, MovementHandler
    reset_scene(rospy_node, seed=107, n_blocks=2)
    answer = rospy_node.ServiceProxy("/vision", GetBlocks)()
    assert answer.n_blocks >= 1
    way = Latest(rospy_node, "/movement/tool_path", NavPath)
    served = rospy_node.ServiceProxy("/movement_handler", MovementHandler)(pose=answer.poses[0],
                                                                           block_id=answer.blocks_id[0])
    # the path of this call, not one an earlier test left latched
    _, msg = way.after(0.0, fits=lambda m: len(m.poses) == len(served.path.points))
    way.sub.unregister()
    assert msg.header.frame_id == "world"
    for k in (0, len(msg.poses) // 2, -1):
        p_base, _ = ur5_motion.tool_pose(served.path.points[k].positions[:6])
        p = msg.poses[k].pose.position
        assert (p.x, p.y, p.z) == pytest.approx(tuple(frames.base_to_world(p_base)), abs=1e-9)
    due = [(m.header.stamp - msg.header.stamp).to_sec() for m in msg.poses]
    assert due == pytest.approx([pt.time_from_start.to_sec() for pt in served.path.points], abs=1e-6)
    slot = block_classes.block_class(answer.blocks_id[0]).slot_position_m()
    end = msg.poses[-1].pose.position
    assert math.hypot(end.x - slot[0], end.y - slot[1]) < 0.01        # it ends above the block's slot


def test_rviz_with_the_shipped_setup_shows_the_robot_and_the_markers(rospy_node, system, tmp_path):
    """RViz itself, headless (Xvfb), with rviz/sorter.rviz less its point cloud: the cloud shows
    the robot and the blocks as the camera sees them, so it is left out for this check, which
    must see the robot model and the markers drawn from their own topics."""
    from ur5_block_sorter.system import rviz
    from ur5_block_sorter.srv import GetBlocks, MovementHandler
    reason = rviz.missing()
    if reason:
        pytest.skip(reason)
    reset_scene(rospy_node, seed=108, n_blocks=2)
    answer = rospy_node.ServiceProxy("/vision", GetBlocks)()
    rospy_node.ServiceProxy("/movement_handler", MovementHandler)(pose=answer.poses[0], block_id=answer.blocks_id[0])
    config = tmp_path / "sorter_without_cloud.rviz"
    text = paths.rviz_config_path().read_text()
    cloud = text.index("Class: rviz/PointCloud2")
    enabled = text.index("Enabled: true", cloud)
    config.write_text(text[:enabled] + "Enabled: false" + text[enabled + len("Enabled: true"):])
    image = rviz.capture_rviz(tmp_path / "rviz.png", wait_s=25.0, env=system.master.env, config=config)
    check = rviz.check_view(image)
    assert check.problems() == [], f"{check}; capture in {tmp_path / 'rviz.png'}"

def _listening_sockets(pids: set[int]) -> list:
    return [c for c in psutil.net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN and c.pid in pids]


def _tree(pid: int) -> set[int]:
    root = psutil.Process(pid)
    return {root.pid, *(p.pid for p in root.children(recursive=True))}


def _stop_start_system(proc: subprocess.Popen | None, pids: set[int]) -> None:
    """Clean-up after a failed assertion: Ctrl-C first (start_system stops its nodes), then
    kill whatever of the recorded process tree is left (the nodes run in their own groups)."""
    if proc is not None and proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
    for pid in pids:
        try:
            psutil.Process(pid).kill()
        except psutil.Error:
            pass


def test_start_system_listens_on_loopback_and_stops_only_what_it_started(tmp_path):
    bystander = subprocess.Popen(["sleep", "600"], start_new_session=True)
    pids: set[int] = set()
    port = RosMaster().port
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}")
    proc = subprocess.Popen(
        [sys.executable, str(script("start_system")), "--keep-alive", "--blocks", "1",
         "--run-dir", str(tmp_path / "run")], env=env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        lines = []
        deadline = time.monotonic() + 240
        for line in proc.stdout:
            lines.append(line)
            if "services are up" in line:
                break
            assert time.monotonic() < deadline, "".join(lines)
        else:
            pytest.fail("start_system ended early:\n" + "".join(lines))
        pids = _tree(proc.pid)
        assert len(pids) >= 5, "roscore, sim, movement and vision nodes expected"
        sockets = _listening_sockets(pids)
        assert sockets, "the nodes must listen somewhere"
        exposed = [c for c in sockets if c.laddr.ip not in ("127.0.0.1", "::1")]
        assert not exposed, f"sockets listening beyond loopback: {exposed}"
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        time.sleep(0.5)
        alive = [p for p in pids if psutil.pid_exists(p) and psutil.Process(p).status() != "zombie"]
        assert not alive, f"processes left running: {alive}"
        assert bystander.poll() is None, "start_system must not stop what it did not start"
    finally:
        _stop_start_system(proc, pids)
        bystander.kill()


def test_start_system_leaves_a_running_master_alone(tmp_path):
    master = RosMaster(ros_home=tmp_path / "ros_home").start()
    proc, pids = None, set()
    try:
        proc = subprocess.Popen(
            [sys.executable, str(script("start_system")), "--keep-alive", "--blocks", "1",
             "--run-dir", str(tmp_path / "run")], env=master.env, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True, start_new_session=True)
        for line in proc.stdout:
            if "services are up" in line or "error" in line:
                break
        assert "services are up" in line, line
        pids = _tree(proc.pid)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        assert master.is_up(), "the master start_system did not start must survive it"
    finally:
        _stop_start_system(proc, pids)
        master.stop()


def test_start_system_runs_an_episode_on_the_exported_meshes_and_reports_them(tmp_path):
    # The user's way in: a folder of STL files in locosim's layout (here the project's own
    # models exported), checked, loaded by the simulation, sorted end to end.
    from ur5_block_sorter.sim.block_models import export_stl
    meshes = tmp_path / "meshes"
    export_stl(meshes, "locosim")
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{RosMaster().port}",
               UR5BS_MESH_CACHE=str(tmp_path / "cache"))
    run = subprocess.run(
        [sys.executable, str(script("start_system")), "--blocks", "2", "--seed", "11",
         "--block-meshes", str(meshes), "--run-dir", str(tmp_path / "run"), "--timeout", "400"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=500)
    assert "block meshes of" in run.stdout and "checked" in run.stdout, run.stdout[-3000:]
    report = json.loads((tmp_path / "run" / "report.json").read_text())
    assert report["block_meshes"] == str(meshes.resolve())
    assert [b["success"] for b in report["blocks"]] == [True, True], run.stdout[-3000:]
    assert run.returncode == 0, run.stdout[-3000:]


def test_start_system_refuses_a_bad_mesh_folder_before_starting_anything(tmp_path):
    from ur5_block_sorter.sim.block_models import export_stl
    meshes = tmp_path / "meshes"
    export_stl(meshes, "flat")
    (meshes / "X1-Y3-Z2-FILLET.stl").unlink()
    port = RosMaster().port
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}", UR5BS_MESH_CACHE=str(tmp_path / "cache"))
    run = subprocess.run(
        [sys.executable, str(script("start_system")), "--block-meshes", str(meshes),
         "--run-dir", str(tmp_path / "run")], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode != 0
    assert "lacks 1 class(es): X1-Y3-Z2-FILLET" in run.stderr + run.stdout
    assert not (tmp_path / "run").exists()          # stopped before a run folder, a master or a node
    assert not rosgraph.Master("/t", master_uri=f"http://localhost:{port}").is_online()
