"""A user's block meshes (sim.block_meshes): the project's models exported as STL files in the
course's layout load, stand and render as the models do; bad folders stop with the reason."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from ur5_block_sorter import block_classes
from ur5_block_sorter.sim import SimConfig, SimWorld, block_meshes, block_models

pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("meshes")
    block_models.export_stl(root / "locosim", "locosim")
    block_models.export_stl(root / "flat", "flat")
    return root


def _write_stl(path, tris):
    path.write_bytes(block_models.stl_bytes(tris, "test"))


def test_both_layouts_are_found_and_read_back_as_written(exported):
    for layout in ("locosim", "flat"):
        files = block_meshes.find_mesh_files(exported / layout)
        assert sorted(files) == sorted(block_classes.CLASS_NAMES)
    model = block_models.build_model(block_classes.block_class("X1-Y3-Z2-FILLET"))
    tris = block_meshes.read_stl(exported / "flat" / "X1-Y3-Z2-FILLET.stl")
    assert np.allclose(tris, block_models.mesh_frame_triangles(model), atol=1e-6)
    # and back into the block frame: the model's own shell
    back = block_meshes.to_block_frame(model.cls, tris).reshape(-1, 3)
    own = model.triangles.reshape(-1, 3)
    assert np.allclose(back.min(0), own.min(0), atol=1e-6) and np.allclose(back.max(0), own.max(0), atol=1e-6)


def test_an_ascii_stl_reads_as_its_binary_twin(tmp_path, exported):
    tris = block_meshes.read_stl(exported / "flat" / "X1-Y1-Z2.stl")
    lines = ["solid block"]
    for t in tris:
        lines += ["facet normal 0 0 0", "outer loop"] + [f"vertex {x:.9g} {y:.9g} {z:.9g}" for x, y, z in t]
        lines += ["endloop", "endfacet"]
    (tmp_path / "a.stl").write_text("\n".join(lines + ["endsolid block"]))
    assert np.allclose(block_meshes.read_stl(tmp_path / "a.stl"), tris)


def test_the_loaded_meshes_stand_like_the_models_and_are_cached_outside_the_folder(exported, tmp_path):
    before = sorted(p.name for p in (exported / "locosim").rglob("*"))
    prepared = block_meshes.prepare_model_set(exported / "locosim", tmp_path / "cache")
    assert sorted(p.name for p in (exported / "locosim").rglob("*")) == before   # nothing written in DIR
    assert prepared.models_dir.parent == tmp_path / "cache"
    again = block_meshes.prepare_model_set(exported / "locosim", tmp_path / "cache")
    assert again.models_dir == prepared.models_dir
    classes = list(block_classes.CLASS_NAMES)
    own = SimWorld(SimConfig(with_arm=False, renderer="tiny", image_width=640, image_height=360))
    user = SimWorld(SimConfig(with_arm=False, renderer="tiny", image_width=640, image_height=360,
                              block_meshes=str(exported / "locosim"), block_mesh_cache=str(tmp_path / "cache")))
    try:
        gt_own, gt_user = own.reset(seed=5, classes=classes), user.reset(seed=5, classes=classes)
        own.step(240)
        user.step(240)
        for a, b in zip(own.ground_truth(), user.ground_truth()):
            cls = block_classes.block_class(b.class_name)
            # VHACD's parts lie within a voxel of the mesh: the block stands within 0.5 mm
            assert b.position_m[2] == pytest.approx(cls.rest_centre_z_m, abs=5e-4), b.class_name
            assert np.allclose(a.position_m[:2], b.position_m[:2], atol=1e-3) and b.tilt_rad < 0.01
        seg_own, seg_user = own.capture().segmentation, user.capture().segmentation
        for i in range(len(classes)):
            n_own, n_user = (seg_own == i).sum(), (seg_user == i).sum()
            assert n_own > 30 and abs(n_user - n_own) <= 0.1 * n_own, classes[i]
    finally:
        own.close()
        user.close()


def test_a_missing_class_is_named(tmp_path, exported):
    for f in (exported / "flat").iterdir():
        if f.name != "X1-Y4-Z1.stl":
            (tmp_path / f.name).write_bytes(f.read_bytes())
    with pytest.raises(block_meshes.MeshError, match="lacks 1 class.*X1-Y4-Z1"):
        SimWorld(SimConfig(with_arm=False, renderer="tiny", block_meshes=str(tmp_path)))
    with pytest.raises(block_meshes.MeshError, match="does not exist"):
        block_meshes.find_mesh_files(tmp_path / "nowhere")


def _copy_flat(src, dst):
    dst.mkdir()
    for f in src.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    return dst


@pytest.mark.parametrize("damage, message", [
    ("garbage", r"X1-Y2-Z2\.stl: not a readable STL"),
    ("truncated", r"X1-Y2-Z2\.stl: not a readable STL"),
    ("millimetres", r"X1-Y2-Z2\.stl: bounding box 31000\.0 x 63000\.0 x 57000\.0 mm.*millimetres"),
    ("long side on x", r"X1-Y2-Z2\.stl: bounding box 63\.0 x 31\.0 x 57\.0 mm.*expected 31\.0 x 63\.0 x 57\.0.*along x"),
    ("too tall", r"X1-Y2-Z2\.stl: bounding box 31\.0 x 63\.0 x 61\.0 mm.*differs by more than"),
    ("origin at the centre", r"X1-Y2-Z2\.stl: .*origin must be the centre of the bottom face"),
])
def test_a_bad_file_stops_with_what_was_expected_and_measured(tmp_path, exported, damage, message):
    folder = _copy_flat(exported / "flat", tmp_path / "m")
    path = folder / "X1-Y2-Z2.stl"
    tris = block_meshes.read_stl(path)
    if damage == "garbage":
        path.write_bytes(b"\x00\x01not a mesh" * 10)
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[:-20])
    elif damage == "millimetres":
        _write_stl(path, tris * 1000)
    elif damage == "long side on x":
        _write_stl(path, tris[..., [1, 0, 2]] * np.array([1, -1, 1]))
    elif damage == "too tall":
        _write_stl(path, tris * np.array([1, 1, 61 / 57]))
    else:
        _write_stl(path, tris - np.array([0, 0, 0.0285]))
    with pytest.raises(block_meshes.MeshError, match=message):
        block_meshes.check_mesh_dir(folder)


def test_the_binary_header_count_must_match_the_file(tmp_path):
    path = tmp_path / "X.stl"
    path.write_bytes(b" " * 80 + struct.pack("<I", 1000) + b"\x00" * 50)
    with pytest.raises(block_meshes.MeshError, match="not a readable STL"):
        block_meshes.read_stl(path)
