#!/usr/bin/env python3
"""Hostile-input benchmark: over a thousand malformed or hostile requests to a running system.

Starts a private roscore (use_sim_time), sim_node, movement_node and vision_node, then sends,
in phases, the requests of ur5_block_sorter.testing.hostile (seeded by --seed):
/movement_handler (--movement), /sim/reset (--resets), /sim/push_block (--pushes), bad joint
commands on the command topic (--commands), and a burst of --burst concurrent /movement_handler
calls (half valid). After every phase the system must serve a valid plan, hold a sane world and
not say `finished` while blocks lie on the table (ur5_block_sorter.testing.hostile_driver.check_health).

Last line, JSON: requests, answered, refused, served, hung, bad_accepted, valid_refused,
node_deaths, unhealthy_phases (with their problems), burst_lost, p99_answer_s, max_rss_mb and
rss_growth_mb per node (from a baseline taken after one healthy round: a plan and a frame).

    python bench/fuzz_bench.py --seed 0
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

import record  # noqa: E402
from ur5_block_sorter.testing import hostile  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--movement", type=int, default=600)
    p.add_argument("--resets", type=int, default=120)
    p.add_argument("--pushes", type=int, default=200)
    p.add_argument("--commands", type=int, default=200)
    p.add_argument("--burst", type=int, default=200)
    record.add_option(p)
    a = p.parse_args(argv)
    recording = record.begin(__file__, a.record, sys.argv[1:] if argv is None else argv)

    import rosgraph
    from ur5_block_sorter.testing.hostile_driver import Tally, burst, check_health, publish_commands, rss_mb, run_requests
    from ur5_block_sorter.testing.ros_harness import NodeProcess, RosMaster, python_node, script

    master = RosMaster(ros_home=Path(tempfile.mkdtemp(prefix="fuzz_bench_"))).start()
    os.environ.update(ROS_MASTER_URI=master.uri, ROS_HOME=str(master.ros_home), ROS_HOSTNAME="localhost")
    rosgraph.Master("/fuzz_bench", master_uri=master.uri).setParam("/use_sim_time", True)
    nodes = []
    try:
        for name, params in (("sim_node", ["_blocks:=4", f"_seed:={a.seed}"]), ("movement_node", []),
                             ("vision_node", ["_publish_debug:=false"])):
            nodes.append(NodeProcess(python_node(script(name), *params), master.env,
                                     master.ros_home / f"{name}.log", name=name).start())
        for node, service in zip(nodes, ("/sim/reset", "/movement_handler", "/vision")):
            node.wait_for_service(service, 180)
        import rospy
        from ur5_block_sorter.srv import SimReset
        rospy.init_node("fuzz_bench", anonymous=True, disable_signals=True)
        rng = np.random.default_rng(a.seed)
        # baseline after one healthy round: the first frame and inference allocate for good
        check_health(next(r for r in hostile.movement_requests(rng, 100) if r.valid))
        start = rss_mb(nodes)
        peak = dict(start)
        tally = Tally()
        unhealthy, moved_by_commands, burst_lost = {}, 0.0, 0

        def after(phase):
            health = check_health(next(r for r in hostile.movement_requests(rng, 100) if r.valid))
            if not health.ok:
                unhealthy[phase] = health.problems
            for k, v in rss_mb(nodes).items():
                peak[k] = max(peak.get(k) or 0.0, v or 0.0)
            print(f"{phase}: {tally.requests} requests so far, hung {tally.hung}, bad accepted "
                  f"{tally.bad_accepted}, valid refused {tally.valid_refused}, healthy {health.ok}", flush=True)

        run_requests(hostile.movement_requests(rng, a.movement), tally)
        after("movement")
        run_requests(hostile.reset_requests(rng, a.resets), tally)
        after("reset")
        rospy.ServiceProxy("/sim/reset", SimReset)(seed=a.seed + 1, n_blocks=6, classes=[])
        run_requests(hostile.push_requests(rng, a.pushes, n_blocks=6), tally)
        after("push")
        moved_by_commands = publish_commands(hostile.command_messages(rng, a.commands))
        after("commands")
        burst_lost = burst(hostile.movement_requests(rng, a.burst), tally, within_s=30.0)
        after("burst")
        result = {
            "seed": a.seed, "requests": tally.requests, "answered": tally.answered, "refused": tally.refused,
            "served": tally.served, "hung": tally.hung, "bad_accepted": tally.bad_accepted,
            "valid_refused": tally.valid_refused, "messages_without_reason": tally.messages_without_reason,
            "messages_too_long": tally.messages_too_long,
            "node_deaths": sum(not n.running() for n in nodes), "unhealthy_phases": unhealthy,
            "bad_commands": a.commands, "arm_moved_by_bad_commands_rad": round(moved_by_commands, 6),
            "burst": a.burst, "burst_lost": burst_lost, "p99_answer_s": round(tally.p99_s(), 3),
            "max_rss_mb": peak,
            "rss_growth_mb": {k: round((peak[k] or 0) - (start[k] or 0), 1) for k in start},
            "examples": tally.examples[:10],
        }
    finally:
        for node in reversed(nodes):
            node.stop()
        master.stop()
    print(json.dumps(result))
    if recording:
        recording.write(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
