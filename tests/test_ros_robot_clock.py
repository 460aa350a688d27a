"""ros.robot on a simulation whose clock stops (a broken physics stops /clock): the client's robot
says so (RobotStopped) instead of waiting for simulated time that never comes, and the cascade
ends the episode naming it. A node of the test's own, on a roscore of its own (use_sim_time)."""
from __future__ import annotations

import subprocess
import sys
import time

from ur5_block_sorter.client import Cascade, CascadeConfig, DetectedBlock, RobotStopped, VisionAnswer

NODE = r"""
import threading, time
import numpy as np
import rospy
from rosgraph_msgs.msg import Clock
from ur5_block_sorter.ros import robot as robot_mod
robot_mod.CLOCK_STALL_WALL_S = 2.0
rospy.init_node("clock_stall_probe")
pub = rospy.Publisher("/clock", Clock, queue_size=10)
def tick():                      # 1 s of wall time of a running clock, then it stops
    t0 = time.monotonic()
    t = 0.0
    while time.monotonic() - t0 < 1.0:
        t += 0.01
        pub.publish(Clock(clock=rospy.Time.from_sec(t)))
        time.sleep(0.01)
threading.Thread(target=tick, daemon=True).start()
robot = robot_mod.RosRobot(np.zeros(8), arrival_timeout_s=5.0)
started = time.monotonic()
try:
    robot.current_q(timeout_s=60.0)      # no joint state ever comes; 60 s of a clock that stops
    print("RETURNED")
except robot_mod.RobotStopped as err:
    print(f"STOPPED after {time.monotonic() - started:.1f} s: {err}")
"""


def test_a_stopped_clock_ends_the_wait_saying_so(private_master):
    subprocess.run(["rosparam", "set", "/use_sim_time", "true"], env=private_master.env, check=True, timeout=30)
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-c", NODE], env=private_master.env, capture_output=True, text=True,
                          timeout=60)
    assert "STOPPED after" in done.stdout, done.stdout + done.stderr
    assert "its clock has not moved for 2 s of wall time" in done.stdout
    assert time.monotonic() - started < 30


def test_the_cascade_ends_the_episode_when_the_robot_stops():
    class StoppedRobot:
        def clear_view(self):
            pass

        def execute(self, path):
            raise RobotStopped("its clock has not moved for 15 s of wall time (t = 12.00 s)")

    answer = VisionAnswer((DetectedBlock("X1-Y2-Z2", (0.4, 0.5, 0.889), 0.0),), finished=False)
    lines: list[str] = []
    result = Cascade(lambda: answer, lambda block: block, StoppedRobot(), CascadeConfig(vision_retry_wait_s=0),
                     log=lines.append, sleep=lambda s: None).run()
    assert not result.finished and result.rounds == 1 and not result.placed
    assert result.reason.startswith("the robot stopped: its clock has not moved")
