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
centre: the centre of the mesh's bounding box), the collision a few convex parts true to the
mesh, measured and not assumed:

1. the structure the course's blocks have (sim.block_structure: walls, cross walls, plate and
   studs, or a solid body with studs), its dimensions measured on the mesh with rays (walls,
   plate, top profile, each stud's outside and bore);
2. PyBullet's VHACD decomposition when the structure does not fit.
Each candidate is checked with rays cast at it and at the mesh from every side, from above,
from below and inside the cells (sim.collision_check); the best is kept when it agrees within
REFUSE_M, and the class is refused otherwise (MeshError naming the class, the place and the
deviation). Mass and inertia are the class's real ABS shell (sim.shell_mesh), whatever the
mesh. Everything is cached by the files' content, so a second run starts at once; each entry
holds report.json with the parts and the deviations per class.
"""
from __future__ import annotations

import hashlib
import json
import os
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ur5_block_sorter.block_classes import BLOCK_CLASSES, BlockClass
from ur5_block_sorter.block_shapes import mesh_to_block_frame
from ur5_block_sorter.sim import block_structure, collision_check, mesh_fit, shell_mesh
from ur5_block_sorter.sim.block_models import block_urdf_text, obj_text
from ur5_block_sorter.sim.convex import COLLISION_MARGIN_M, hulls_obj_text, inset_hull, read_obj_parts

SIZE_TOL_M: float = 0.003
#: VHACD voxel resolution and concavity: fine enough for each stud to come out as a part of its
#: own (the default 0.0025 / 100k wraps body and studs in one hull); ~1.5 s a class here.
VHACD_RESOLUTION: int = 1_000_000
VHACD_CONCAVITY: float = 0.0001
MAX_FILE_BYTES: int = 200 * 1024 * 1024
#: A collision that cannot be made this close to the mesh (every ray, metres) is refused.
REFUSE_M: float = 0.0005
#: Bumped whenever the way a collision is made changes: the cache key holds it.
METHOD_VERSION: str = "structure-3"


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
    """Triangles from the course's mesh frame to the block frame (block_shapes.mesh_to_block_frame),
    centred in x and y on their bounding box (a file's origin is the bottom face's centre, which
    check_mesh holds within SIZE_TOL_M of it)."""
    block = mesh_to_block_frame(cls, tris)
    pts = block.reshape(-1, 3)
    centre = (pts.min(0) + pts.max(0)) / 2
    return block - np.array([centre[0], centre[1], 0.0])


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


@dataclass
class Collision:
    """One candidate collision of a class: how it was made, its parts and how true it is."""

    method: str                       # "structure (hollow)", "structure (solid)" or "vhacd"
    boxes_xml: list[str]              # URDF <collision> elements (boxes; the hull file's element)
    hulls_obj: str | None             # the OBJ text of the hulls (inset by the margin)
    n_parts: int
    deviations: list[collision_check.Deviation]

    @property
    def worst(self) -> collision_check.Deviation:
        return max(self.deviations, key=lambda d: d.worst_m)


def _structure_collision(cls: BlockClass, tris: np.ndarray, hull_file: str) -> Collision | None:
    spec = mesh_fit.fit_structure(cls, tris)
    if spec is None:
        return None
    parts = block_structure.collision_parts(spec)
    devs = collision_check.measure(tris, block_structure.polytopes(parts), block_structure.ray_box(spec))
    hulls = block_structure.hulls_text(parts, cls.name)
    return Collision(f"structure ({'hollow' if spec.hollow else 'solid'})",
                     block_structure.collision_xml(parts, hull_file if hulls else None), hulls, len(parts), devs)


def _vhacd_collision(cls: BlockClass, tris: np.ndarray, workdir: Path, hull_file: str) -> Collision:
    """VHACD's convex parts, inset by Bullet's margin where they are thick enough."""
    visual = workdir / f"{cls.name}_for_vhacd.obj"
    visual.write_text(obj_text(cls.name, tris))
    raw = workdir / f"{cls.name}_vhacd_raw.obj"
    _run_vhacd(visual, raw, workdir / f"{cls.name}_vhacd.log")
    parts = read_obj_parts(raw.read_text()) if raw.is_file() else []
    if not parts:
        raise MeshError(f"{cls.name}: PyBullet's VHACD made no convex decomposition (see {workdir})")
    inset = [inset_hull(p) for p in parts]
    polys = [collision_check.hull_polytope(p, COLLISION_MARGIN_M) for p in inset]
    pts = tris.reshape(-1, 3)
    lo, hi = pts.min(0), pts.max(0)
    box = collision_check.BlockBox(float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(lo[2]), float(hi[2]), [], [])
    devs = collision_check.measure(tris, polys, box)
    xml = [f'    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
           f'      <geometry><mesh filename="{hull_file}"/></geometry>\n    </collision>']
    return Collision("vhacd", xml, hulls_obj_text(inset, "vhacd"), len(inset), devs)


def make_collision(cls: BlockClass, tris: np.ndarray, workdir: Path, hull_file: str, source: Path) -> Collision:
    """The best collision of a class's mesh (block frame): the measured structure, else VHACD;
    MeshError when neither agrees with the mesh within REFUSE_M."""
    tried = []
    structure = _structure_collision(cls, tris, hull_file)
    if structure is not None:
        if structure.worst.worst_m <= REFUSE_M:
            return structure
        tried.append(structure)
    vhacd = _vhacd_collision(cls, tris, workdir, hull_file)
    if vhacd.worst.worst_m <= REFUSE_M:
        return vhacd
    tried.append(vhacd)
    told = "; ".join(f"{c.method}: {c.worst.describe()}" for c in tried)
    if structure is None:
        told = "the mesh is not of the course's structure (walls, plate, studs); " + told
    raise MeshError(f"{source}: {cls.name}: no collision within {1e3 * REFUSE_M:.1f} mm of the mesh: {told}")


def prepare_model_set(mesh_dir: str | os.PathLike, cache_dir: str | os.PathLike | None = None) -> PreparedMeshes:
    """Check every file of `mesh_dir`, then write (or find, by content) each class's URDF, visual
    OBJ and collision under cache_dir/<sha of the 11 files>/, with report.json (per class: the
    method, the parts, the worst deviation of each ray set). MeshError on a bad file or a mesh
    whose collision cannot be made true to it."""
    checked = check_mesh_dir(mesh_dir)
    digest = hashlib.sha256()
    for name in sorted(checked):
        digest.update(name.encode())
        digest.update(np.ascontiguousarray(checked[name][1], np.float64).tobytes())
    digest.update(f"{METHOD_VERSION} vhacd {VHACD_RESOLUTION} {VHACD_CONCAVITY} refuse {REFUSE_M}".encode())
    out = Path(cache_dir or default_cache_dir()) / digest.hexdigest()[:16]
    out.mkdir(parents=True, exist_ok=True)
    report_path = out / "report.json"
    report = json.loads(report_path.read_text()) if report_path.is_file() else {}
    for cls in BLOCK_CLASSES:
        path, tris = checked[cls.name]
        urdf = out / f"{cls.name}.urdf"
        if urdf.is_file() and cls.name in report:
            continue
        block_tris = to_block_frame(cls, tris)
        visual = out / f"{cls.name}.obj"
        visual.write_text(obj_text(cls.name, block_tris))
        hull_file = f"{cls.name}_hulls.obj"
        col = make_collision(cls, block_tris, out, hull_file, path)
        if col.hulls_obj is not None:
            (out / hull_file).write_text(col.hulls_obj)
        comment = (f"{cls.name} from {path} (turned into the block frame: centre of the body, x = long side);\n"
                   f"     collision: {col.method}, {col.n_parts} convex parts, within {1e3 * col.worst.worst_m:.2f} mm "
                   "of the mesh. Written by ur5_block_sorter.sim.block_meshes")
        tmp = urdf.with_suffix(".urdf.tmp")
        tmp.write_text(block_urdf_text(cls.name, comment, shell_mesh.class_mass_properties(cls), visual.name,
                                       col.boxes_xml))
        tmp.replace(urdf)        # the URDF last: a cache entry with a URDF is complete
        report[cls.name] = {"source": str(path), "method": col.method, "parts": col.n_parts,
                            "worst_mm": round(1e3 * col.worst.worst_m, 3), "worst_at": col.worst.describe(),
                            "per_ray_set_mm": {d.ray_set: round(1e3 * d.worst_m, 3) for d in col.deviations}}
        report_path.write_text(json.dumps(report, indent=1))
    return PreparedMeshes(out, {name: p for name, (p, _) in checked.items()})


def collision_report(mesh_dir: str | os.PathLike, cache_dir: str | os.PathLike | None = None) -> dict:
    """Per class: how its collision was made, its parts and its worst deviation (report.json)."""
    prepared = prepare_model_set(mesh_dir, cache_dir)
    return json.loads((prepared.models_dir / "report.json").read_text())


def _run_vhacd(obj_in: Path, obj_out: Path, log: Path) -> None:
    """PyBullet's VHACD of obj_in into obj_out (its progress kept off our stdout)."""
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


def mesh_sizes_mm(mesh_dir: str | os.PathLike) -> dict[str, tuple[float, float, float]]:
    """Measured (x, y, z) bounding-box sizes in mm of every class's file (for the user's report)."""
    out = {}
    for name, (_, tris) in check_mesh_dir(mesh_dir).items():
        pts = tris.reshape(-1, 3)
        out[name] = tuple(float(v) for v in np.round(1e3 * (pts.max(0) - pts.min(0)), 1))
    return out


def main(argv: list[str] | None = None) -> int:
    """`python -m ur5_block_sorter.sim.block_meshes DIR`: check a mesh folder and make its
    collision; print per class the measured size, how the collision was made, its parts and its
    worst deviation from the mesh; exit 1 with the reason if the folder is not usable."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(description="check a folder of block meshes (STL) and make their collision")
    ap.add_argument("mesh_dir")
    ap.add_argument("--cache", default=None, help="cache folder (default: the runs folder's block_mesh_cache)")
    a = ap.parse_args(argv)
    try:
        sizes = mesh_sizes_mm(a.mesh_dir)
        report = collision_report(a.mesh_dir, a.cache)
    except MeshError as exc:
        print(f"block_meshes: {exc}", file=sys.stderr)
        return 1
    for cls in BLOCK_CLASSES:
        got = " x ".join(f"{v:.1f}" for v in sizes[cls.name])
        r = report[cls.name]
        print(f"{cls.name:22s} {got} mm; collision {r['method']}, {r['parts']} parts, worst {r['worst_mm']:.2f} mm "
              f"({r['worst_at']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
