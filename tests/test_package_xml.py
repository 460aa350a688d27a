"""package.xml declares what the package needs: it parses as a catkin package (format 3), and each
runtime requirement of requirements.txt is an exec_depend (by its rosdep key) or, where rosdep has
no key, named in package.xml's comment as a pip dependency."""
from __future__ import annotations

import re

from catkin_pkg.package import parse_package

from ur5_block_sorter.testing.ros_harness import REPO_ROOT

#: pip name -> rosdep key (rosdistro's python.yaml).
ROSDEP_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "scikit-learn": "python3-sklearn",
               "opencv-python-headless": "python3-opencv", "matplotlib": "python3-matplotlib",
               "pillow": "python3-pil", "psutil": "python3-psutil", "pyyaml": "python3-yaml"}
#: Needed to run the tests only.
TEST_ONLY = {"pytest", "pytest-timeout"}


def _requirements() -> list[str]:
    names = []
    for line in (REPO_ROOT / "requirements.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            names.append(re.split(r"[=<>!~\[ ]", line, 1)[0].lower())
    return names


def test_package_xml_parses_and_names_every_runtime_requirement():
    package = parse_package(str(REPO_ROOT / "package.xml"))
    assert package.package_format == 3 and package.name == "ur5_block_sorter"
    exec_keys = {d.name for d in package.exec_depends} | {d.name for d in package.build_export_depends}
    text = (REPO_ROOT / "package.xml").read_text()
    comments = " ".join(re.findall(r"<!--(.*?)-->", text, flags=re.S))
    missing = []
    for name in _requirements():
        if name in TEST_ONLY:
            continue
        key = ROSDEP_KEYS.get(name)
        if not ((key is not None and key in exec_keys) or (key is None and name in comments)):
            missing.append(name)
    assert not missing, f"requirements.txt names {missing}, which package.xml does not declare"
    assert {"rospy", "tf2_ros", "rosbag", "sensor_msgs"} <= exec_keys | {d.name for d in package.build_depends}
