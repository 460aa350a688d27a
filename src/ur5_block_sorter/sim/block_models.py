"""Generator of the 11 block models (OBJ meshes + URDF) into models/blocks/.

The blocks are hollow, as the course's are (SPEC.md): outer walls, a cross wall between units,
a top plate, stud tubes with their caps, open at the bottom; the four tops of block_shapes. The
visual mesh is that shell, built with exact booleans (sim.shell_mesh); the collision is a small
set of convex parts that follows the same structure (sim.block_structure: walls and plate as
box primitives, the studs solid from outside), so a block collides where its mesh is and a
block set on another takes the lower studs into its cells. The exported STL files are the
shell too. Mass, centre of mass and inertia are the nominal ABS shell's (sim.shell_mesh).

Block frame (block_classes): origin at the centre of the nominal body (SPEC's size of the class:
a randomised model set keeps the bottom where the nominal one has it), x along the long side,
z up.

Run `python -m ur5_block_sorter.sim.block_models` to regenerate models/blocks (deterministic).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from ur5_block_sorter.block_classes import BLOCK_CLASSES, BlockClass
from ur5_block_sorter.block_shapes import (NOMINAL, ShapeParams, block_to_mesh_frame, stud_centres_m,
                                           top_profile)
from ur5_block_sorter import paths
from ur5_block_sorter.sim import block_structure, shell_mesh
from ur5_block_sorter.sim.shell_mesh import MassProperties

#: Segments of a stud's circle in the collision hull.
STUD_HULL_SEGMENTS: int = 48


@dataclass
class BlockModel:
    """One class's model: the shell's triangles (m, 3, 3) and the collision structure, block frame."""

    cls: BlockClass
    params: ShapeParams
    triangles: np.ndarray
    structure: block_structure.StructureSpec

    @property
    def studs_xy(self) -> list[tuple[float, float]]:
        return stud_centres_m(self.cls, self.params)

    @cached_property
    def parts(self) -> list:
        """The collision's convex parts (block_structure.collision_parts of the structure)."""
        return block_structure.collision_parts(self.structure)


def body_top_z_m(cls: BlockClass, params: ShapeParams) -> float:
    """Block-frame z of the body's flat top in a model set whose bottom stays at -H_nominal/2."""
    return -cls.height_m / 2 + params.size_m(cls)[2]


def structure_spec(cls: BlockClass, params: ShapeParams = NOMINAL) -> block_structure.StructureSpec:
    """The collision structure of `cls` with the dimensions `params` (block frame)."""
    length, width, _ = params.size_m(cls)
    top_z = body_top_z_m(cls, params)
    prof = top_profile(cls, params)
    dz = shell_mesh.body_bottom_shift_m(cls, params)
    profile = np.column_stack([prof[:, 0], prof[:, 1] + dz])
    ux, uy = shell_mesh.unit_centres_m(cls, params)
    studs = [block_structure.StudSpec(x, y, params.stud_radius_m, _stud_points(x, y, top_z, params),
                                      params.stud_radius_m - params.stud_wall_m)
             for x, y in stud_centres_m(cls, params)]
    return block_structure.StructureSpec(length, width, -cls.height_m / 2, profile, ux, uy, studs,
                                         params.stud_height_m, params.hollow, params.wall_m, params.plate_m)


def _stud_points(x: float, y: float, top_z: float, params: ShapeParams) -> np.ndarray:
    """Points of a stud's outer surface, a chamfered cylinder standing on the body's top at
    top_z (from a little inside the plate, so that it overlaps it)."""
    r, c = params.stud_radius_m, params.stud_chamfer_m
    z0, z1 = top_z - shell_mesh.STUD_SINK_M, top_z + params.stud_height_m
    ang = np.linspace(0.0, 2 * math.pi, STUD_HULL_SEGMENTS, endpoint=False)
    rings = [(r, z0), (r, z1 - c), (r - c, z1)] if c > 0 else [(r, z0), (r, z1)]
    return np.vstack([np.column_stack([x + rad * np.cos(ang), y + rad * np.sin(ang), np.full(len(ang), z)])
                      for rad, z in rings])


def build_model(cls: BlockClass, params: ShapeParams = NOMINAL) -> BlockModel:
    """The model of `cls` with the dimensions `params` (block frame: the bottom at -H_nominal/2)."""
    return BlockModel(cls, params, shell_mesh.shell_triangles(cls, params), structure_spec(cls, params))


def block_mass_properties(model: BlockModel) -> MassProperties:
    """The ABS shell's mass properties: the nominal class's for the nominal set (every model
    of a class weighs the same), the model's own shell for a randomised set."""
    if model.params == NOMINAL:
        return shell_mesh.class_mass_properties(model.cls)
    return shell_mesh.mass_properties(model.triangles)


def block_mass_kg(model: BlockModel) -> float:
    """Mass of the block (kg): ABS times the shell's volume."""
    return block_mass_properties(model).mass_kg


def _corner_normals(tris: np.ndarray, studs_xy: list[tuple[float, float]], radius_m: float) -> np.ndarray:
    """(m, 3, 3) shading normals: each face's own, but the studs' sides shaded round (radial
    from the stud's axis)."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)
    normals = np.repeat(n[:, None, :], 3, axis=1)
    side = np.abs(n[:, 2]) < 0.2
    for x, y in studs_xy:
        rad = tris[..., :2] - np.array([x, y])
        dist = np.linalg.norm(rad, axis=-1)
        on = side & (np.abs(dist - radius_m) < 2e-4).all(axis=1)
        if not on.any():
            continue
        radial = rad[on] / dist[on][..., None]
        normals[on] = np.concatenate([radial, np.zeros(radial.shape[:-1] + (1,))], axis=-1)
    return normals


def obj_text(name: str, tris: np.ndarray, normals: np.ndarray | None = None) -> str:
    """An OBJ file of triangles (m, 3, 3) with shared vertices and per-corner normals."""
    verts, inverse = np.unique(np.round(tris.reshape(-1, 3), 7), axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3) + 1
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    lines = [f"# {name}: generated by ur5_block_sorter (metres, block frame)", f"o {name}"]
    lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in verts]
    if normals is None:
        lines += [f"f {a} {b} {c}" for a, b, c in faces[keep]]
        return "\n".join(lines) + "\n"
    nrm = normals[keep].reshape(-1, 3)
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in nrm]
    lines += ["f " + " ".join(f"{v}//{3 * k + j + 1}" for j, v in enumerate(face))
              for k, face in enumerate(faces[keep])]
    return "\n".join(lines) + "\n"


def block_urdf_text(name: str, comment: str, mass: MassProperties, visual_file: str, collisions: list[str]) -> str:
    """A block's URDF: one link, the blocks' contact friction, the shell's mass and inertia, the
    visual mesh and the collision elements. The inertial frame stays at the link's origin (the
    body centre), with the inertia moved there: PyBullet reports and sets a body's pose at its
    inertial frame, and every pose of a block (ground truth, vision, the planner) is its body
    centre's."""
    c = mass.com_m
    i = mass.inertia_kg_m2 + mass.mass_kg * (float(c @ c) * np.eye(3) - np.outer(c, c))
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
      <mass value="{mass.mass_kg:.6f}"/>
      <inertia ixx="{i[0, 0]:.4e}" ixy="{i[0, 1]:.4e}" ixz="{i[0, 2]:.4e}" iyy="{i[1, 1]:.4e}" iyz="{i[1, 2]:.4e}" izz="{i[2, 2]:.4e}"/>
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


def write_model(model: BlockModel, out: Path) -> list[Path]:
    """<class>.obj (the visual shell), <class>_studs.obj (the studs' collision hulls, inset by
    Bullet's margin) and <class>.urdf (the boxes of the structure, the hulls' file)."""
    cls, params = model.cls, model.params
    name = cls.name
    parts = model.parts
    hulls = block_structure.hulls_text(parts, name + "_studs")
    length, width, height = params.size_m(cls)
    comment = (f"{name}: generated by ur5_block_sorter.sim.block_models: a hollow shell. Frame: centre of the\n"
               f"     nominal body, x = long side ({length:.4f} m), y = short side ({width:.4f} m), z up (body\n"
               f"     height {height:.4f} m; studs {params.stud_height_m:.4f} m on top). Collision: {len(parts)} convex parts")
    files = {f"{name}.obj": obj_text(name, model.triangles,
                                     _corner_normals(model.triangles, model.studs_xy, params.stud_radius_m))}
    if hulls is not None:
        files[f"{name}_studs.obj"] = hulls
    files[f"{name}.urdf"] = block_urdf_text(
        name, comment, block_mass_properties(model), f"{name}.obj",
        block_structure.collision_xml(parts, f"{name}_studs.obj" if hulls is not None else None))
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
    """(m, 3, 3) triangles of the model's shell in the course's mesh frame: origin at the centre
    of the bottom face, long side along y, z up (mesh x = -block y, mesh y = block x)."""
    return block_to_mesh_frame(model.cls, model.triangles)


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
