"""scripts/setup stops at a broken step and names what to install by hand."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

from ur5_block_sorter.testing.ros_harness import REPO_ROOT


def _fake_tool(folder: Path, name: str, body: str) -> None:
    path = folder / name
    path.write_text(f"#!/bin/sh\n{body}\n")
    path.chmod(0o755)


def test_broken_apt_stops_setup_with_the_packages_to_install(tmp_path):
    # dpkg-query says nothing is installed; apt-get fails as on a machine without a mirror.
    _fake_tool(tmp_path, "dpkg-query", "exit 1")
    _fake_tool(tmp_path, "apt-get", "echo 'E: unable to reach the package mirror' >&2; exit 100")
    env = dict(os.environ, PATH=f"{tmp_path}:{os.environ['PATH']}")
    out = subprocess.run(["bash", str(REPO_ROOT / "scripts" / "setup")], env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert "setup FAILED at step: apt packages" in out.stderr
    assert "apt-get install -y ros-core" in out.stderr and "libeigen3-dev" in out.stderr
    assert "unable to reach the package mirror" in out.stderr
