"""Where the project's files live (one definition): the package's root, holding models/ (the
simulation's models, the detector's weights), launch/, rviz/ and scripts/ (the nodes).

Two layouts: the source tree (a clone: src/ur5_block_sorter/paths.py, models/ and scripts/ at
its root), and a catkin install space (PREFIX/lib/python3/dist-packages/ur5_block_sorter/paths.py,
models/ and launch/ in PREFIX/share/ur5_block_sorter, the nodes in PREFIX/lib/ur5_block_sorter).
$UR5BS_ROOT, when it names a folder with models/, is the root whatever the layout."""
from __future__ import annotations

import os
from pathlib import Path

PACKAGE = "ur5_block_sorter"
_HERE = Path(__file__).resolve()


def _install_prefix() -> Path | None:
    """PREFIX when this file lies in PREFIX/lib/python3*/(dist|site)-packages/ur5_block_sorter."""
    parts = _HERE.parents
    if len(parts) > 4 and parts[1].name in ("dist-packages", "site-packages") and parts[3].name == "lib":
        prefix = parts[4]
        if (prefix / "share" / PACKAGE / "models").is_dir():
            return prefix
    return None


def repo_root() -> Path:
    """The package's root: $UR5BS_ROOT when set, the clone this file is in, or an install space's
    share/ur5_block_sorter."""
    env = os.environ.get("UR5BS_ROOT")
    if env and (Path(env) / "models").is_dir():
        return Path(env)
    prefix = _install_prefix()
    return prefix / "share" / PACKAGE if prefix is not None else _HERE.parents[2]


def _installed_root_prefix() -> Path | None:
    """PREFIX when the root in use is an install space's share/ur5_block_sorter (not a clone,
    nor a $UR5BS_ROOT elsewhere)."""
    prefix = _install_prefix()
    return prefix if prefix is not None and repo_root() == prefix / "share" / PACKAGE else None


def models_dir() -> Path:
    return repo_root() / "models"


def scripts_dir() -> Path:
    """The node executables: scripts/ of a clone, PREFIX/lib/ur5_block_sorter when installed."""
    prefix = _installed_root_prefix()
    return prefix / "lib" / PACKAGE if prefix is not None else repo_root() / "scripts"


def runs_dir() -> Path:
    """Where a run's logs and report go by default: runs/ of a clone; in an install space (not
    writable as a rule) $ROS_HOME/ur5_block_sorter/runs, ~/.ros/... without ROS_HOME."""
    if _installed_root_prefix() is not None:
        ros_home = Path(os.environ.get("ROS_HOME") or Path.home() / ".ros")
        return ros_home / PACKAGE / "runs"
    return repo_root() / "runs"


def block_urdf_path(class_name: str, models: Path | None = None) -> Path:
    """URDF of one block class: <models>/<class>.urdf, models/blocks by default."""
    return (models_dir() / "blocks" if models is None else Path(models)) / f"{class_name}.urdf"


def ur5_urdf_path() -> Path:
    return models_dir() / "ur5" / "ur5_gripper.urdf"


def table_urdf_path() -> Path:
    return models_dir() / "table" / "table.urdf"


def rviz_config_path() -> Path:
    """The shipped RViz set-up (rviz/sorter.rviz; share/ur5_block_sorter/rviz when installed)."""
    return repo_root() / "rviz" / "sorter.rviz"
