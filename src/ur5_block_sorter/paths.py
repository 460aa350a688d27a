"""Where the project's files live: the repository root (one definition), models/ and the
simulation's model files in it, scripts/."""
from __future__ import annotations

import os
from pathlib import Path


def repo_root() -> Path:
    """The repository root: $UR5BS_ROOT when set, else three levels above this file (src/ur5_block_sorter/paths.py)."""
    env = os.environ.get("UR5BS_ROOT")
    if env and (Path(env) / "models").is_dir():
        return Path(env)
    return Path(__file__).resolve().parents[2]


def models_dir() -> Path:
    return repo_root() / "models"


def scripts_dir() -> Path:
    return repo_root() / "scripts"


def block_urdf_path(class_name: str, models: Path | None = None) -> Path:
    """URDF of one block class: <models>/<class>.urdf, models/blocks by default."""
    return (models_dir() / "blocks" if models is None else Path(models)) / f"{class_name}.urdf"


def ur5_urdf_path() -> Path:
    return models_dir() / "ur5" / "ur5_gripper.urdf"


def table_urdf_path() -> Path:
    return models_dir() / "table" / "table.urdf"
