"""What scripts/start_system reads of a running episode over ROS: the simulation's ground truth
(evaluation only), the simulated time, the first and last debug images of vision, the external
robot's topics, rosbag's recorder. The episode's logic is in system/; this is the ROS side."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import rospy
from sensor_msgs.msg import Image

from ur5_block_sorter.ros import names
from ur5_block_sorter.ros.names import in_root


def ground_truth():
    """The answer of sim/ground_truth (evaluation only): class, pose and state of every block,
    and why the physics broke ("" while it is sound)."""
    from ur5_block_sorter.srv import SimGroundTruth
    return rospy.ServiceProxy(in_root(names.SIM_GROUND_TRUTH), SimGroundTruth)()


def sim_now(timeout_s: float = 30.0) -> float:
    """Simulated time (s) from /clock. rospy reads 0 until this node's first /clock message
    has arrived (just after init_node), which would count the whole start-up into the episode."""
    deadline = time.monotonic() + timeout_s
    while (now := rospy.get_rostime()).is_zero():
        if time.monotonic() > deadline:
            raise RuntimeError(f"no /clock message within {timeout_s:.0f} s")
        time.sleep(0.01)
    return now.to_sec()


class DebugImages:
    """Keeps the first and the latest vision/debug_image, to save them as PNGs."""

    def __init__(self) -> None:
        self.first = None
        self.last = None
        rospy.Subscriber(in_root(names.VISION_DEBUG_IMAGE), Image, self._on_image, queue_size=2)

    def _on_image(self, msg) -> None:
        img = np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.width, -1)
        if msg.encoding.lower().startswith("rgb"):
            img = img[..., ::-1]
        if self.first is None:
            self.first = img.copy()
        self.last = img.copy()

    def save(self, run_dir: Path) -> list[str]:
        """camera_start.png and camera_end.png in run_dir; the names of those written."""
        import cv2
        saved = []
        for label, img in (("camera_start.png", self.first), ("camera_end.png", self.last)):
            if img is not None:
                cv2.imwrite(str(run_dir / label), img)
                saved.append(label)
        return saved


def wait_for_topics(topics: Sequence[str], timeout_s: float, say: Callable[[str], None]) -> None:
    """One message on each topic within timeout_s (wall) each; RuntimeError naming the silent
    ones (an external robot must publish SPEC.md's topics)."""
    silent = []
    for topic in topics:
        try:
            rospy.wait_for_message(topic, rospy.AnyMsg, timeout=timeout_s)
            say(f"{topic}: a message came")
        except rospy.ROSException:
            silent.append(topic)
    if silent:
        raise RuntimeError(f"--robot external: no message on {', '.join(silent)} within {timeout_s:.0f} s "
                           "each; the robot and camera must publish SPEC.md's topics (docs/interface.md)")


def rosbag_recorder() -> str:
    """rosbag's C++ recorder itself. `rosbag record` is a Python wrapper that leaves at Ctrl-C
    while its recorder child still closes the bag, and stopping the process group then would kill
    the recorder before the bag is whole (left as FILE.bag.active)."""
    import roslib.packages
    found = roslib.packages.find_node("rosbag", "record")
    if not found:
        raise RuntimeError("--record: rosbag's record executable is not installed (python3-rosbag)")
    return found[0]
