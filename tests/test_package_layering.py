"""The package's rooms: ur5_block_sorter.testing holds what only tests and benchmarks use (nothing
else imports it; the benchmarks reach it through the package), and ROS lives in ros/."""
from __future__ import annotations

import ast
from pathlib import Path

from ur5_block_sorter import paths

ROOT = paths.repo_root()


def _imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
    return out


def _python_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file() and (p.suffix == ".py" or (
        not p.suffix and p.read_text(errors="ignore").startswith("#!/usr/bin/env python")))]


def test_nothing_outside_testing_imports_it():
    package = ROOT / "src" / "ur5_block_sorter"
    offenders = [str(p.relative_to(ROOT)) for p in _python_files(package) + _python_files(ROOT / "scripts")
                 if "testing" not in p.relative_to(package if package in p.parents else ROOT).parts
                 and any(m.startswith("ur5_block_sorter.testing") for m in _imported_modules(p))]
    assert offenders == []


def test_the_benchmarks_do_not_reach_into_tests():
    for p in _python_files(ROOT / "bench"):
        assert '"tests"' not in p.read_text(), f"{p.name} puts tests/ on its path"


ROS_MODULES = ("rospy", "rosgraph", "genpy", "sensor_msgs", "std_msgs", "geometry_msgs", "trajectory_msgs",
               "tf2_msgs", "rosgraph_msgs", "visualization_msgs", "nav_msgs", "ur5_block_sorter.srv", "ur5_block_sorter.msg")


def test_ros_is_imported_only_under_ros_and_testing():
    """The algorithms know nothing of ROS: rospy and message types are imported in ros/ (the
    nodes' servers and the message encodings) and testing/ (the harness) alone; system/, which
    starts roscore and the nodes, asks the master through rosgraph and nothing more."""
    package = ROOT / "src" / "ur5_block_sorter"
    offenders = []
    for p in _python_files(package):
        top = p.relative_to(package).parts[0]
        if top in ("ros", "testing"):
            continue
        allowed = ("rosgraph",) if top == "system" else ()
        bad = sorted(m for m in _imported_modules(p)
                     if (m.split(".")[0] in ROS_MODULES or m.startswith(ROS_MODULES)) and m.split(".")[0] not in allowed)
        if bad:
            offenders.append(f"{p.relative_to(package)}: {bad[0]}")
    assert offenders == []
