"""A catkin install space built from this tree (cmake --install): the package, its C++ module,
the messages, the nodes and the models land there, and a node runs from it alone (the source
tree kept off its paths), finding its files through the package path."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ur5_block_sorter.testing.ros_harness import REPO_ROOT, RosMaster, rosservice_call
from ur5_block_sorter.system.processes import ManagedProcess, service_is_up


@pytest.fixture(scope="module")
def install_prefix(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("install_space")
    build, prefix = work / "build", work / "install"
    configure = ["cmake", "-S", str(REPO_ROOT), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                 f"-DCMAKE_INSTALL_PREFIX={prefix}", f"-DCATKIN_DEVEL_PREFIX={build / 'devel'}",
                 f"-DPYTHON_EXECUTABLE={sys.executable}", "-DCATKIN_ENABLE_TESTING=OFF"]
    for argv in (configure, ["cmake", "--build", str(build), "-j2"], ["cmake", "--install", str(build)]):
        done = subprocess.run(argv, capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, f"{' '.join(argv)}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return prefix


def installed_env(prefix: Path, master: RosMaster) -> dict[str, str]:
    """An environment that sees the install space and Debian's ROS, not the source tree."""
    env = {k: v for k, v in master.env.items() if k not in ("UR5BS_ROOT", "PYTHONPATH", "ROS_PACKAGE_PATH",
                                                             "CMAKE_PREFIX_PATH")}
    site = next((prefix / "lib").glob("python3*/dist-packages"), None) or prefix / "lib" / "python3" / "dist-packages"
    env["PYTHONPATH"] = str(site)
    env["ROS_PACKAGE_PATH"] = str(prefix / "share")
    return env


def test_the_install_space_holds_the_package_the_nodes_and_the_models(install_prefix):
    share = install_prefix / "share" / "ur5_block_sorter"
    assert (share / "package.xml").is_file() and (share / "launch" / "sorter.launch").is_file()
    assert (share / "models" / "detector" / "detector.pt").is_file()
    assert (share / "models" / "ur5" / "ur5_gripper.urdf").is_file()
    for node in ("sim_node", "vision_node", "movement_node", "client_node", "rosout_node",
                 "start_system", "save_camera_view", "export_block_meshes"):
        assert os.access(install_prefix / "lib" / "ur5_block_sorter" / node, os.X_OK), node
    site = next((install_prefix / "lib").glob("python3*/dist-packages"))
    for part in ("ur5_block_sorter/sim/world.py", "ur5_block_sorter/vision/pipeline.py",
                 "ur5_block_sorter/ros/messages.py", "ur5_block_sorter/srv/_GetBlocks.py"):
        assert (site / part).is_file(), part
    assert list((site / "ur5_block_sorter").glob("ur5_motion*.so"))


def test_a_node_runs_from_the_install_space_and_finds_its_files_there(install_prefix, tmp_path):
    master = RosMaster(ros_home=tmp_path / "ros_home").start()
    try:
        env = installed_env(install_prefix, master)
        where = subprocess.run([sys.executable, "-c", "from ur5_block_sorter import paths; "
                                "import ur5_block_sorter; print(ur5_block_sorter.__file__); print(paths.models_dir())"],
                               env=env, capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert where.returncode == 0, where.stderr
        module_file, models = where.stdout.split()
        assert str(install_prefix) in module_file and str(REPO_ROOT) not in module_file
        assert Path(models) == install_prefix / "share" / "ur5_block_sorter" / "models"
        node = ManagedProcess([sys.executable, str(install_prefix / "lib" / "ur5_block_sorter" / "sim_node"),
                               "_blocks:=2", "_seed:=3"], env, tmp_path / "sim_node.log", name="sim_node",
                              cwd=tmp_path).start()
        try:
            node.wait_until("/sim/reset", lambda: service_is_up(master.uri, "/sim/reset"), 120)
            out = rosservice_call("/sim/ground_truth", "", env)
            assert out.returncode == 0, out.stderr
            assert len(yaml.safe_load(out.stdout)["class_names"]) == 2   # the installed models' blocks
        finally:
            node.stop()
    finally:
        master.stop()


def test_the_user_commands_run_from_the_install_space(install_prefix, tmp_path):
    """start_system finds the installed nodes (not scripts/ of a clone) and, with no --run-dir,
    writes under $ROS_HOME; export_block_meshes writes the 11 classes' STL files."""
    master = RosMaster(ros_home=tmp_path / "ros_home").start()
    try:
        env = installed_env(install_prefix, master)
        env["ROS_HOME"] = str(tmp_path / "ros_home")
        bindir = install_prefix / "lib" / "ur5_block_sorter"
        where = subprocess.run([sys.executable, "-c", "from ur5_block_sorter import paths; "
                                "print(paths.scripts_dir()); print(paths.runs_dir())"],
                               env=env, capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert where.returncode == 0, where.stderr
        scripts, runs = where.stdout.split()
        assert Path(scripts) == bindir
        assert Path(runs) == tmp_path / "ros_home" / "ur5_block_sorter" / "runs"
        meshes = tmp_path / "meshes"
        done = subprocess.run([sys.executable, str(bindir / "export_block_meshes"), str(meshes)], env=env,
                              capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert done.returncode == 0, done.stderr[-2000:]
        assert len(list(meshes.glob("*/mesh/*.stl"))) == 11
        # A bad argument is refused by the installed launcher before anything starts.
        bad = subprocess.run([sys.executable, str(bindir / "start_system"), "--robot-timeout", "0"], env=env,
                             capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert bad.returncode != 0 and "--robot-timeout" in (bad.stdout + bad.stderr)
    finally:
        master.stop()


def test_an_install_to_another_prefix_than_configured_is_refused_before_any_file(install_prefix, tmp_path):
    """catkin puts its Python package under the configured prefix: `cmake --install --prefix`
    elsewhere would split the install, and says how to choose the prefix instead."""
    other = tmp_path / "other_prefix"
    done = subprocess.run(["cmake", "--install", str(install_prefix.parent / "build"), "--prefix", str(other)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode != 0
    message = " ".join((done.stdout + done.stderr).split())
    assert f"configured for the install prefix {install_prefix}" in message
    assert f"-DCMAKE_INSTALL_PREFIX={other}" in message
    assert not other.exists() or not any(other.iterdir())
