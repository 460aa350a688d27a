"""Where the shipped designs live: models/designs/ of the package's root (a clone's, or an
install space's share/ur5_block_sorter: CMakeLists.txt installs models/ whole)."""
from __future__ import annotations

from pathlib import Path

from ur5_block_sorter import paths


def designs_dir() -> Path:
    return paths.models_dir() / "designs"


def shipped_designs() -> list[Path]:
    """The shipped design files, by name."""
    return sorted(designs_dir().glob("*.yaml"))


def design_path(name_or_path: str | Path) -> Path:
    """A design file: `name_or_path` itself when it names a file, else the shipped design of that
    name ('castle' or 'castle.yaml')."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    shipped = designs_dir() / (p.name if p.suffix == ".yaml" else f"{p.name}.yaml")
    return shipped if shipped.is_file() else p
