"""Every node's private parameters, declared once (params.Param): name, default, allowed values,
unit and meaning. The nodes read them through params.read_all; docs/nodes.md carries these
tables, written by `python -m ur5_block_sorter.ros.node_params --write docs/nodes.md` (a test
keeps the two the same). No rospy here."""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from ur5_block_sorter import block_pose
from ur5_block_sorter.client.node_params import CLIENT_PARAMS
from ur5_block_sorter.params import Param, markdown_table
from ur5_block_sorter.ros import names

#: ~timeout_s of the vision node at most (wall s): no value may make a request wait without end.
VISION_MAX_TIMEOUT_S = 60.0
#: ~listen_backlog of the movement node at most (the kernel's somaxconn ceiling).
MAX_LISTEN_BACKLOG = 65535
#: sim.config.SimConfig's physics_hz and sim.spawner.MAX_BLOCKS, written here so that the other
#: nodes need not import the simulation (tests/test_node_params.py keeps them equal).
PHYSICS_HZ = 240.0
MAX_BLOCKS = 40

SIM_PARAMS: tuple[Param, ...] = (
    Param("~blocks", 8, "int", "blocks of the first scene", lo=0, hi=MAX_BLOCKS),
    Param("~seed", 0, "int", "seed of the first scene (the same seed, the same scene)", lo=0, hi=2**31 - 1),
    Param("~classes", None, "custom", "the first scene's classes, as a list or comma/space separated names; "
          "empty: random", allowed_text="class names (docs/blocks.md), or empty"),
    Param("~poses", "upright", "choice", "how the blocks of a scene rest: upright, or any (each on its "
          "bottom, a lateral side or its top, drawn with the seed, then settled by the physics)",
          choices=block_pose.POSES),
    Param("~design", "", "text", "the first scene holds this design's bill of materials (a design file, "
          "docs/designs.md, or a shipped design's name) and ~distractors more blocks, none over its site; "
          "~blocks and ~classes are then unused; empty: none"),
    Param("~distractors", 2, "int", "with ~design: blocks of random classes (drawn with the seed) beside the "
          "materials", lo=0, hi=10),
    Param("~keep_clear_xy_m", [], "custom", "world rectangles no block of the first scene spawns over, 4 "
          "values each (x_min y_min x_max y_max; a design's site)", "m",
          allowed_text="a list of 4 finite numbers per rectangle, min < max, or empty"),
    Param("~noise", 0.002, "number", "sigma of the depth noise (camera z); the course's value is 0.007",
          "m", lo=0.0, hi=0.05),
    Param("~realtime", False, "bool", "time at real time always (false: as fast as the CPU allows while "
          "something moves)"),
    Param("~rest_realtime", True, "bool", "while the world is at rest (the arm still, no command for 0.25 s), "
          "time runs at real time: the robot then waits for its software"),
    Param("~camera_rate", 1.0, "rate", "camera frames per second of simulated time (and always once the "
          "arm has stood still for 0.25 s, after a reset, and for a new listener)", "Hz", hi=PHYSICS_HZ),
    Param("~camera_max_wall_hz", 2.0, "rate", "frames at the camera rate at most this often in wall time",
          "Hz", hi=1000.0),
    Param("~image_width", 1280, "int", "camera image width", "px", lo=16, hi=4096),
    Param("~image_height", 720, "int", "camera image height", "px", lo=16, hi=4096),
    Param("~renderer", "auto", "choice", "the camera's renderer: auto takes EGL where it works, else the "
          "slower tiny renderer", choices=("auto", "egl", "tiny")),
    Param("~publish_rate", 100.0, "rate", "joint states and /clock per second of simulated time", "Hz",
          hi=PHYSICS_HZ),
    Param("~tf_rate", 30.0, "rate", "the links' /tf per second of simulated time (while someone listens)",
          "Hz", hi=PHYSICS_HZ),
    Param("~prepare_frame_at_rest", True, "bool", "render the camera's view once the world is at rest and "
          "at each sim/reset, unsent, so that the next frame of the unchanged scene costs only its noise"),
    Param("~block_meshes", "", "text", "a folder of the 11 classes' STL files (locosim's layout or flat), "
          "checked before the node starts; empty: the project's block models"),
    Param("~block_mesh_cache", "", "text", "where those meshes' URDFs and convex parts are kept; empty: "
          "runs/block_mesh_cache"),
)

VISION_PARAMS: tuple[Param, ...] = (
    Param("~method", "fit", "choice", "fit: the footprint fit; report: the report's vertex method",
          choices=("fit", "report")),
    Param("~timeout_s", 5.0, "seconds", "wall time a request waits for a frame, so that a stopped "
          "simulation cannot hang a call", "s", hi=VISION_MAX_TIMEOUT_S),
    Param("~image_topic", names.CAMERA_IMAGE, "text", "the camera image (relative; a remap does the same)"),
    Param("~cloud_topic", names.POINT_CLOUD, "text", "the organised point cloud (relative)"),
    Param("~camera_info_topic", names.CAMERA_INFO, "text", "the camera's calibration (relative)"),
    Param("~weights", "", "text", "the detector's network weights; empty: the shipped ones"),
    Param("~use_classifier", True, "bool", "the detector's second stage re-reads each box's class"),
    Param("~classifier_weights", "", "text", "the box classifier's weights; empty: the shipped ones"),
    Param("~confidence_threshold", 0.65, "number", "a block is well detected above this detector "
          "confidence (the report's)", lo=0.0, hi=1.0),
    Param("~median_px", -1, "int", "median filter of the depth before slicing: -1 auto (by the measured "
          "noise), 0 none, 3 or 5 pixels", "px", lo=-1, hi=5),
    Param("~detector_threads", 1, "int", "torch's threads (on 2 cores the cloud is processed beside the "
          "detector, so a second thread only competes with it)", lo=1, hi=64),
    Param("~debug_dir", "", "text", "a folder for each request's debug image and slice plot; empty: none"),
    Param("~publish_debug", True, "bool", "publish the debug image on vision/debug_image"),
    Param("~publish_markers", True, "bool", "publish each answer's blocks, the slots and the look-again "
          "spots on vision/markers (RViz)"),
    Param("~lazy_camera", True, "bool", "subscribe to the camera only while a request waits for its frame "
          "(the simulation renders only while someone listens)"),
)

MOVEMENT_PARAMS: tuple[Param, ...] = (
    Param("~model", "course", "choice", "the arm's DH set", choices=("course", "cb3")),
    Param("~joint_state_timeout_s", 2.0, "seconds", "wall time a request waits for a joint state (the "
          "start of a plan)", "s", hi=60.0),
    Param("~joint_state_max_age_s", 0.5, "seconds", "a joint state older than this is not a start", "s",
          hi=60.0),
    Param("~listen_backlog", 1024, "int", "the listen backlog of the node's server socket, so that a burst "
          "of callers is served whole", lo=1, hi=MAX_LISTEN_BACKLOG),
    Param("~publish_tool_path", True, "bool", "publish the TCP's way through each path served on "
          "movement/tool_path (RViz)"),
)

#: node name -> its parameters, in the order docs/nodes.md lists them.
NODE_PARAMS: dict[str, tuple[Param, ...]] = {
    "sim_node": SIM_PARAMS,
    "vision_node": VISION_PARAMS,
    "movement_node": MOVEMENT_PARAMS,
    "client_node": CLIENT_PARAMS,
}

_BLOCK = re.compile(r"(<!-- parameters of (\w+): written from ur5_block_sorter.ros.node_params -->)(.*?)"
                    r"(<!-- end of parameters -->)", re.S)


def with_tables(doc: str) -> str:
    """`doc` with every parameters block replaced by the table of its node."""
    return _BLOCK.sub(lambda m: f"{m.group(1)}\n{markdown_table(NODE_PARAMS[m.group(2)])}\n{m.group(4)}", doc)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Write the nodes' parameter tables into a Markdown file.")
    ap.add_argument("--write", type=Path, required=True, help="the file (docs/nodes.md)")
    args = ap.parse_args(argv)
    text = args.write.read_text()
    args.write.write_text(with_tables(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
