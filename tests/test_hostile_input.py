"""A bounded hostile-input suite on a real roscore: a few hundred malformed or hostile requests
(ur5_block_sorter.testing.hostile) to every service and the command topic of the running nodes.
None may go unanswered, kill a node, be served when it is bad, or leave the simulation broken;
after every phase a valid plan is served and /vision tells the truth about the table."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter.testing.hostile_driver import Tally, burst, check_health, publish_commands, rss_mb, run_requests
from ur5_block_sorter.testing.ros_harness import NodeProcess, python_node, script
from ur5_block_sorter.testing import hostile

pytestmark = pytest.mark.timeout(600)


@pytest.fixture(scope="module")
def system(ros_master, rospy_node, tmp_path_factory):
    import rosgraph
    master = rosgraph.Master("/pytest_hostile", master_uri=ros_master.uri)
    master.setParam("/use_sim_time", True)
    logs = tmp_path_factory.mktemp("hostile_logs")
    nodes = []
    try:
        for name, params in (("sim_node", ["_blocks:=4", "_seed:=3"]), ("movement_node", []),
                             ("vision_node", ["_publish_debug:=false"])):
            nodes.append(NodeProcess(python_node(script(name), *params), ros_master.env, logs / f"{name}.log",
                                     name=name).start())
        for node, service in zip(nodes, ("/sim/reset", "/movement_handler", "/vision")):
            node.wait_for_service(service, 180)
        yield nodes
    finally:
        for node in reversed(nodes):
            node.stop()
        master.deleteParam("/use_sim_time")


def _valid_plan(rng):
    return next(r for r in hostile.movement_requests(rng, 100) if r.valid)


def test_hostile_requests_are_refused_and_the_system_keeps_serving(system):
    rng = np.random.default_rng(20261216)
    # The baseline after one healthy round (a plan, a frame): a node's first frame and first
    # inference allocate for good (vision keeps its frames' heap blocks, ~150-220 MB).
    assert check_health(_valid_plan(rng)).ok
    start_rss = rss_mb(system)
    tally = Tally()
    phases = [
        ("movement", lambda: run_requests(hostile.movement_requests(rng, 150), tally)),
        ("reset", lambda: run_requests(hostile.reset_requests(rng, 30), tally)),
        ("push", lambda: run_requests(hostile.push_requests(rng, 60, n_blocks=4), tally)),
        ("commands", lambda: publish_commands(hostile.command_messages(rng, 40))),
    ]
    from ur5_block_sorter.srv import SimReset
    import rospy
    for name, phase in phases:
        if name == "push":
            assert rospy.ServiceProxy("/sim/reset", SimReset)(seed=5, n_blocks=4, classes=[]).ok
        moved = phase()
        if name == "commands":
            assert moved < 1e-3, f"bad commands moved the arm by {moved:.4f} rad"
        health = check_health(_valid_plan(rng))
        assert health.ok, f"after the {name} phase: {health.problems}"
        assert all(node.running() for node in system), f"a node died in the {name} phase"
    requests = [r for r in hostile.movement_requests(rng, 400)][:100]
    lost = burst(requests, tally, within_s=10.0)
    assert lost == 0, f"{lost} of {len(requests)} concurrent calls got no answer"
    assert (tally.hung, tally.bad_accepted, tally.valid_refused, tally.messages_without_reason,
            tally.messages_too_long) == (0, 0, 0, 0, 0), tally.examples
    assert tally.requests > 300
    grown = {k: rss_mb(system)[k] - v for k, v in start_rss.items()}
    assert all(g < 200 for g in grown.values()), grown
