"""Scenes of poses "any" in the physics (no ROS): each block dropped in its drawn pose comes to
rest on the table, and the ground truth's face is the one it rests on."""
from __future__ import annotations

import collections

import numpy as np
import pybullet as pb
import pytest

from ur5_block_sorter import block_classes, block_pose, frames, world
from ur5_block_sorter.sim import SimConfig, SimWorld, spawner

SEEDS = range(6)
#: A block rests flat on a face when that face's normal is this close to world -z (degrees).
FLAT_DEG = 5.0
#: Contact points lie on the face they belong to within this (m: Bullet's margin, the hulls' inset).
ON_FACE_M = 0.002


@pytest.fixture(scope="module")
def scenes():
    """(placements drawn, ground truth, the table contacts of each block in its own frame) per seed."""
    w = SimWorld(SimConfig(with_arm=False, renderer="tiny", image_width=64, image_height=36))
    try:
        out = []
        for seed in SEEDS:
            drawn = spawner.layout(np.random.default_rng(seed), 8, None, w.cfg, block_pose.ANY)
            truth = w.reset(seed=seed, n_blocks=8, poses=block_pose.ANY)
            out.append((drawn, truth, [_table_contacts(w, s) for s in truth], [_others_touching(w, s) for s in truth],
                        [np.linalg.norm(pb.getBaseVelocity(s.body_id, physicsClientId=w.client)[0]) for s in truth]))
        yield out
    finally:
        w.close()


def _table_contacts(w: SimWorld, s) -> np.ndarray:
    """(k, 4): each contact of the block with the table, its point in the block's frame (m) and
    its signed distance (m, negative: into the table)."""
    r = frames.rotation_from_quaternion(*s.orientation_xyzw)
    rows = [[*(r.T @ (np.array(c[5]) - s.position_m)), c[8]]
            for c in pb.getContactPoints(bodyA=s.body_id, bodyB=w.table, physicsClientId=w.client)]
    return np.array(rows).reshape(-1, 4)


def _others_touching(w: SimWorld, s) -> set[int]:
    return {c[2] for c in pb.getContactPoints(bodyA=s.body_id, physicsClientId=w.client) if c[2] != w.table}


def _lean_deg(s) -> float:
    """How far the block is from resting flat on any face (degrees)."""
    r = frames.rotation_from_quaternion(*s.orientation_xyzw)
    return float(np.degrees(np.arccos(min(1.0, np.abs(r[2]).max()))))


def test_every_block_rests_on_the_table_neither_floating_nor_through_it(scenes):
    for drawn, truth, contacts, touching, speeds in scenes:
        for s, c, others, speed in zip(truth, contacts, touching, speeds):
            cls = block_classes.block_class(s.class_name)
            assert s.state == "in_play" and speed < 0.005, (s.class_name, speed)
            assert len(c) >= 3 and not others, f"{s.class_name} does not rest on the table alone"
            assert c[:, 3].min() > -ON_FACE_M, f"{s.class_name} sinks {-c[:, 3].min():.4f} m into the table"
            height = s.position_m[2] - world.TABLE_TOP_Z_M
            assert min(cls.length_m, cls.width_m, cls.height_m) / 2 - ON_FACE_M <= height \
                <= max(cls.length_m / 2, cls.height_m / 2 + block_classes.STUD_HEIGHT_M) + ON_FACE_M


def test_the_face_of_the_ground_truth_is_the_one_the_table_touches(scenes):
    flat = 0
    for _, truth, contacts, _, _ in scenes:
        for s, c in zip(truth, contacts):
            if _lean_deg(s) > FLAT_DEG:
                continue
            flat += 1
            cls = block_classes.block_class(s.class_name)
            half = np.array([cls.length_m, cls.width_m, cls.height_m]) / 2
            p = c[:, :3]
            if s.face == "bottom":
                assert np.allclose(p[:, 2], -half[2], atol=ON_FACE_M), s.class_name
            elif s.face == "top":           # on the studs or the top itself, never below it
                assert (p[:, 2] > half[2] - ON_FACE_M).all(), s.class_name
            else:                           # all on one lateral face: an end (x) or a long side (y)
                on_x = [np.allclose(p[:, 0], sign * half[0], atol=ON_FACE_M) for sign in (-1, 1)]
                on_y = [np.allclose(p[:, 1], sign * half[1], atol=ON_FACE_M) for sign in (-1, 1)]
                assert s.face == "side" and any(on_x + on_y), s.class_name
    assert flat >= 0.8 * 8 * len(SEEDS)


def test_blocks_rest_on_the_face_drawn_unless_a_shaped_top_tips_them(scenes):
    faces = collections.Counter()
    for drawn, truth, _, _, _ in scenes:
        for p, s in zip(drawn, truth):
            faces[s.face] += 1
            cls = block_classes.block_class(s.class_name)
            # (a chamfered or filleted top, upside down, leans on its studs and its lowest edge)
            if cls.top == "STUDS" or p.face != "top":
                assert s.face == p.face, (s.class_name, p.face, s.face)
                assert s.position_m[2] - world.TABLE_TOP_Z_M == pytest.approx(p.centre_height_m, abs=ON_FACE_M)
                assert _lean_deg(s) < FLAT_DEG
    assert set(faces) == set(block_pose.FACES), faces
