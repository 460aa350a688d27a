"""Sends ur5_block_sorter.testing.hostile's requests to a running system and scores the answers.

Used by tests/test_hostile_input.py (a few hundred requests) and bench/fuzz_bench.py (1000+).
A request is answered when its call returns or raises within HANG_S; it is served when it
returns a path / ok = true. A bad request served is `bad_accepted`; a valid one refused is
`valid_refused`. After every phase the system must still serve a valid plan, say the truth
about the table (/vision not `finished` while blocks lie on it) and hold a sane world.
"""
from __future__ import annotations

import math
import struct
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import psutil

from ur5_block_sorter.testing.hostile import HostileRequest

HANG_S = 10.0
#: A refusal says why in a sentence or two; it never echoes a megabyte of request back.
MAX_MESSAGE_CHARS = 600


@dataclass
class Tally:
    requests: int = 0
    answered: int = 0
    refused: int = 0
    served: int = 0
    hung: int = 0
    bad_accepted: int = 0
    valid_refused: int = 0
    messages_without_reason: int = 0
    messages_too_long: int = 0
    answer_s: list = field(default_factory=list)
    examples: list = field(default_factory=list)      # (what, outcome) of every miss, the first few

    def add(self, req: HostileRequest, outcome: "Outcome") -> None:
        self.requests += 1
        if not outcome.answered:
            self.hung += 1
            self._example(req, "no answer")
            return
        self.answered += 1
        self.answer_s.append(outcome.seconds)
        if outcome.served:
            self.served += 1
            if not req.valid:
                self.bad_accepted += 1
                self._example(req, "served")
        else:
            self.refused += 1
            if req.valid:
                self.valid_refused += 1
                self._example(req, "refused: " + outcome.message[:200])
            if len(outcome.message.strip()) < 10:
                self.messages_without_reason += 1
                self._example(req, f"refused without a reason: {outcome.message!r}")
            elif len(outcome.message) > MAX_MESSAGE_CHARS:
                self.messages_too_long += 1
                self._example(req, f"a message of {len(outcome.message)} characters")

    def _example(self, req: HostileRequest, what: str) -> None:
        if len(self.examples) < 20:
            fields = {k: (v if len(repr(v)) < 80 else repr(v)[:80] + "...") for k, v in req.fields.items()}
            self.examples.append(f"{req.service} {req.what} {fields}: {what}")

    def p99_s(self) -> float:
        return float(np.percentile(self.answer_s, 99)) if self.answer_s else 0.0


@dataclass
class Outcome:
    answered: bool
    served: bool = False
    message: str = ""
    seconds: float = 0.0


def _build(req: HostileRequest):
    """(service class, request object) of a HostileRequest."""
    from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
    from ur5_block_sorter.srv import (MovementHandler, MovementHandlerRequest, SimPushBlock, SimPushBlockRequest,
                                      SimReset, SimResetRequest)
    f = req.fields
    if req.service == "/movement_handler":
        return MovementHandler, MovementHandlerRequest(
            pose=Pose(Point(*f["position"]), Quaternion(*f["orientation"])), block_id=f["block_id"])
    if req.service == "/sim/reset":
        return SimReset, SimResetRequest(seed=f["seed"], n_blocks=f["n_blocks"], classes=f["classes"])
    if req.service == "/sim/push_block":
        return SimPushBlock, SimPushBlockRequest(index=f["index"], mode=f["mode"],
                                                 velocity=Vector3(*f.get("velocity", (0, 0, 0))),
                                                 x=f.get("x", 0.0), y=f.get("y", 0.0), yaw=f.get("yaw", 0.0))
    raise ValueError(f"unknown service {req.service}")


def call(req: HostileRequest, hang_s: float = HANG_S) -> Outcome:
    """Send one request from a worker thread; not answered within hang_s counts as hung."""
    import rospy
    srv_class, msg = _build(req)
    box: dict = {}

    def run():
        t0 = time.perf_counter()
        try:
            res = rospy.ServiceProxy(req.service, srv_class)(msg)
            if req.service == "/movement_handler":
                box["out"] = Outcome(True, len(res.path.points) > 0, "", time.perf_counter() - t0)
            else:
                box["out"] = Outcome(True, bool(res.ok), res.message, time.perf_counter() - t0)
        except (rospy.ServiceException, rospy.ROSSerializationException, ValueError, TypeError,
                struct.error) as exc:
            box["out"] = Outcome(True, False, str(exc), time.perf_counter() - t0)

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(hang_s)
    return box.get("out", Outcome(False))


def run_requests(requests, tally: Tally, hang_s: float = HANG_S) -> None:
    for req in requests:
        tally.add(req, call(req, hang_s))


def burst(requests, tally: Tally, within_s: float) -> int:
    """All requests at once (a barrier releases them together); returns how many got no answer
    within `within_s`."""
    barrier = threading.Barrier(len(requests))
    outcomes: list = [None] * len(requests)

    def one(i):
        barrier.wait()
        outcomes[i] = call(requests[i], within_s)

    threads = [threading.Thread(target=one, args=(i,), daemon=True) for i in range(len(requests))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(within_s + 5)
    lost = 0
    for req, out in zip(requests, outcomes):
        out = out or Outcome(False)
        lost += not out.answered
        tally.add(req, out)
    return lost


def publish_commands(messages, settle_s: float = 0.5) -> float:
    """Publish bad joint commands; returns the largest arm joint move seen meanwhile (rad)."""
    import rospy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    pub = rospy.Publisher("/ur5/joint_group_pos_controller/command", Float64MultiArray, queue_size=100)
    before = rospy.wait_for_message("/ur5/joint_states", JointState, timeout=10)
    deadline = time.monotonic() + 5
    while pub.get_num_connections() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    for data in messages:
        pub.publish(Float64MultiArray(data=data))
    time.sleep(settle_s)
    after = rospy.wait_for_message("/ur5/joint_states", JointState, timeout=10)
    pub.unregister()
    return float(np.max(np.abs(np.array(after.position[:6]) - np.array(before.position[:6]))))


@dataclass
class Health:
    ok: bool
    problems: list


def check_health(valid_plan: HostileRequest) -> Health:
    """The system after a phase: a valid plan is served, the world is sane, and /vision tells
    the truth about the table (not finished while blocks lie on it)."""
    import rospy
    from ur5_block_sorter.srv import GetBlocks, SimGroundTruth
    problems = []
    out = call(valid_plan)
    if not (out.answered and out.served):
        problems.append(f"a valid plan was not served: {out.message[:200] or 'no answer'}")
    truth = rospy.ServiceProxy("/sim/ground_truth", SimGroundTruth)()
    if truth.broken_reason:
        problems.append(f"the simulation broke: {truth.broken_reason}")
    on_table = 0
    for name, pose in zip(truth.class_names, truth.poses):
        p = (pose.position.x, pose.position.y, pose.position.z)
        if not all(math.isfinite(v) for v in p):
            problems.append(f"{name} has a non-finite pose")
        elif p[2] < 0.85:
            problems.append(f"{name} left the table (z = {p[2]:.3f})")
        elif 0 <= p[0] <= 1 and 0.17 <= p[1] <= 0.8 and p[2] < 0.95:
            on_table += 1
    try:
        answer = rospy.ServiceProxy("/vision", GetBlocks)()
        if on_table and answer.finished:
            problems.append(f"/vision said finished with {on_table} block(s) on the table")
    except rospy.ServiceException as exc:
        if not on_table or "table" not in str(exc):
            problems.append(f"/vision failed: {str(exc)[:200]}")
    return Health(not problems, problems)


def rss_mb(nodes) -> dict:
    """Resident memory (MB) of each node process, children included."""
    out = {}
    for node in nodes:
        try:
            proc = psutil.Process(node.pid)
            procs = [proc] + proc.children(recursive=True)
            out[node.name] = round(sum(p.memory_info().rss for p in procs) / 2**20, 1)
        except (psutil.Error, TypeError):
            out[node.name] = None
    return out
