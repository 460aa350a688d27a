"""SimWorld: the PyBullet scene that replaces Gazebo (table, UR5 + gripper, blocks, ZED camera).

Each SimWorld owns its own DIRECT physics client (no global client), so several can live in
one process. World frame = table frame, z up, metres; simulation time in seconds advances
by 1 / physics_hz per step and never goes back (reset keeps the clock running, as a ROS
/clock must).

A block that leaves the table (knocked off the strip's end, onto the floor) is a fact of the
episode, never a broken world: ground truth keeps it, with its BlockState.state (OFF_TABLE, or
LOST once past the floor, where it is frozen: pinned, colliding with nothing, so that a body
falling for ever cannot upset the solver), and take_block_news() tells each change. Only a
non-finite or absurd state is broken (broken_reason); the world then stays as it is (it never
rebuilds or resets itself in the middle of an episode) until reset() makes a sane one.
"""
from __future__ import annotations

import collections
import dataclasses
import math
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np
import pybullet as pb

from ur5_block_sorter import block_classes, block_pose, evaluation, frames, gripper, world
from ur5_block_sorter.camera_model import Intrinsics
from ur5_block_sorter.sim import camera as cam
from ur5_block_sorter import paths
from ur5_block_sorter.sim import block_meshes, block_structure, spawner
from ur5_block_sorter.sim.arm import CommandError, SimArm
from ur5_block_sorter.sim.config import (IN_PLAY, LOST, OFF_TABLE, BlockNews, BlockState, CameraFrame,
                                         Knock, SimConfig)

__all__ = ["SimWorld", "CommandError"]

JITTER_TRANSLATION_M = 0.003      # camera pose jitter of capture(rng): per-axis sigma, clipped x1.5
JITTER_ROTATION_RAD = math.radians(0.4)
RENDER_REUSE_TOL = 1e-4           # m, rad, quaternion units: below this a scene counts as unchanged
#: push_block: the fastest knock (m/s). A block thrown faster leaves the table in a frame or
#: two; 1e308 m/s made Bullet's state non-finite and sent every block through the table.
MAX_PUSH_SPEED_M_S = 5.0
#: place_block: where a block may be put (world, metres): over the table or the strip, from its
#: top up to a metre above the table.
PLACE_X_RANGE_M = (0.0, 1.0)
PLACE_Y_RANGE_M = (world.BACK_WALL_Y_M, world.TABLE_Y_RANGE_M[1])
PLACE_Z_RANGE_M = (world.TABLE_TOP_Z_M, world.TABLE_TOP_Z_M + 1.0)
#: Below this (world z, m; the floor's top is at z = 0) a block has gone past the floor, off its
#: edge or through it: it is LOST and frozen where it is, before it falls far enough to matter.
LOST_BELOW_Z_M = -0.1
#: Farther than this from the world origin (m) a state is absurd: only a solver that blew up puts
#: a body there (a lost block is frozen a few centimetres below the floor).
ABSURD_DISTANCE_M = 100.0
#: How often step() looks where the blocks are (s of simulated time): a block falling off the
#: floor at 5 m/s moves 5 cm in that time.
WATCH_PERIOD_S = 0.01
#: The block news kept until take_block_news() (the oldest go first).
MAX_BLOCK_NEWS = 64
#: Knocks kept since the last reset (the oldest dropped beyond this).
MAX_KNOCKS = 256
#: A block let go of is watched this long (s) ...
RELEASE_WATCH_S = 1.0
#: ... and moving more than this (m, world xy, from where it was let go) is a knock "after its
#: release".
RELEASE_MOVE_M = 0.005
#: A new scene has settled when no block moves faster than this (m/s) nor turns faster than
#: this (rad/s): a block at rest jitters by far less, one tipping over by far more.
SETTLED_SPEED_M_S = 0.002
SETTLED_TURN_RAD_S = 0.02
#: PyBullet's collision filter of a dynamic body loaded from a URDF (group DefaultFilter, mask
#: AllFilter), restored when a frozen block comes back.
DYNAMIC_COLLISION_GROUP, DYNAMIC_COLLISION_MASK = 1, -1
#: PyBullet light of the nominal camera (capture without rng)
NOMINAL_LIGHT: dict = dict(lightDirection=[0.4, 0.9, 1.0], lightColor=[1.0, 1.0, 1.0],
                           lightAmbientCoeff=0.55, lightDiffuseCoeff=0.5, lightSpecularCoeff=0.05)


class SimWorld:
    """The simulated world. See the package docstring for the interface."""

    def __init__(self, cfg: SimConfig | None = None) -> None:
        self.cfg = cfg or SimConfig()
        # The block models first: a bad mesh folder stops here, before any physics client exists.
        self.block_models_dir = self._block_models_dir()
        if not paths.table_urdf_path().is_file():
            raise FileNotFoundError("table model missing: run python -m ur5_block_sorter.sim.table_model")
        self.dt = 1.0 / self.cfg.physics_hz
        self._connect()
        self._closed = False
        self.intrinsics = Intrinsics.zed_left(self.cfg.image_width, self.cfg.image_height)
        self._rays = cam.PixelRays(self.intrinsics)
        self._proj = cam.projection_matrix(self.intrinsics, self.cfg.near_m, self.cfg.far_m)
        self._blocks: list[tuple[int, str, tuple]] = []      # (body id, class, colour)
        self._block_bodies: dict[int, float] = {}   # body id -> width across the pads (m)
        self._states: list[str] = []                 # BlockState.state of each block
        self._pins: dict[int, int] = {}              # block index -> constraint freezing it (LOST)
        self._news: collections.deque[BlockNews] = collections.deque(maxlen=MAX_BLOCK_NEWS)
        # Ground truth of the episode's knocks (tests and benchmarks): per block the pose
        # (position, yaw) it rests at in its slot, None while it is not there.
        self._in_slot: list[tuple[np.ndarray, float] | None] = []
        self._knocks: collections.deque[Knock] = collections.deque(maxlen=MAX_KNOCKS)
        self._held_index: int | None = None
        # block index -> (position, yaw, time let go, names touching since) while watched
        self._released: dict[int, tuple[np.ndarray, float, float, list[str]]] = {}
        self._watch_every = max(1, round(WATCH_PERIOD_S * self.cfg.physics_hz))   # steps
        self._seg_lut = np.full(1, -1, np.int32)
        self._steps = 0
        self._noise_base = 0        # the scene's depth-noise seed (see _frame_noise_rng)
        self._scene_events = 0      # grasps, releases, pushes and places since the reset
        self._noise_table: np.ndarray | None = None
        self._render_cache_key: tuple | None = None
        self._render_cache: tuple | None = None
        self._prepared_frame: CameraFrame | None = None   # of the cached render; see prepare_render
        self._scene_serial = 0
        self.seed: int | None = None

    def _connect(self) -> None:
        """A fresh physics client with the renderer, the table and the arm (no blocks)."""
        self.client = c = pb.connect(pb.DIRECT)
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setTimeStep(self.dt, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSolverIterations=self.cfg.solver_iterations,
                                     deterministicOverlappingPairs=1, physicsClientId=c)
        # The renderer first: the EGL plugin only draws bodies loaded after it.
        self.renderer = cam.Renderer(c, self.cfg.renderer)
        self.table = pb.loadURDF(str(paths.table_urdf_path()), useFixedBase=True, physicsClientId=c)
        self.arm: SimArm | None = SimArm(c, self.cfg.ur5_model, self.dt) if self.cfg.with_arm else None

    def broken_reason(self) -> str | None:
        """Why the physics cannot be trusted any more, or None: a block's pose or the arm's joint
        state not finite, or a block farther than ABSURD_DISTANCE_M from the origin. Bullet does
        not recover from a non-finite state (its broadphase lets the other blocks fall through
        the table from then on), and nothing here tries: the world stays as it is until reset().
        A block off the table, on the floor or lost (BlockState.state) is not a broken world."""
        # Plain Python on PyBullet's tuples: sim_node asks at every state publication (100 Hz of
        # simulated time), where numpy's per-call cost on 7-number arrays tripled the check.
        self._check_open()
        for i, (body, name, _) in enumerate(self._blocks):
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
            if not all(map(math.isfinite, pos + orn)):
                return f"block {i} ({name}) has a non-finite pose"
            if math.hypot(*pos) > ABSURD_DISTANCE_M:
                return (f"block {i} ({name}) is at ({pos[0]:.4g}, {pos[1]:.4g}, {pos[2]:.4g}) m, "
                        f"beyond {ABSURD_DISTANCE_M:.0f} m of the origin")
        if self.arm is not None:
            states = pb.getJointStates(self.arm.body, self.arm.joints, physicsClientId=self.client)
            if not all(math.isfinite(x) for s in states for x in s[:2]):
                return "the arm's joint state is not finite"
        return None

    def _rebuild(self) -> None:
        """Throw the physics client away and make a fresh one (the clock keeps running); reset's
        first step on a broken world."""
        self.renderer.close()
        pb.disconnect(physicsClientId=self.client)
        self._blocks, self._block_bodies, self._states, self._pins = [], {}, [], {}
        self._render_cache_key = self._render_cache = self._prepared_frame = None
        self._connect()

    def _block_models_dir(self) -> Path:
        """The folder of the blocks' URDFs: a user's meshes (checked first: MeshError), a given
        model folder, or the project's own models."""
        if self.cfg.block_meshes:
            return block_meshes.prepare_model_set(self.cfg.block_meshes, self.cfg.block_mesh_cache).models_dir
        folder = Path(self.cfg.block_models_dir) if self.cfg.block_models_dir else paths.models_dir() / "blocks"
        missing = [n for n in block_classes.CLASS_NAMES if not paths.block_urdf_path(n, folder).is_file()]
        if missing:
            raise FileNotFoundError(f"block models missing in {folder}: {', '.join(missing)} "
                                    "(python -m ur5_block_sorter.sim.block_models writes models/blocks)")
        return folder

    def use_block_models(self, models_dir: str | Path) -> None:
        """Take the block URDFs of another folder from the next reset on (the data set's
        randomised model sets)."""
        self._check_open()
        self.cfg = dataclasses.replace(self.cfg, block_meshes=None, block_models_dir=str(models_dir))
        self.block_models_dir = self._block_models_dir()

    # --- scene --------------------------------------------------------------------------
    def reset(self, seed: int | None = 0, n_blocks: int = 8,
              classes: Sequence[str] | None = None, poses: str = block_pose.UPRIGHT,
              keep_clear: Sequence[tuple[float, float, float, float]] = ()) -> list[BlockState]:
        """A new random scene; returns ground_truth().

        Classes: `classes` (names, may repeat: each block is its own entry of ground_truth) or,
        when None, n_blocks random classes drawn WITHOUT replacement while n_blocks <= 11 (each
        class has a single slot on the strip) and with replacement beyond. Colours random from
        spawner.PALETTE per block. Blocks upright (poses "upright") or each on a face drawn with
        the seed ("any": bottom, a lateral face or top, see spawner), footprints >= cfg.min_gap_m
        apart (>= cfg.hard_min_gap_m when crowded), at random yaw, in the reachable part of the
        table, no footprint over a keep_clear rectangle (world x_min, y_min, x_max, y_max, metres:
        areas to keep free, such as a structure's site). Each block is put just above the table
        in its pose and let settle (_settle): ground truth is the pose it comes to rest in,
        which may be another face than the one drawn (an upside-down block on one stud tips
        over). The arm goes home with the gripper open. The same seed gives the same scene.
        ValueError on bad input (nothing is changed then)."""
        self._check_open()
        if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
        rng = np.random.default_rng(seed)
        placements = spawner.layout(rng, int(n_blocks), classes, self.cfg, poses, keep_clear)
        if self.broken_reason() is not None:
            self._rebuild()          # a sane world whatever came before
        c = self.client
        if self.arm is not None:
            self.arm.release(collide_now=True)
        for index in list(self._pins):
            self._unfreeze(index)
        for body, _, _ in self._blocks:
            pb.removeBody(body, physicsClientId=c)
        self._blocks = []
        for p in placements:
            cls = block_classes.block_class(p.class_name)
            # 0.1 mm above its resting height: nothing starts inside the table
            body = pb.loadURDF(str(paths.block_urdf_path(cls.name, self.block_models_dir)),
                               basePosition=[p.x_m, p.y_m, world.TABLE_TOP_Z_M + p.centre_height_m + 1e-4],
                               baseOrientation=p.orientation_xyzw(),
                               flags=block_structure.CYLINDER_URDF_FLAGS, physicsClientId=c)
            pb.changeVisualShape(body, -1, rgbaColor=list(p.colour_rgba), physicsClientId=c)
            # Resting blocks sleep: Bullet's contact jitter would let long boxes creep by
            # millimetres a minute. A touch (finger, arm, another block) wakes them.
            pb.changeDynamics(body, -1, activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING,
                              physicsClientId=c)
            if self.cfg.block_friction_anchor:      # see SimConfig: resting contacts hold
                pb.changeDynamics(body, -1, frictionAnchor=1, physicsClientId=c)
            # (Bullet's ~1 mm margin around convex hulls: the models' hulls are inset by it,
            # sim.convex; it is left as it is, margin 0 would reach only some shapes.)
            self._blocks.append((body, cls.name, p.colour_rgba))
        self._states = [IN_PLAY] * len(self._blocks)
        self._news.clear()
        self._in_slot = [None] * len(self._blocks)
        self._knocks.clear()
        self._held_index = None
        self._released.clear()
        # body id -> width (m) across the pads of a grasp, for the gripper's reading
        self._block_bodies = {b: block_classes.block_class(name).width_m for b, name, _ in self._blocks}
        # Segmentation look-up: body id -> block index; the last entry (-1) serves id -1.
        bodies = [self.table] + list(self._block_bodies) + ([self.arm.body] if self.arm else [])
        lut = np.full(max(bodies) + 2, -1, np.int32)
        for i, (body, _, _) in enumerate(self._blocks):
            lut[body] = i
        self._seg_lut = lut
        if self.arm is not None:
            self.arm.reset(np.asarray(world.HOME_Q_RAD), np.full(2, gripper.FINGER_MAX_M))
        self.seed = seed
        self._scene_serial += 1
        self._noise_base = (int(np.random.default_rng().integers(2**62)) if seed is None else seed + 7919)
        self._scene_events = 0
        self._settle()
        return self.ground_truth()

    def _settle(self) -> None:
        """Let a new scene come to rest: cfg.settle_steps, then more while a block still moves
        (a lying or upside-down block may tip onto another face), up to cfg.settle_max_s."""
        self.step(self.cfg.settle_steps)
        limit_s = self.time_s - self.cfg.settle_steps * self.dt + self.cfg.settle_max_s
        while self._a_block_moves() and self.time_s < limit_s:
            self.step(self._watch_every)

    def _a_block_moves(self) -> bool:
        """True while some block moves faster than SETTLED_SPEED_M_S or turns faster than
        SETTLED_TURN_RAD_S (a sleeping block does neither)."""
        for body, _, _ in self._blocks:
            lin, ang = pb.getBaseVelocity(body, physicsClientId=self.client)
            if math.hypot(*lin) > SETTLED_SPEED_M_S or math.hypot(*ang) > SETTLED_TURN_RAD_S:
                return True
        return False

    def ground_truth(self) -> list[BlockState]:
        """Every block of the scene in spawn order (the index used by segmentation), those off
        the table or lost included (BlockState.state), as they are now: a broken world's
        non-finite poses too."""
        self._check_open()
        out = []
        for (body, name, colour), state in zip(self._blocks, self._states):
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
            r = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
            yaw = math.atan2(r[1, 0], r[0, 0])
            tilt = math.acos(max(-1.0, min(1.0, r[2, 2])))
            face = block_pose.face_down(orn) if all(map(math.isfinite, orn)) else ""
            out.append(BlockState(name, np.array(pos), yaw, body, np.array(orn), tilt, colour, state, face))
        return out

    def take_block_news(self) -> list[BlockNews]:
        """The changes of BlockState.state since the last call (a block left the table, was lost
        past the floor, came back above the table), oldest first; at most MAX_BLOCK_NEWS are
        kept. A reset starts afresh."""
        self._check_open()
        news = list(self._news)
        self._news.clear()
        return news

    @property
    def knocks(self) -> list[Knock]:
        """The blocks that left their slot while nothing held them, since the last reset, oldest
        first (at most MAX_KNOCKS)."""
        return list(self._knocks)

    def _watch_release(self, i: int, body: int, name: str, pos, yaw: float, held: bool) -> None:
        """Watch block i for RELEASE_WATCH_S after the gripper lets go of it; a knock when it
        moved over RELEASE_MOVE_M meanwhile."""
        if held:
            if self._held_index != i:
                self._scene_events += 1
            self._held_index = i
            self._released.pop(i, None)
            return
        if self._held_index == i:
            self._held_index = None
            self._scene_events += 1
            self._released[i] = (np.array(pos), yaw, self.time_s, [])
        watch = self._released.get(i)
        if watch is None:
            return
        start, yaw0, t0, touching = watch
        for n in self._touching(body):
            if n not in touching:
                touching.append(n)
        if self.time_s - t0 < RELEASE_WATCH_S:
            return
        del self._released[i]
        moved = float(np.linalg.norm(np.array(pos)[:2] - start[:2]))     # (it drops onto its place)
        if moved > RELEASE_MOVE_M:
            sym = block_classes.block_class(name).yaw_symmetry_rad
            d = (yaw - yaw0) % sym
            self._knocks.append(Knock(i, name, t0, moved, min(d, sym - d), tuple(touching), "moved after its release"))

    def _watch_slot(self, i: int, body: int, name: str, pos, orn) -> None:
        """Note when block i comes to rest in its slot, and a knock when it leaves it unheld."""
        r = pb.getMatrixFromQuaternion(orn)
        yaw = math.atan2(r[3], r[0])
        held = self.arm is not None and self.arm.grasped_body == body
        self._watch_release(i, body, name, pos, yaw, held)
        truth = evaluation.TruePose(name, tuple(pos), yaw, block_pose.face_down(orn))
        in_slot = evaluation.judge_block(truth).success
        rest = self._in_slot[i]
        if in_slot and not held:
            if rest is None:
                lin, _ = pb.getBaseVelocity(body, physicsClientId=self.client)
                if np.linalg.norm(lin) < 0.005:          # resting there, not passing through
                    self._in_slot[i] = (np.array(pos), yaw)
            return
        if rest is None:
            return
        self._in_slot[i] = None
        if held:
            return            # picked up from its slot (a client setting it again): no knock
        sym = block_classes.block_class(name).yaw_symmetry_rad
        d = (yaw - rest[1]) % sym
        self._knocks.append(Knock(i, name, self.time_s, float(np.linalg.norm(np.array(pos) - rest[0])),
                                  min(d, sym - d), self._touching(body)))

    def _touching(self, body: int) -> tuple[str, ...]:
        """Names of what touches `body` now: arm links, blocks (their class), table, strip."""
        names = []
        for c in pb.getContactPoints(bodyA=body, physicsClientId=self.client):
            other, link = c[2], c[4]
            if other in self._block_bodies:
                name = next(n for b, n, _ in self._blocks if b == other)
            elif self.arm is not None and other == self.arm.body:
                name = (pb.getBodyInfo(other, physicsClientId=self.client)[0].decode() if link < 0 else
                        pb.getJointInfo(other, link, physicsClientId=self.client)[12].decode())
            elif other == self.table:
                name = "table" if link < 0 else pb.getJointInfo(other, link, physicsClientId=self.client)[12].decode()
            else:
                name = f"body {other}"
            if name not in names:
                names.append(name)
        return tuple(names)

    # --- blocks off the table ------------------------------------------------------------------
    def _watch_blocks(self) -> None:
        """Note each block's state (BlockState.state) and every change of it; freeze a block
        found past the floor; note knocks off the slots. A non-finite pose is left to
        broken_reason."""
        for i, (body, name, _) in enumerate(self._blocks):
            if self._states[i] == LOST:
                continue          # frozen: LOST until place_block or reset
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
            if all(map(math.isfinite, pos + orn)):
                self._watch_slot(i, body, name, pos, orn)
            state = _where(pos)
            if state is None or state == self._states[i]:
                continue
            if state == LOST:
                self._freeze(i)
            self._states[i] = state
            self._news.append(BlockNews(i, name, state, tuple(pos), self.time_s))

    def _freeze(self, index: int) -> None:
        """Pin block `index` where it is, colliding with nothing: a lost block would otherwise
        fall for ever (its coordinates growing until the solver's numbers are absurd) or
        press into another lost block."""
        body, c = self._blocks[index][0], self.client
        if self.arm is not None and self.arm.grasped_body == body:
            self.arm.release(collide_now=True)
        pb.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        pb.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=c)
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        self._pins[index] = pb.createConstraint(body, -1, -1, -1, pb.JOINT_FIXED, [0, 0, 0],
                                                parentFramePosition=[0, 0, 0], childFramePosition=pos,
                                                childFrameOrientation=orn, physicsClientId=c)

    def _unfreeze(self, index: int) -> None:
        """Undo _freeze: the block moves and collides again."""
        body, c = self._blocks[index][0], self.client
        pb.removeConstraint(self._pins.pop(index), physicsClientId=c)
        pb.setCollisionFilterGroupMask(body, -1, DYNAMIC_COLLISION_GROUP, DYNAMIC_COLLISION_MASK,
                                       physicsClientId=c)

    @property
    def n_blocks(self) -> int:
        return len(self._blocks)

    def push_block(self, index: int, velocity_m_s: Sequence[float]) -> None:
        """Knock block `index` (ground_truth order): let go of it if it is in the grasp and
        give it this world-frame linear velocity (m/s)."""
        body = self._block_body(index)
        v = np.asarray(velocity_m_s, float).reshape(-1)
        if v.size != 3 or not np.all(np.isfinite(v)):
            raise ValueError(f"velocity must be 3 finite numbers (m/s), got {velocity_m_s!r}"[:200])
        speed = float(np.linalg.norm(v))
        if speed > MAX_PUSH_SPEED_M_S:
            raise ValueError(f"velocity: speed {speed:.3g} m/s is out of range; allowed 0 .. "
                             f"{MAX_PUSH_SPEED_M_S} m/s")
        if self._states[int(index)] == LOST:
            raise ValueError(f"block {index} ({self._blocks[int(index)][1]}) is lost past the floor and "
                             "frozen: place_block brings it back")
        held = self.arm is not None and self.arm.grasped_body == body
        if held:
            self.arm.release(collide_now=True)
        self._scene_events += 1
        pb.changeDynamics(body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP, physicsClientId=self.client)
        pb.resetBaseVelocity(body, v.tolist(), [0, 0, 0], physicsClientId=self.client)

    def place_block(self, index: int, x_m: float, y_m: float, yaw_rad: float = 0.0,
                    z_m: float | None = None) -> bool:
        """Teleport block `index` upright to world (x, y[, z]) at yaw (out of the grasp if held);
        z defaults to resting on the table top, or on the strip's where (x, y) is over it. True when it was taken out of the grasp. A block
        off the table or lost is in play again (a lost one unfrozen)."""
        body = self._block_body(index)
        vals = [x_m, y_m, yaw_rad] + ([] if z_m is None else [z_m])
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError("place_block needs finite coordinates")
        for field, value, (lo, hi) in (("x", x_m, PLACE_X_RANGE_M), ("y", y_m, PLACE_Y_RANGE_M),
                                       ("z", z_m, PLACE_Z_RANGE_M)):
            if value is not None and not lo <= float(value) <= hi:
                raise ValueError(f"{field} = {float(value):.4g} m is out of range; allowed {lo:.3f} .. {hi:.3f} m "
                                 "(over the table or the strip)")
        held = self.arm is not None and self.arm.grasped_body == body
        if held:
            self.arm.release(collide_now=True)
        if int(index) in self._pins:
            self._unfreeze(int(index))
        self._states[int(index)] = IN_PLAY      # every place is above the table top
        self._scene_events += 1
        self._in_slot[int(index)] = None        # moved by hand: not a knock
        cls = block_classes.block_class(self._blocks[index][1])
        lift = world.STRIP_TOP_Z_M - world.TABLE_TOP_Z_M if world.over_strip(float(x_m), float(y_m)) else 0.0
        z = cls.rest_centre_z_m + lift + 1e-4 if z_m is None else float(z_m)
        pb.resetBasePositionAndOrientation(body, [float(x_m), float(y_m), z],
                                           frames.yaw_to_quaternion(float(yaw_rad)),
                                           physicsClientId=self.client)
        pb.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        pb.changeDynamics(body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP, physicsClientId=self.client)
        return held

    def _block_body(self, index: int) -> int:
        self._check_open()
        if not isinstance(index, (int, np.integer)) or not 0 <= index < len(self._blocks):
            raise ValueError(f"block index {index!r} out of range (scene has {len(self._blocks)} blocks)")
        return self._blocks[int(index)][0]

    # --- time -----------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        """Simulation time (s) since this world was made."""
        return self._steps * self.dt

    def step(self, n: int = 1) -> None:
        """Advance the physics n steps of 1 / physics_hz seconds (arm servo and grasp included;
        every WATCH_PERIOD_S the blocks' states, see take_block_news)."""
        self._check_open()
        c = self.client
        arm = self.arm
        for _ in range(int(n)):
            if arm is not None:
                arm.before_step(self._steps * self.dt)
            pb.stepSimulation(physicsClientId=c)
            self._steps += 1
            if arm is not None:
                arm.after_step(self._block_bodies, self.cfg.grasp_constraint)
            if self._steps % self._watch_every == 0:
                self._watch_blocks()

    # --- arm ------------------------------------------------------------------------------
    def set_arm_command(self, q_arm6: Sequence[float], fingers2: Sequence[float]) -> None:
        """Position targets: 6 arm joints (rad, ARM_JOINT_NAMES order) and 2 fingers (m, pad
        face to tool axis). Followed within the joint speed limits. CommandError (a ValueError)
        for a wrong length, NaN or a value beyond the limits; the arm then keeps its target."""
        self._require_arm().command(q_arm6, fingers2)

    def set_arm_trajectory(self, positions, times_s) -> float:
        """Follow a joint trajectory from now on (sim.trajectory: rows of 6 arm joints (rad) and 2
        fingers (m) at times from now (s), strictly increasing), interpolated on the simulation's
        clock; a later command or trajectory replaces it. TrajectoryError (a ValueError) for one
        it cannot follow. Returns its duration (s)."""
        return self._require_arm().follow(positions, times_s, self.time_s)

    def arm_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_arm (6,) rad, fingers (2,) m) measured now."""
        q = self._require_arm().positions()
        return q[:6], q[6:]

    def arm_velocities(self) -> np.ndarray:
        """(8,) joint velocities (rad/s, m/s)."""
        return self._require_arm().velocities()

    def arm_moving(self) -> bool:
        """True while the commanded set-point still travels towards the target."""
        return self.arm is not None and self.arm.moving()

    def reset_arm(self, q_arm6: Sequence[float], fingers2: Sequence[float]) -> None:
        """Teleport the arm to a configuration (tests, dataset making)."""
        self._require_arm().reset(np.asarray(q_arm6, float), np.asarray(fingers2, float))

    def grasped_block(self) -> int | None:
        """Index (ground_truth order) of the block held by the grasp constraint, or None."""
        if self.arm is None or self.arm.grasped_body is None:
            return None
        return int(self._seg_lut[self.arm.grasped_body])

    def flange_pose_world(self) -> np.ndarray:
        """4x4 world pose of the tool flange (DH frame 6)."""
        arm = self._require_arm()
        return arm.link_pose(arm.flange_link)

    def tcp_pose_world(self) -> np.ndarray:
        """4x4 world pose of the TCP (flange + TOOL_LENGTH_M along flange z)."""
        arm = self._require_arm()
        return arm.link_pose(arm.tool_link)

    def _require_arm(self) -> SimArm:
        self._check_open()
        if self.arm is None:
            raise RuntimeError("this SimWorld was made with with_arm=False")
        return self.arm

    # --- camera ---------------------------------------------------------------------------
    @property
    def renderer_name(self) -> str:
        return self.renderer.name

    def camera_pose(self, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(world_R_cam, world_p_cam) of the ZED left optical frame; jittered by rng (a few mm,
        < 0.5 degree) when given."""
        r, t = frames.WORLD_R_CAMERA.copy(), frames.WORLD_P_CAMERA.copy()
        if rng is not None:
            dt = np.clip(rng.normal(0.0, JITTER_TRANSLATION_M, 3), -1.5 * JITTER_TRANSLATION_M,
                         1.5 * JITTER_TRANSLATION_M)
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            angle = rng.uniform(0.0, JITTER_ROTATION_RAD)
            r = cam.small_rotation(axis * angle) @ r
            t = t + dt
        return r, t

    def capture(self, rng: np.random.Generator | None = None, segmentation: bool = True) -> CameraFrame:
        """Render the ZED left camera now (see CameraFrame). Without rng: the nominal camera
        and light; with rng: random light direction/colour/ambient and a small pose jitter
        (dataset making). The EGL renderer ignores PyBullet's light arguments, so there the
        light is randomised on the image (_relight: colour gains, brightness, a directional
        gradient); the tiny renderer takes them as they are. Depth noise
        (cfg.depth_noise_sigma_m on camera z) is always applied, drawn from rng when given,
        else from the scene's seed and its events so far (_frame_noise_rng: the same on any
        machine). A scene that has not changed since the last capture is not rendered again
        (same image; without rng, the same noise until the next event). segmentation=False skips
        the segmentation pass (about 20 % of the render; sim_node does not need it): the
        frame's segmentation is then None; such a capture of the nominal camera returns the
        frame prepare_render made, if the scene has not changed since, stamped now."""
        self._check_open()
        r, t = self.camera_pose(rng)
        light = dict(NOMINAL_LIGHT)
        if rng is None and not segmentation and self._prepared_frame is not None:
            frame, self._prepared_frame = self._prepared_frame, None   # its noise serves one capture
            if self._same_render(self._render_key(r, t, light, False)):
                return dataclasses.replace(frame, stamp_s=self.time_s)
        if rng is not None:
            d = rng.normal(size=3)
            d[2] = abs(d[2]) + 0.5
            light = dict(lightDirection=(d / np.linalg.norm(d)).tolist(),
                         lightColor=rng.uniform(0.8, 1.0, 3).tolist(),
                         lightAmbientCoeff=float(rng.uniform(0.35, 0.7)),
                         lightDiffuseCoeff=float(rng.uniform(0.3, 0.7)),
                         lightSpecularCoeff=float(rng.uniform(0.0, 0.2)))
        rgb, z_clean, seg = self._render(r, t, light, segmentation)
        if rng is not None and self.renderer.name == "egl":
            rgb = _relight(rgb, rng)
        else:
            rgb = rgb.copy()
        return self._compose_frame(rgb, z_clean, seg, rng if rng is not None else self._frame_noise_rng())

    def _compose_frame(self, rgb: np.ndarray, z_clean: np.ndarray, seg: np.ndarray | None,
                       noise_rng: np.random.Generator) -> CameraFrame:
        """The frame of a render: depth noise (cfg.depth_noise_sigma_m on camera z, drawn from
        noise_rng), the organised cloud, stamped now."""
        h, w = z_clean.shape
        sigma = self.cfg.depth_noise_sigma_m
        if sigma > 0:
            z = z_clean + np.float32(sigma) * self._noise_field(noise_rng)
        else:
            z = z_clean
        # The organised cloud as PointCloud2 lays it out: x, y, z, rgb float32 per pixel, rgb
        # = 0x00RRGGBB in the float's bits (little-endian bytes B, G, R, 0).
        cloud = np.empty((h, w, 4), np.float32)
        np.multiply(self._rays.xz, z, out=cloud[..., 0])
        np.multiply(self._rays.yz, z, out=cloud[..., 1])
        cloud[..., 2] = z
        bgr0 = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGRA)
        bgr0[..., 3] = 0
        cloud[..., 3] = bgr0.view(np.float32)[..., 0]
        points = cloud[..., :3]
        return CameraFrame(rgb=rgb, points_cam=points, segmentation=None if seg is None else seg.copy(),
                           intrinsics=self.intrinsics,
                           stamp_s=self.time_s, cloud_xyzrgb=cloud)

    def prepare_render(self) -> bool:
        """Make the next frame of the nominal camera ahead, unsent: render the view (unless the
        last render still shows the scene) and draw the next frame's depth noise and cloud, so
        that the next capture(segmentation=False) of an unchanged scene only stamps it (a render
        is 50-100 ms here, the noise and the cloud 10-30). True when it rendered, False when the
        last render still showed the scene."""
        self._check_open()
        before = self._render_cache
        rgb, z_clean, _ = self._render(*self.camera_pose(None), NOMINAL_LIGHT, False)
        if self._prepared_frame is None:
            self._prepared_frame = self._compose_frame(rgb.copy(), z_clean, None, self._frame_noise_rng())
        return self._render_cache is not before

    def _render(self, r: np.ndarray, t: np.ndarray, light: dict, segmentation: bool
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(rgb (H, W, 3) uint8, clean camera z (H, W) float32 with NaN where nothing,
        segmentation or None) of the camera at (r, t) under `light`: the cached render while it
        still shows the scene (_render_key), else a new one."""
        key = self._render_key(r, t, light, segmentation)
        if not self._same_render(key):
            w, h = self.intrinsics.width, self.intrinsics.height
            flags = 0 if segmentation else pb.ER_NO_SEGMENTATION_MASK
            out = pb.getCameraImage(w, h, cam.view_matrix(r, t), self._proj, shadow=int(self.cfg.shadows),
                                    flags=flags, renderer=self.renderer.flag, physicsClientId=self.client,
                                    **light)
            rgb = cv2.cvtColor(np.asarray(out[2], np.uint8).reshape(h, w, 4), cv2.COLOR_RGBA2RGB)
            depth = np.asarray(out[3], np.float32).reshape(h, w)
            seg_raw = np.asarray(out[4], np.int32).reshape(h, w)
            z = cam.depth_buffer_to_z(depth, self.cfg.near_m, self.cfg.far_m)
            if segmentation:
                z[(seg_raw < 0) | (depth >= 1.0 - 1e-7)] = np.nan
                seg = self._seg_lut[np.clip(seg_raw, -1, len(self._seg_lut) - 1)]
            else:
                z[depth >= 1.0 - 1e-7] = np.nan
                seg = None
            self._render_cache_key, self._render_cache = key, (rgb, z, seg)
            self._prepared_frame = None   # made from the render this one replaces
        return self._render_cache

    def _render_key(self, r: np.ndarray, t: np.ndarray, light: dict, segmentation: bool) -> tuple:
        """What a render depends on: (scene, camera pose and light exactly; block poses and arm
        joints as a vector compared within RENDER_REUSE_TOL). Renders of equal keys would not
        differ visibly (0.1 mm is a fifth of a pixel at the near table edge), so a static scene
        is rendered once and re-published with fresh depth noise."""
        exact = (self._scene_serial, segmentation, r.tobytes(), t.tobytes(), repr(sorted(light.items())))
        parts = [np.concatenate(pb.getBasePositionAndOrientation(body, physicsClientId=self.client))
                 for body, _, _ in self._blocks]
        if self.arm is not None:
            parts.append(self.arm.positions())
        return exact, (np.concatenate(parts) if parts else np.zeros(0))

    def _same_render(self, key: tuple) -> bool:
        if self._render_cache_key is None or key[0] != self._render_cache_key[0]:
            return False
        a, b = key[1], self._render_cache_key[1]
        return a.shape == b.shape and (a.size == 0 or float(np.abs(a - b).max()) < RENDER_REUSE_TOL)

    def _frame_noise_rng(self) -> np.random.Generator:
        """The depth noise of a frame of the nominal camera: drawn from the scene's seed and the
        number of its events so far (grasps and releases of a block, pushes, places), never from
        how many frames came before. While the arm moves, the camera renders at most once per
        min_wall_s of wall time (sim.pacing), so the count of frames before a vision request
        depends on the machine; keyed so, the same scene at the same stage of an episode shows
        the same noise on an idle and on a busy machine. Frames between two events repeat their
        noise, as they repeat their render."""
        return np.random.default_rng([self._noise_base, self._scene_events])

    def _noise_field(self, rng: np.random.Generator) -> np.ndarray:
        """(H, W) float32 standard normal noise: a window at a random offset into a long table of
        normals drawn once (a fresh 1280x720 draw costs 10-25 ms here, the window ~1 ms); the
        value of a pixel is independent between frames whose offsets differ."""
        h, w = self.intrinsics.height, self.intrinsics.width
        n = h * w
        if self._noise_table is None:
            self._noise_table = np.random.default_rng(12345).standard_normal(4 * n, dtype=np.float32)
        offset = int(rng.integers(0, 3 * n))
        field = self._noise_table[offset:offset + n].reshape(h, w)
        return -field if rng.random() < 0.5 else field

    # --- life -----------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("this SimWorld is closed")

    def close(self) -> None:
        """Disconnect the physics client (idempotent). PyBullet's EGL plugin keeps one window
        for the whole process: closing one of two EGL worlds of a process destroys it under the
        other, whose renders then fail or crash; give extra worlds renderer="tiny"."""
        if not self._closed:
            self.renderer.close()
            pb.disconnect(physicsClientId=self.client)
            self._closed = True

    def __enter__(self) -> "SimWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


def _where(pos: Sequence[float]) -> str | None:
    """BlockState.state of a block whose centre is at world `pos` (m); None when not finite."""
    z = pos[2]
    if not all(map(math.isfinite, pos)):
        return None
    if z < LOST_BELOW_Z_M:
        return LOST
    # A block resting on the table, the strip or the tray has its centre above the table top.
    return OFF_TABLE if z < world.TABLE_TOP_Z_M else IN_PLAY


def _relight(rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The image under a random light: per-channel gains (light colour), a brightness factor
    (ambient) and a linear gradient across the image (light direction, up to +-12 %)."""
    h, w, _ = rgb.shape
    gains = rng.uniform(0.88, 1.05, 3) * rng.uniform(0.8, 1.15)
    direction = rng.normal(size=2)
    direction *= rng.uniform(0.0, 0.12) / max(np.linalg.norm(direction), 1e-9)
    u = np.linspace(-1.0, 1.0, w, dtype=np.float32)
    v = np.linspace(-1.0, 1.0, h, dtype=np.float32)
    shade = 1.0 + direction[0] * u[None, :] + direction[1] * v[:, None]
    out = rgb.astype(np.float32) * shade[..., None] * gains.astype(np.float32)
    return np.clip(out, 0, 255).astype(np.uint8)
