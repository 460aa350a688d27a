"""A user's block meshes (STL files) as the simulation's block models.

`--block-meshes DIR` points the simulation at 11 STL files, one per class, in locosim's layout
(DIR/<class>/mesh/<class>.stl) or flat (DIR/<class>.stl). Each file is in the course's mesh
frame: metres, origin at the centre of the bottom face, the long side along the mesh's y, z up.
Every file is checked before anything starts (`check_mesh_dir`): a missing class, an unreadable
file, or a bounding box more than SIZE_TOL_M off the class's size (width x length x height of the
studs' tops, block_classes) raises MeshError naming the file, what was expected and what was
measured.

`prepare_model_set` then writes, into a cache folder (never into DIR), one URDF per class: the
visual is the mesh itself turned into the block frame (block x = mesh y, origin at the body
centre), the collision its convex decomposition by PyBullet's VHACD, each part inset by Bullet's
margin (sim.convex), cached by the files' content, so a second run starts at once.
"""
from __future__ import annotations

import hashlib
import os
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

from ur5_block_sorter.block_classes import BLOCK_CLASSES, BlockClass
from ur5_block_sorter.block_shapes import mesh_to_block_frame
from ur5_block_sorter.sim.block_models import DENSITY_KG_M3, block_urdf_text, collision_xml
from ur5_block_sorter.sim.convex import COLLISION_MARGIN_M, hulls_obj_text, inset_hull, read_obj_parts

SIZE_TOL_M: float = 0.003
#: VHACD voxel resolution and concavity: fine enough for each stud to come out as a part of its
#: own (the default 0.0025 / 100k wraps body and studs in one hull); ~1.5 s a class here.
VHACD_RESOLUTION: int = 1_000_000
VHACD_CONCAVITY: float = 0.0001
MAX_FILE_BYTES: int = 200 * 1024 * 1024


class MeshError(ValueError):
    """A block mesh folder or file the simulation cannot use: the message says which and why."""


def expected_size_m(cls: BlockClass) -> np.ndarray:
    """(x, y, z) extent of a class's mesh in the course's mesh frame (metres): width, length and
    the height of the studs' tops."""
    return np.array([cls.width_m, cls.length_m, cls.top_of_studs_m])


def find_mesh_files(mesh_dir: str | os.PathLike) -> dict[str, Path]:
    """Each class's STL file in `mesh_dir` (locosim's layout first, then flat); MeshError when
    the folder or any class is missing."""
    root = Path(mesh_dir)
    if not root.is_dir():
        raise MeshError(f"block mesh folder {str(root)!r} does not exist or is not a folder")
    found, missing = {}, []
    for cls in BLOCK_CLASSES:
        candidates = [root / cls.name / "mesh" / f"{cls.name}.stl", root / f"{cls.name}.stl"]
        path = next((p for p in candidates if p.is_file()), None)
        if path is None:
            missing.append(cls.name)
        else:
            found[cls.name] = path
    if missing:
        raise MeshError(f"block mesh folder {str(root)!r} lacks {len(missing)} class(es): "
                        f"{', '.join(missing)} (looked for <class>/mesh/<class>.stl and <class>.stl)")
    return found


def read_stl(path: str | os.PathLike) -> np.ndarray:
    """(m, 3, 3) float64 triangles of a binary or ASCII STL file; MeshError if it cannot be read."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise MeshError(f"{path}: {size} bytes, more than the {MAX_FILE_BYTES} a block mesh may have")
        data = path.read_bytes()
    except OSError as exc:
        raise MeshError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if len(data) >= 84:
        n = struct.unpack_from("<I", data, 80)[0]
        if n > 0 and len(data) == 84 + 50 * n:
            rec = np.frombuffer(data, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")],
                                count=n, offset=84)
            tris = rec["v"].astype(np.float64)
            return _checked_triangles(path, tris)
    text = data[:MAX_FILE_BYTES].decode("ascii", errors="replace")
    if text.lstrip().startswith("solid"):
        verts = [line.split()[1:4] for line in text.splitlines() if line.strip().startswith("vertex")]
        try:
            arr = np.array(verts, dtype=np.float64)
        except ValueError:
            raise MeshError(f"{path}: an ASCII STL with malformed vertex lines") from None
        if len(arr) >= 3 and len(arr) % 3 == 0:
            return _checked_triangles(path, arr.reshape(-1, 3, 3))
    raise MeshError(f"{path}: not a readable STL file (neither binary with a consistent triangle "
                    f"count nor ASCII with vertex lines; {len(data)} bytes)")


def _checked_triangles(path: Path, tris: np.ndarray) -> np.ndarray:
    if len(tris) < 4:
        raise MeshError(f"{path}: {len(tris)} triangle(s), a closed block needs at least 4")
    if not np.isfinite(tris).all():
        raise MeshError(f"{path}: non-finite vertex coordinates")
    return tris


def check_mesh(cls: BlockClass, tris: np.ndarray, path: Path) -> None:
    """MeshError unless the triangles' bounding box is the class's size (SIZE_TOL_M) in the mesh
    frame: x = width, y = length, z = top of the studs, bottom at z = 0, centred on x = y = 0."""
    pts = tris.reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size, want = hi - lo, expected_size_m(cls)
    centre = (lo + hi) / 2
    fmt = lambda v: " x ".join(f"{1e3 * x:.1f}" for x in v)  # noqa: E731
    problems = []
    if np.all(size > 100 * want):
        problems.append("the file looks like millimetres; the course's meshes are in metres")
    elif abs(size[0] - want[1]) <= SIZE_TOL_M and abs(size[1] - want[0]) <= SIZE_TOL_M \
            and abs(want[0] - want[1]) > SIZE_TOL_M:
        problems.append("the long side lies along x; it must lie along the mesh's y")
    if np.any(np.abs(size - want) > SIZE_TOL_M):
        if not problems:
            problems.append("the size differs by more than the allowed 3 mm")
    elif abs(lo[2]) > SIZE_TOL_M or np.any(np.abs(centre[:2]) > SIZE_TOL_M):
        problems.append(f"the origin must be the centre of the bottom face; the box's bottom centre "
                        f"is at ({1e3 * centre[0]:.1f}, {1e3 * centre[1]:.1f}, {1e3 * lo[2]:.1f}) mm")
    if problems:
        raise MeshError(f"{path}: bounding box {fmt(size)} mm (x, y, z), expected {fmt(want)} mm "
                        f"+- {1e3 * SIZE_TOL_M:.0f} mm for {cls.name} (width, length, top of studs): "
                        + "; ".join(problems))


def check_mesh_dir(mesh_dir: str | os.PathLike) -> dict[str, tuple[Path, np.ndarray]]:
    """Every class's file found, read and checked: {class: (path, triangles (m, 3, 3))}."""
    out = {}
    files = find_mesh_files(mesh_dir)
    for cls in BLOCK_CLASSES:
        tris = read_stl(files[cls.name])
        check_mesh(cls, tris, files[cls.name])
        out[cls.name] = (files[cls.name], tris)
    return out


def to_block_frame(cls: BlockClass, tris: np.ndarray) -> np.ndarray:
    """Triangles from the course's mesh frame to the block frame (block_shapes.mesh_to_block_frame)."""
    return mesh_to_block_frame(cls, tris)


def _obj_text(tris: np.ndarray) -> str:
    verts, inverse = np.unique(np.round(tris.reshape(-1, 3), 7), axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3) + 1
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    lines = [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in verts]
    lines += [f"f {a} {b} {c}" for a, b, c in faces[keep]]
    return "\n".join(lines) + "\n"


def _volume_m3(tris: np.ndarray) -> float:
    """Enclosed volume of a closed mesh (divergence theorem); the hull's if it is not closed."""
    v = float(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6.0)
    if v <= 0:
        v = float(ConvexHull(tris.reshape(-1, 3)).volume)
    return v


def _urdf(cls: BlockClass, visual: str, collision: str, mass_kg: float, source: Path) -> str:
    comment = (f"{cls.name} from {source} (turned into the block frame: centre of the body, x = long side);\n"
               "     collision: VHACD convex parts. Written by ur5_block_sorter.sim.block_meshes")
    return block_urdf_text(cls.name, comment, mass_kg, (cls.length_m, cls.width_m, cls.top_of_studs_m), visual,
                           [collision_xml(collision)])


@dataclass(frozen=True)
class PreparedMeshes:
    """A folder of <class>.urdf made from a user's meshes, and where each came from."""

    models_dir: Path
    sources: dict[str, Path]


def default_cache_dir() -> Path:
    """block_mesh_cache in the runs folder (paths.runs_dir: runs/ of a clone, under $ROS_HOME when
    installed); $UR5BS_MESH_CACHE when set."""
    env = os.environ.get("UR5BS_MESH_CACHE")
    if env:
        return Path(env)
    from ur5_block_sorter import paths
    return paths.runs_dir() / "block_mesh_cache"


def prepare_model_set(mesh_dir: str | os.PathLike, cache_dir: str | os.PathLike | None = None) -> PreparedMeshes:
    """Check every file of `mesh_dir`, then write (or find, by content) each class's URDF, visual
    OBJ and VHACD collision OBJ under cache_dir/<sha of the 11 files>/. MeshError on a bad file."""
    checked = check_mesh_dir(mesh_dir)
    digest = hashlib.sha256()
    for name in sorted(checked):
        digest.update(name.encode())
        digest.update(np.ascontiguousarray(checked[name][1], np.float64).tobytes())
    digest.update(f"vhacd {VHACD_RESOLUTION} {VHACD_CONCAVITY}".encode())
    out = Path(cache_dir or default_cache_dir()) / digest.hexdigest()[:16]
    out.mkdir(parents=True, exist_ok=True)
    for cls in BLOCK_CLASSES:
        path, tris = checked[cls.name]
        urdf = out / f"{cls.name}.urdf"
        if urdf.is_file():
            continue
        block_tris = to_block_frame(cls, tris)
        visual = out / f"{cls.name}.obj"
        visual.write_text(_obj_text(block_tris))
        collision = out / f"{cls.name}_vhacd.obj"
        _vhacd(visual, collision, out / f"{cls.name}_vhacd.log", float(block_tris[..., 2].min()))
        mass = DENSITY_KG_M3 * _volume_m3(block_tris)
        tmp = urdf.with_suffix(".urdf.tmp")
        tmp.write_text(_urdf(cls, visual.name, collision.name, mass, path))
        tmp.replace(urdf)        # the URDF last: a cache entry with a URDF is complete
    return PreparedMeshes(out, {name: p for name, (p, _) in checked.items()})


def _vhacd(obj_in: Path, obj_out: Path, log: Path, bottom_z_m: float) -> None:
    """VHACD's convex parts of obj_in into obj_out, inset so that parts + Bullet's margin stand
    on the mesh's bottom (bottom_z_m, block frame): VHACD's voxels already lie a little inside."""
    import pybullet as pb

    client = pb.connect(pb.DIRECT)
    saved_stdout = os.dup(1)      # VHACD prints its progress on the C stdout: keep it off ours
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 1)
            pb.vhacd(str(obj_in), str(obj_out), str(log), resolution=VHACD_RESOLUTION,
                     concavity=VHACD_CONCAVITY, maxNumVerticesPerCH=64, physicsClientId=client)
    finally:
        os.dup2(saved_stdout, 1)
        os.close(saved_stdout)
        pb.disconnect(client)
    parts = read_obj_parts(obj_out.read_text()) if obj_out.is_file() else []
    if not parts:
        raise MeshError(f"{obj_in}: PyBullet's VHACD made no convex decomposition (see {log})")
    inside_m = min(float(p[:, 2].min()) for p in parts) - bottom_z_m
    inset_m = min(COLLISION_MARGIN_M, max(0.0, COLLISION_MARGIN_M - inside_m))
    obj_out.write_text(hulls_obj_text([inset_hull(p, inset_m) for p in parts], "vhacd"))


def mesh_sizes_mm(mesh_dir: str | os.PathLike) -> dict[str, tuple[float, float, float]]:
    """Measured (x, y, z) bounding-box sizes in mm of every class's file (for the user's report)."""
    out = {}
    for name, (_, tris) in check_mesh_dir(mesh_dir).items():
        pts = tris.reshape(-1, 3)
        out[name] = tuple(float(v) for v in np.round(1e3 * (pts.max(0) - pts.min(0)), 1))
    return out


def main(argv: list[str] | None = None) -> int:
    """`python -m ur5_block_sorter.sim.block_meshes DIR`: check a mesh folder, print each class's
    measured size beside the expected one; exit 1 with the reason if the folder is not usable."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="check a folder of block meshes (STL)")
    ap.add_argument("mesh_dir")
    a = ap.parse_args(argv)
    try:
        sizes = mesh_sizes_mm(a.mesh_dir)
    except MeshError as exc:
        print(f"block_meshes: {exc}", file=sys.stderr)
        return 1
    for cls in BLOCK_CLASSES:
        want = " x ".join(f"{1e3 * v:.1f}" for v in expected_size_m(cls))
        got = " x ".join(f"{v:.1f}" for v in sizes[cls.name])
        print(f"{cls.name:22s} measured {got} mm, expected {want} mm (x, y, z)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
