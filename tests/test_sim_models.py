"""The generated models: block meshes, the UR5 URDF against the C++ kinematics, up to date."""
from __future__ import annotations

import numpy as np
import pytest

from ur5_block_sorter import block_classes, block_shapes, frames, gripper, ur5_motion
from ur5_block_sorter import paths
from ur5_block_sorter.sim import SimConfig, SimWorld, block_models, table_model, ur5_urdf


def _read_obj(path):
    verts, normals, faces = [], [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(x) for x in parts[1:]])
        elif parts[0] == "vn":
            normals.append([float(x) for x in parts[1:]])
        elif parts[0] == "f":
            faces.append([tuple(int(a) for a in t.split("//")) for t in parts[1:]])
    return np.array(verts), np.array(normals), faces


@pytest.mark.parametrize("name", block_classes.CLASS_NAMES)
def test_block_mesh_has_the_class_size_studs_and_outward_faces(name):
    cls = block_classes.block_class(name)
    v, n, faces = _read_obj(paths.models_dir() / "blocks" / f"{name}.obj")
    assert np.allclose(v.min(0), [-cls.length_m / 2, -cls.width_m / 2, -cls.height_m / 2], atol=1e-6)
    assert np.allclose(v.max(0), [cls.length_m / 2, cls.width_m / 2, cls.top_of_studs_m - cls.height_m / 2],
                       atol=1e-6)
    for face in faces:
        a, b, c = (v[i - 1] for i, _ in face)
        cross = np.cross(b - a, c - a)
        if np.linalg.norm(cross) > 1e-12:
            assert cross @ n[face[0][1] - 1] > -1e-9, f"{name}: a face winds against its normal"
    # the studs: 26.6 mm across at the unit centres, their top edge chamfered
    top = v[v[:, 2] > cls.top_of_studs_m - cls.height_m / 2 - 1e-6]
    for sx, sy in block_shapes.stud_centres_m(cls):
        near = top[np.hypot(top[:, 0] - sx, top[:, 1] - sy) < block_classes.STUD_RADIUS_M + 1e-6]
        assert len(near) > 0
        radius = np.hypot(near[:, 0] - sx, near[:, 1] - sy).max()
        assert radius == pytest.approx(block_classes.STUD_RADIUS_M - block_classes.STUD_CHAMFER_M, abs=1e-5)


@pytest.mark.parametrize("name, studs_xy_mm", [
    ("X1-Y1-Z2", [(0, 0)]), ("X1-Y2-Z2", [(-16, 0), (16, 0)]), ("X1-Y2-Z2-CHAMFER", [(16, 0)]),
    ("X1-Y2-Z2-TWINFILLET", [(0, 0)]), ("X1-Y3-Z2-FILLET", [(32, 0)]),
    ("X1-Y4-Z1", [(-48, 0), (-16, 0), (16, 0), (48, 0)]), ("X2-Y2-Z2-FILLET", [(16, -16), (16, 16)]),
])
def test_studs_stand_where_the_course_models_have_them(name, studs_xy_mm):
    got = sorted((round(1e3 * x), round(1e3 * y)) for x, y in block_shapes.stud_centres_m(block_classes.block_class(name)))
    assert got == sorted(studs_xy_mm)


@pytest.mark.parametrize("name, x_mm, height_mm", [
    ("X1-Y2-Z2-CHAMFER", 1.0, 37.5), ("X1-Y2-Z2-CHAMFER", -31.0, 19.3),
    ("X1-Y3-Z2-FILLET", 3.0, 36.7), ("X1-Y3-Z2-FILLET", -25.0, 30.0), ("X1-Y3-Z2-FILLET", -47.5, 18.8),
    ("X1-Y2-Z2-TWINFILLET", 23.0, 34.8), ("X1-Y2-Z2-TWINFILLET", -27.0, 31.4),
    ("X2-Y2-Z2-FILLET", -21.0, 35.7), ("X2-Y2-Z2-FILLET", -31.0, 23.2), ("X1-Y2-Z2", -30.0, 37.5),
])
def test_the_tops_follow_the_measured_profiles(name, x_mm, height_mm):
    cls = block_classes.block_class(name)
    assert 1e3 * block_shapes.top_height_m(cls, x_mm / 1e3) == pytest.approx(height_mm, abs=0.3)


def test_shaped_tops_are_lighter_than_the_plain_top():
    plain = block_models.block_mass_kg(block_models.build_model(block_classes.block_class("X1-Y2-Z2")))
    for name in ("X1-Y2-Z2-CHAMFER", "X1-Y2-Z2-TWINFILLET"):
        assert block_models.block_mass_kg(block_models.build_model(block_classes.block_class(name))) < plain


@pytest.mark.parametrize("name", ["X1-Y2-Z1", "X1-Y2-Z2-CHAMFER", "X2-Y2-Z2-FILLET"])
def test_a_block_rests_on_the_table_at_its_body_height(name):
    # Collision hulls are inset by Bullet's margin: the block stands where the mesh says.
    world = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36, with_arm=False))
    try:
        (b,) = world.reset(seed=1, classes=[name])
        world.step(240)
        b = world.ground_truth()[0]
        assert b.position_m[2] == pytest.approx(block_classes.block_class(name).rest_centre_z_m, abs=2e-4)
        assert b.tilt_rad < 1e-3
    finally:
        world.close()


def test_randomised_model_sets_keep_the_bottom_and_change_the_studs():
    rng = np.random.default_rng(3)
    cls = block_classes.block_class("X1-Y3-Z2")
    nominal = block_models.build_model(cls)
    params = block_models.random_params(rng)
    other = block_models.build_model(cls, params)
    lo = other.triangles[..., 2].min()
    hi = other.triangles[..., 2].max()
    assert lo == pytest.approx(-cls.height_m / 2, abs=1e-9)
    length, _, height = params.size_m(cls)
    assert hi == pytest.approx(-cls.height_m / 2 + height + params.stud_height_m, abs=1e-6)
    assert abs(length - cls.length_m) <= 0.02 * cls.length_m
    assert not np.allclose(other.triangles.reshape(-1, 3).max(0), nominal.triangles.reshape(-1, 3).max(0))


def test_committed_models_equal_the_generators_output(tmp_path):
    block_models.generate(tmp_path / "blocks")
    for f in sorted((tmp_path / "blocks").iterdir()):
        assert f.read_text() == (paths.models_dir() / "blocks" / f.name).read_text(), f.name
    assert ur5_urdf.urdf_text() == paths.ur5_urdf_path().read_text()
    assert table_model.urdf_text() == paths.table_urdf_path().read_text()


@pytest.mark.parametrize("model_name", ["course", "cb3"])
def test_urdf_flange_pose_equals_direct_kinematics_through_world_T_base(model_name):
    world = SimWorld(SimConfig(renderer="tiny", ur5_model=model_name, image_width=64, image_height=36))
    try:
        model = ur5_motion.Ur5Model.by_name(model_name)
        rng = np.random.default_rng(11)
        for _ in range(60):
            q = rng.uniform(np.asarray(model.q_min), np.asarray(model.q_max))
            world.reset_arm(q, [0.02, 0.03])
            expected = frames.WORLD_T_BASE @ np.asarray(ur5_motion.direct_kinematics(q, model))
            assert np.allclose(world.flange_pose_world(), expected, atol=2e-6)
            tcp = expected @ np.array([0, 0, gripper.TOOL_LENGTH_M, 1.0])
            assert np.allclose(world.tcp_pose_world()[:3, 3], tcp[:3], atol=2e-6)
    finally:
        world.close()


def test_urdf_joints_have_the_spec_names_limits_and_speeds():
    import pybullet as pb
    world = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    try:
        model = ur5_motion.Ur5Model.course()
        info = {pb.getJointInfo(world.arm.body, j, physicsClientId=world.client)[1].decode():
                pb.getJointInfo(world.arm.body, j, physicsClientId=world.client)
                for j in range(pb.getNumJoints(world.arm.body, physicsClientId=world.client))}
        for i, name in enumerate(ur5_motion.ARM_JOINT_NAMES):
            assert info[name][2] == pb.JOINT_REVOLUTE
            assert info[name][8] == pytest.approx(model.q_min[i])
            assert info[name][9] == pytest.approx(model.q_max[i])
            assert info[name][11] == pytest.approx(model.max_joint_speed)
        for name in gripper.FINGER_JOINT_NAMES:
            assert info[name][2] == pb.JOINT_PRISMATIC
            assert (info[name][8], info[name][9]) == pytest.approx((0.0, gripper.FINGER_MAX_M))
    finally:
        world.close()


def test_finger_pads_stand_at_their_joint_positions_around_the_tcp():
    import pybullet as pb
    from ur5_block_sorter.testing import oracle
    sim = SimWorld(SimConfig(renderer="tiny", image_width=64, image_height=36))
    try:
        sim.reset(seed=0, n_blocks=0)
        q = oracle.tool_down_ik(0.3, 0.5, 1.0, 0.0, np.asarray(sim.arm_state()[0]))
        for s in (0.0, 0.02, 0.045):
            sim.reset_arm(q, [s, s])
            tcp = sim.tcp_pose_world()[:3, 3]
            y_dir = sim.flange_pose_world()[:3, 1]      # tool down, yaw 0 or pi: +-world y
            assert abs(y_dir[1]) == pytest.approx(1.0, abs=1e-6)
            lo_l, hi_l = pb.getAABB(sim.arm.body, sim.arm.finger_joints[0], physicsClientId=sim.client)
            lo_r, hi_r = pb.getAABB(sim.arm.body, sim.arm.finger_joints[1], physicsClientId=sim.client)
            margin = 2e-3   # PyBullet's AABB includes a contact margin
            # finger_left lies on flange +y, its inner face s from the tool axis; finger_right on -y.
            left_inner = lo_l[1] if y_dir[1] > 0 else hi_l[1]
            right_inner = hi_r[1] if y_dir[1] > 0 else lo_r[1]
            assert left_inner == pytest.approx(tcp[1] + s * y_dir[1], abs=margin)
            assert right_inner == pytest.approx(tcp[1] - s * y_dir[1], abs=margin)
            assert lo_l[2] == pytest.approx(tcp[2] - gripper.PAD_HEIGHT_M / 2, abs=margin)
            assert (lo_l[0] + hi_l[0]) / 2 == pytest.approx(tcp[0], abs=1e-3)
    finally:
        sim.close()
