"""Generator of the 11 block models (OBJ meshes + URDF) into models/blocks/.

The shapes are block_shapes' (the course's blocks: bodies with studs 26.6 mm across and
19.5 mm tall, chamfered at the top). Every model is a union of convex pieces: the body (a
convex polyhedron: four sides, the bottom, one plane per segment of the top profile, and the
edge chamfers of the ShapeParams) and one chamfered cylinder per stud. Each piece is built as
the convex hull of its corners, so the visual mesh, the collision shapes (the body's hull and
one cylinder per stud: a block rests on its studs the way the mesh says) and the exported STL
files all come from one description.

Block frame (block_classes): origin at the centre of the nominal body (SPEC's size of the class:
a randomised model set keeps the bottom where the nominal one has it), x along the long side,
z up.

Run `python -m ur5_block_sorter.sim.block_models` to regenerate models/blocks (deterministic).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection

from ur5_block_sorter.block_classes import BLOCK_CLASSES, BlockClass
from ur5_block_sorter.block_shapes import (NOMINAL, ShapeParams, block_to_mesh_frame, body_halfspaces,
                                           stud_centres_m)
from ur5_block_sorter import paths
from ur5_block_sorter.sim.convex import hulls_obj_text, inset_hull, outward_triangles

DENSITY_KG_M3: float = 450.0     # hollow ABS brick: plausible masses of 15-80 g
STUD_SEGMENTS: int = 32
#: A stud starts this far inside the body, so that its hull and the body's overlap (no seam).
STUD_SINK_M: float = 0.0005


@dataclass
class ConvexPiece:
    """One convex piece of a block: vertices (k, 3), outward triangles (m, 3) and, per triangle
    corner, a shading normal (m, 3, 3) (a stud's side is shaded round)."""

    vertices: np.ndarray
    triangles: np.ndarray
    corner_normals: np.ndarray


def _hull_piece(points: np.ndarray, round_axis_xy: tuple[float, float] | None = None) -> ConvexPiece:
    """The convex hull of `points` with outward triangles. round_axis_xy: the (x, y) of a
    vertical axis whose side faces are shaded as a cylinder's (normals radial from it)."""
    hull = ConvexHull(points)
    tris = outward_triangles(hull)
    verts = hull.points
    normals = np.repeat(hull.equations[:, None, :3], 3, axis=1).copy()
    if round_axis_xy is not None:
        side = np.abs(hull.equations[:, 2]) < 0.2
        radial = verts[tris[side]][..., :2] - np.asarray(round_axis_xy)
        radial /= np.linalg.norm(radial, axis=-1, keepdims=True)
        normals[side] = np.concatenate([radial, np.zeros(radial.shape[:-1] + (1,))], axis=-1)
    return ConvexPiece(verts, tris, normals)


def _body_piece(cls: BlockClass, params: ShapeParams, dz: float) -> ConvexPiece:
    normals, offsets = body_halfspaces(cls, params)
    hs = HalfspaceIntersection(np.column_stack([normals, -offsets]), np.zeros(3))
    return _hull_piece(hs.intersections + np.array([0.0, 0.0, dz]))


def _stud_piece(x: float, y: float, z_top_body: float, params: ShapeParams) -> ConvexPiece:
    r, c = params.stud_radius_m, params.stud_chamfer_m
    z0, z1 = z_top_body - STUD_SINK_M, z_top_body + params.stud_height_m
    ang = np.linspace(0.0, 2 * math.pi, STUD_SEGMENTS, endpoint=False)
    ring = np.column_stack([np.cos(ang), np.sin(ang)])
    rings = [(r, z0), (r, z1 - c), (r - c, z1)] if c > 0 else [(r, z0), (r, z1)]
    pts = np.vstack([np.column_stack([x + rad * ring[:, 0], y + rad * ring[:, 1], np.full(len(ring), z)])
                     for rad, z in rings])
    return _hull_piece(pts, round_axis_xy=(x, y))


@dataclass
class BlockModel:
    """One class's model: its convex pieces (body first, then the studs) in the block frame."""

    cls: BlockClass
    params: ShapeParams
    pieces: list[ConvexPiece]

    @property
    def body(self) -> ConvexPiece:
        return self.pieces[0]

    @property
    def studs_xy(self) -> list[tuple[float, float]]:
        return stud_centres_m(self.cls, self.params)


def body_top_z_m(cls: BlockClass, params: ShapeParams) -> float:
    """Block-frame z of the body's flat top in a model set whose bottom stays at -H_nominal/2."""
    return -cls.height_m / 2 + params.size_m(cls)[2]


def build_model(cls: BlockClass, params: ShapeParams = NOMINAL) -> BlockModel:
    """The model of `cls` with the dimensions `params` (block frame: the bottom at -H_nominal/2)."""
    _, _, height = params.size_m(cls)
    dz = (height - cls.height_m) / 2          # keep the bottom where the nominal body has it
    pieces = [_body_piece(cls, params, dz)]
    pieces += [_stud_piece(x, y, body_top_z_m(cls, params), params) for x, y in stud_centres_m(cls, params)]
    return BlockModel(cls, params, pieces)


def block_mass_kg(model: BlockModel) -> float:
    """Mass from the body's volume and DENSITY_KG_M3 (the studs are hollow in real bricks)."""
    return DENSITY_KG_M3 * float(ConvexHull(model.body.vertices).volume)


def _obj_text(name: str, pieces: list[ConvexPiece]) -> str:
    lines = [f"# {name}: generated by ur5_block_sorter.sim.block_models (metres, block frame)", f"o {name}"]
    faces, base_v, base_n = [], 1, 1
    for piece in pieces:
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in piece.vertices]
        lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in piece.corner_normals.reshape(-1, 3)]
        for k, tri in enumerate(piece.triangles):
            faces.append("f " + " ".join(f"{base_v + v}//{base_n + 3 * k + j}" for j, v in enumerate(tri)))
        base_v += len(piece.vertices)
        base_n += 3 * len(piece.triangles)
    return "\n".join(lines + faces) + "\n"


def collision_xml(mesh_file: str | None = None, xyz=(0.0, 0.0, 0.0), cylinder: tuple[float, float] | None = None) -> str:
    """One URDF <collision> element: a mesh file, or a cylinder (radius, length) at xyz."""
    geometry = (f'<mesh filename="{mesh_file}"/>' if cylinder is None
                else f'<cylinder radius="{cylinder[0]:.6f}" length="{cylinder[1]:.6f}"/>')
    return (f'    <collision>\n      <origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}" rpy="0 0 0"/>\n'
            f'      <geometry>{geometry}</geometry>\n    </collision>')


def block_urdf_text(name: str, comment: str, mass_kg: float, size_m: tuple[float, float, float],
                    visual_file: str, collisions: list[str]) -> str:
    """A block's URDF: one link, the blocks' contact friction, a box's inertia of size_m
    (length, width, height) at the link origin, the visual mesh and the collision elements."""
    length, width, height = size_m
    ixx, iyy = mass_kg * (width ** 2 + height ** 2) / 12, mass_kg * (length ** 2 + height ** 2) / 12
    izz = mass_kg * (length ** 2 + width ** 2) / 12
    collisions_xml = "\n".join(collisions)
    return f"""<?xml version="1.0"?>
<!-- {comment} -->
<robot name="{name}">
  <link name="block">
    <contact>
      <lateral_friction value="0.9"/>
      <spinning_friction value="0.002"/>
      <rolling_friction value="0.0001"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="{mass_kg:.6f}"/>
      <inertia ixx="{ixx:.4e}" ixy="0" ixz="0" iyy="{iyy:.4e}" iyz="0" izz="{izz:.4e}"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="{visual_file}"/></geometry>
      <material name="block_white"><color rgba="0.9 0.9 0.9 1"/></material>
    </visual>
{collisions_xml}
  </link>
</robot>
"""


def _urdf(model: BlockModel, visual_file: str, body_file: str) -> str:
    cls, params = model.cls, model.params
    length, width, height = params.size_m(cls)
    stud_z = body_top_z_m(cls, params) + params.stud_height_m / 2
    collisions = [collision_xml(body_file)] + [
        collision_xml(xyz=(x, y, stud_z), cylinder=(params.stud_radius_m, params.stud_height_m))
        for x, y in model.studs_xy]
    comment = (f"{cls.name}: generated by ur5_block_sorter.sim.block_models. Frame: centre of the nominal\n"
               f"     body, x = long side ({length:.4f} m), y = short side ({width:.4f} m), z up (body height\n"
               f"     {height:.4f} m; studs {params.stud_height_m:.4f} m on top)")
    return block_urdf_text(cls.name, comment, block_mass_kg(model), (length, width, height), visual_file,
                           collisions)


def write_model(model: BlockModel, out: Path) -> list[Path]:
    """<class>.obj (visual), <class>_body.obj (the body's hull inset by Bullet's margin: the
    collision) and <class>.urdf."""
    name = model.cls.name
    files = {f"{name}.obj": _obj_text(name, model.pieces),
             f"{name}_body.obj": hulls_obj_text([inset_hull(model.body.vertices)], name + "_body"),
             f"{name}.urdf": _urdf(model, f"{name}.obj", f"{name}_body.obj")}
    written = []
    for fname, text in files.items():
        (out / fname).write_text(text)
        written.append(out / fname)
    return written


def generate(out_dir: Path | None = None, params: ShapeParams = NOMINAL) -> list[Path]:
    """Write every class's model with the dimensions `params` into out_dir (models/blocks)."""
    out = Path(out_dir) if out_dir is not None else paths.models_dir() / "blocks"
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for cls in BLOCK_CLASSES:
        written += write_model(build_model(cls, params), out)
    return written


def random_params(rng: np.random.Generator) -> ShapeParams:
    """Dimensions of a randomised model set for the detector's data set: another mesh set of
    the same blocks (the course's files, a user's) differs from ours by about this much."""
    return replace(NOMINAL,
                   pitch_m=NOMINAL.pitch_m * float(rng.uniform(0.985, 1.015)),
                   height_pitch_m=NOMINAL.height_pitch_m * float(rng.uniform(0.985, 1.015)),
                   stud_radius_m=float(rng.uniform(0.0118, 0.0140)),
                   stud_height_m=float(rng.uniform(0.0170, 0.0210)),
                   stud_chamfer_m=float(rng.uniform(0.0, 0.004)),
                   edge_chamfer_m=float(rng.choice([0.0, rng.uniform(0.0003, 0.0015)])))


# --- STL export (the course's mesh frame) ---------------------------------------------------
def mesh_frame_triangles(model: BlockModel) -> np.ndarray:
    """(m, 3, 3) triangles of the whole model in the course's mesh frame: origin at the centre of
    the bottom face, long side along y, z up (mesh x = -block y, mesh y = block x)."""
    return block_to_mesh_frame(model.cls, np.concatenate([p.vertices[p.triangles] for p in model.pieces]))


def stl_bytes(triangles: np.ndarray, header: str) -> bytes:
    """Binary STL of (m, 3, 3) triangles (counter-clockwise outward)."""
    tri = np.asarray(triangles, np.float32)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rec["n"], rec["v"] = n, tri
    return header.encode()[:80].ljust(80, b" ") + struct.pack("<I", len(tri)) + rec.tobytes()


def export_stl(out_dir: Path, layout: str = "locosim", params: ShapeParams = NOMINAL) -> list[Path]:
    """Write every class as a binary STL in the course's mesh frame: layout "locosim"
    (out/<class>/mesh/<class>.stl) or "flat" (out/<class>.stl)."""
    if layout not in ("locosim", "flat"):
        raise ValueError(f"layout must be 'locosim' or 'flat', got {layout!r}")
    written = []
    for cls in BLOCK_CLASSES:
        path = (Path(out_dir) / cls.name / "mesh" / f"{cls.name}.stl" if layout == "locosim"
                else Path(out_dir) / f"{cls.name}.stl")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(stl_bytes(mesh_frame_triangles(build_model(cls, params)),
                                   f"{cls.name}: ur5_block_sorter block_models, metres"))
        written.append(path)
    return written


if __name__ == "__main__":
    for old in (paths.models_dir() / "blocks").glob("*"):
        old.unlink()
    for path in generate():
        print(path)
