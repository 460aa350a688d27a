"""The simulated UR5 and its gripper: position control within speed limits, and the grasp.

Commands are position targets: 6 arm joints (rad) and 2 finger joints (m, pad face to tool
axis, ur5_block_sorter.gripper). Each physics step the commanded set-point moves towards the
target along a straight line in joint space, as fast as the slowest joint allows within
MAX_JOINT_SPEED_RAD_S (all arm joints arrive together); the fingers likewise within
FINGER_SPEED_M_S. PyBullet's joint motors track the set-point (stiff position servo).

The grasp: contact and friction, plus a fixed constraint between the flange and a block that
is created only while both finger pads touch that same block and the fingers are not being
opened, and removed as soon as the fingers are commanded open (as the course's Gazebo grasp
plugin did). The block is held where it was when the pads closed on it, turned square to the
pads about the tool axis (as a squeeze between flat pads leaves it; see _squared_to_pads), and
the fingers stay on its faces while it is held, short of a closed target: what a client reads
of the fingers tells it whether it holds a block.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pybullet as pb

from ur5_block_sorter import frames, gripper, paths, ur5_motion, world
from ur5_block_sorter.motion.joint_state import JOINT_NAMES
from ur5_block_sorter.path_events import arrived
from ur5_block_sorter.sim.trajectory import Following, make_trajectory

ARM_FORCE_NM = (330.0, 330.0, 330.0, 120.0, 120.0, 120.0)   # servo force limits (stiff tracking)
#: Each finger's force limit. A hollow block's wall is 1.2 mm thick: 25 N drove a pad 2-5 mm into
#: an X1-Y1-Z2 now and then before the grasp formed, through the wall into the cell (the block
#: then carried off by one pad, dropped or set in another's slot); 5 N squeezes every grasp
#: alike (measured: the fingers' deepest squeeze before the grasp forms the same in 36 grasps)
#: and still pushes a 30 g block across the table 20 times over.
FINGER_FORCE_N = 5.0
#: The most the grasp constraint pushes a held block back to where the pads hold it (N): what two
#: pads squeezing at FINGER_FORCE_N hold by friction (mu about 1), and some 30 times a block's
#: weight, so that it follows the arm's accelerations. A block set on studs a millimetre off
#: (vision's error along its length) is pushed by their chamfers and slides in the grasp into
#: nesting, as a block held by friction does; at 300 N the grasp held it rigidly and it shoved
#: the structure instead (the castle with 1 mm of pick error: every block off; at 10 N: all
#: within 1.1 mm).
GRASP_MAX_FORCE_N = 10.0
SQUEEZE_STEPS = 24             # physics steps (0.1 s) of two-pad contact, while closing, before the constraint forms
GRASP_ERP = 0.8                # error reduction of the grasp constraint (stiff hold)
RECOLLIDE_GAP_M = 0.003        # pads this far open past their grasp position collide again
OPEN_RELEASE_M = 0.001          # a finger target this much beyond its grasp position releases
SQUARE_SNAP_MAX_RAD = 0.2      # a grasped block this close to square to the pads is held square
#: The grasp forms only with the pads at most this much wider apart than the block's width: pads
#: stopped wider hold it across a corner or an end, not squeezed on two faces (m)
ATTACH_SLACK_M = 0.003


class CommandError(ValueError):
    """A malformed arm/gripper command (wrong length, NaN, beyond limits)."""


class SimArm:
    """The UR5 + gripper body of one physics client."""

    def __init__(self, client: int, model_name: str = "course", dt: float = 1 / 240) -> None:
        self.client = client
        self.model = ur5_motion.Ur5Model.by_name(model_name)
        self.dt = dt
        urdf = paths.ur5_urdf_path()
        if model_name != "course":
            urdf = urdf.with_name(f"ur5_gripper_{model_name}.urdf")
        if not urdf.is_file():
            raise FileNotFoundError(f"robot model {urdf} missing: "
                                    "run python -m ur5_block_sorter.sim.ur5_urdf")
        self.urdf_path = urdf       # the robot model loaded (the node's robot_description)
        wtb = np.array(ur5_motion.world_T_base())
        quat = list(frames.quaternion_from_rotation(wtb[:3, :3]))
        self.body = pb.loadURDF(str(urdf), basePosition=wtb[:3, 3].tolist(), baseOrientation=quat,
                                useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                physicsClientId=client)
        by_name = {}
        # (parent link index (-1: the base), child link index, child link name) of every joint
        self._tree: list[tuple[int, int, str]] = []
        for j in range(pb.getNumJoints(self.body, physicsClientId=client)):
            info = pb.getJointInfo(self.body, j, physicsClientId=client)
            by_name[info[1].decode()] = j
            by_name["link:" + info[12].decode()] = j
            self._tree.append((int(info[16]), j, info[12].decode()))
        self.base_link_name = pb.getBodyInfo(self.body, physicsClientId=client)[0].decode()
        self._link_names = {-1: self.base_link_name, **{j: name for _, j, name in self._tree}}
        self.arm_joints = [by_name[n] for n in ur5_motion.ARM_JOINT_NAMES]
        self.finger_joints = [by_name[n] for n in gripper.FINGER_JOINT_NAMES]
        self.joints = self.arm_joints + self.finger_joints
        self.flange_link = by_name["link:flange"]
        self.tool_link = by_name["link:tool0"]
        self.q_min = np.concatenate([np.asarray(self.model.q_min), [0.0, 0.0]])
        self.q_max = np.concatenate([np.asarray(self.model.q_max), [gripper.FINGER_MAX_M] * 2])
        self._forces = list(ARM_FORCE_NM) + [FINGER_FORCE_N] * 2
        for j in self.joints:   # no default velocity motors fighting ours
            pb.changeDynamics(self.body, j, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0, physicsClientId=client)
        self.grasp_constraint: int | None = None
        self.grasped_body: int | None = None
        self._grasp_fingers = np.zeros(2)
        self._squeeze_steps = 0
        self._uncollided_body: int | None = None
        self._gripper_links = [self.flange_link] + self.finger_joints
        self.reset(np.asarray(world.HOME_Q_RAD), np.full(2, gripper.FINGER_MAX_M))

    # --- commands -------------------------------------------------------------------------
    def validate(self, q_arm: Sequence[float], fingers: Sequence[float]) -> np.ndarray:
        """The 8-vector of a command, or CommandError saying what is wrong with it."""
        q = np.asarray(q_arm, dtype=float).reshape(-1)
        f = np.asarray(fingers, dtype=float).reshape(-1)
        if q.size != 6:
            raise CommandError(f"expected 6 arm joint positions, got {q.size}")
        if f.size != 2:
            raise CommandError(f"expected 2 finger positions, got {f.size}")
        target = np.concatenate([q, f])
        if not np.all(np.isfinite(target)):
            raise CommandError(f"command has non-finite values: {target.tolist()}")
        bad = np.nonzero((target < self.q_min - 1e-9) | (target > self.q_max + 1e-9))[0]
        if bad.size:
            names = list(JOINT_NAMES)
            what = ", ".join(f"{names[i]}={target[i]:.4g} not in [{self.q_min[i]:.4g}, {self.q_max[i]:.4g}]"
                             for i in bad)
            raise CommandError(f"command beyond joint limits: {what}")
        return target

    def command(self, q_arm: Sequence[float], fingers: Sequence[float]) -> None:
        """Set position targets (validated first; a bad command changes nothing). A trajectory
        being followed stops: the latest command wins."""
        self.target = self.validate(q_arm, fingers)
        self._trajectory = None

    def follow(self, positions, times, now_s: float) -> float:
        """Follow a trajectory (sim.trajectory) from now_s on, starting from the present target;
        TrajectoryError (a ValueError) for one it cannot follow (nothing changes then). Returns
        its duration (s)."""
        traj = make_trajectory(self.target, positions, times, lambda row: self.validate(row[:6], row[6:]))
        self._trajectory = Following(traj, now_s)
        return traj.end_s

    @property
    def following(self) -> bool:
        """True while a trajectory is being followed."""
        return self._trajectory is not None

    def reset(self, q_arm: np.ndarray, fingers: np.ndarray) -> None:
        """Teleport the arm and fingers (no motion), targets = that configuration."""
        self.release(collide_now=True)
        q = self.validate(q_arm, fingers)
        for j, v in zip(self.joints, q):
            pb.resetJointState(self.body, j, float(v), 0.0, physicsClientId=self.client)
        self.target = q.copy()
        self.setpoint = q.copy()
        self.setpoint_vel = np.zeros(8)
        self._trajectory = None

    # --- per step ---------------------------------------------------------------------------
    def _goal(self) -> np.ndarray:
        """Where the set-point travels: the target, except that fingers holding a block stop
        at the block's faces (where they stood when the grasp formed), as real pads do: the
        grasp turns the pads' collisions off, and without this the fingers would close into
        the block and their positions tell nothing of what is held."""
        if self.grasp_constraint is None:
            return self.target
        goal = self.target.copy()
        goal[6:] = np.maximum(goal[6:], self._grasp_fingers)
        return goal

    def before_step(self, now_s: float | None = None) -> None:
        """Advance the set-point within the speed limits and send it to the joint motors; while
        a trajectory is followed (and now_s, the simulation time, given) its point for now_s is
        the target."""
        if self._trajectory is not None and now_s is not None:
            following = self._trajectory
            self.target = following.target(now_s, self._stands_at)
            if following.done(now_s):
                self._trajectory = None
        err = self._goal() - self.setpoint
        vel = np.zeros(8)
        arm_err = err[:6]
        worst = float(np.max(np.abs(arm_err)))
        max_step = self.model.max_joint_speed * self.dt
        if worst > 0.0:
            scale = min(1.0, max_step / worst)
            vel[:6] = arm_err * scale / self.dt
        f_step = gripper.FINGER_SPEED_M_S * self.dt
        vel[6:] = np.clip(err[6:], -f_step, f_step) / self.dt
        self.setpoint = self.setpoint + vel * self.dt
        self.setpoint_vel = vel
        pb.setJointMotorControlArray(
            self.body, self.joints, pb.POSITION_CONTROL, targetPositions=self.setpoint.tolist(),
            targetVelocities=vel.tolist(), forces=self._forces,
            positionGains=[0.5] * 6 + [0.2] * 2, velocityGains=[1.0] * 8, physicsClientId=self.client)

    def after_step(self, block_bodies: dict[int, float], use_constraint: bool) -> None:
        """Create or remove the grasp constraint (block_bodies: body id -> the block's width, m,
        across the pads once squared to them)."""
        if self._uncollided_body is not None and self.grasp_constraint is None:
            self._restore_collisions()
        if self.grasp_constraint is not None:
            opening = self.target[6:] > self._grasp_fingers + OPEN_RELEASE_M
            if np.any(opening):
                self.release()
            return
        if not use_constraint:
            return
        pos = self.positions()
        closing = np.all(self.target[6:] <= pos[6:] + 1e-4)
        if not closing:
            self._squeeze_steps = 0
            return
        touching = []
        for link in self.finger_joints:
            pts = pb.getContactPoints(bodyA=self.body, linkIndexA=link, physicsClientId=self.client)
            touching.append({p[2] for p in pts if p[2] in block_bodies})
        both = touching[0] & touching[1]
        # Pads stopped wider than the block touch it across a corner or an end (a block misread
        # as a narrower class, grasped off its centre): no firm hold. Formed there, the grasp
        # squared the block to the pads through them (its collisions off), and the pads, inside
        # its walls when the release gave them back, hooked it and carried it off on the rise.
        both = {b for b in both if float(pos[6:].sum()) <= block_bodies[b] + ATTACH_SLACK_M}
        # Attach once both pads have touched the block for a moment, so that the squeeze has
        # turned it square to the pads first. The steps count while the fingers close: a light
        # squeeze's contact comes and goes from step to step, and counting only unbroken runs
        # let the arm lift (and drop) a block held by friction alone.
        if both:
            self._squeeze_steps += 1
            if self._squeeze_steps >= SQUEEZE_STEPS:
                self._attach(min(both), block_bodies[min(both)])
                self._squeeze_steps = 0

    def _attach(self, body: int, width_m: float) -> None:
        c = self.client
        self._restore_collisions(force=True)    # a block released earlier collides again
        pb.changeDynamics(body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP, physicsClientId=c)
        ls = pb.getLinkState(self.body, self.flange_link, computeForwardKinematics=True, physicsClientId=c)
        parent_pos, parent_orn = ls[0], ls[1]          # flange inertial frame in the world
        child_pos, child_orn = pb.getBasePositionAndOrientation(body, physicsClientId=c)
        inv_pos, inv_orn = pb.invertTransform(parent_pos, parent_orn)
        rel_pos, rel_orn = pb.multiplyTransforms(inv_pos, inv_orn, child_pos, child_orn)
        rel_orn = _squared_to_pads(rel_orn)
        cid = pb.createConstraint(self.body, self.flange_link, body, -1, pb.JOINT_FIXED, [0, 0, 0],
                                  parentFramePosition=rel_pos, childFramePosition=[0, 0, 0],
                                  parentFrameOrientation=rel_orn, childFrameOrientation=[0, 0, 0, 1],
                                  physicsClientId=c)
        pb.changeConstraint(cid, maxForce=GRASP_MAX_FORCE_N, erp=GRASP_ERP, physicsClientId=c)
        # While the constraint holds the block, the pads' contacts would fight it (and let the
        # block creep in the grasp when the arm swings): the gripper stops colliding with it.
        for link in self._gripper_links:
            pb.setCollisionFilterPair(self.body, body, link, -1, 0, physicsClientId=c)
        self._uncollided_body = body
        self.grasp_constraint = cid
        self.grasped_body = body
        # Held, the pads rest on the block's faces, as rigid pads on a rigid block do: the squeeze
        # before the grasp forms presses them into its collision shape (up to 2.3 mm into a
        # 31 mm block, so that a client read "nothing held" at the release of a block it had
        # carried to its slot). Each finger moves out by half that, keeping the block's offset.
        fingers = self.positions()[6:]
        self._grasp_fingers = fingers + max(0.0, width_m - float(fingers.sum())) / 2

    def release(self, collide_now: bool = False) -> None:
        """Remove the grasp constraint, if any. The gripper collides with the block again once
        the pads have opened away from it, or at once with collide_now."""
        if self.grasp_constraint is not None:
            pb.removeConstraint(self.grasp_constraint, physicsClientId=self.client)
        self.grasp_constraint = None
        self.grasped_body = None
        if collide_now:
            self._restore_collisions(force=True)

    def _restore_collisions(self, force: bool = False) -> None:
        body = self._uncollided_body
        if body is None:
            return
        if not force and np.any(self.positions()[6:] < self._grasp_fingers + RECOLLIDE_GAP_M):
            return
        for link in self._gripper_links:
            try:
                pb.setCollisionFilterPair(self.body, body, link, -1, 1, physicsClientId=self.client)
            except pb.error:   # the block was removed meanwhile
                break
        self._uncollided_body = None

    # --- state ------------------------------------------------------------------------------
    def positions(self) -> np.ndarray:
        """(8,) joint positions: 6 arm (rad), 2 fingers (m)."""
        states = pb.getJointStates(self.body, self.joints, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def positions_velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """((8,) positions, (8,) velocities) in one query (rad, m; rad/s, m/s). The fingers'
        positions are clipped to their joint range: Bullet lets a squeezed joint stand a few
        micrometres past its limit, and the measured state must be a valid command."""
        states = pb.getJointStates(self.body, self.joints, physicsClientId=self.client)
        q = np.array([s[0] for s in states])
        q[6:] = np.clip(q[6:], 0.0, gripper.FINGER_MAX_M)
        return q, np.array([s[1] for s in states])

    def _stands_at(self, row: np.ndarray) -> bool:
        """Whether the measured arm stands at `row` (8,), stopped: where a trajectory's
        follower waits (sim.trajectory.Following), with the client's own arrival test."""
        q, v = self.positions_velocities()
        return arrived(q, row, velocity=v)

    def velocities(self) -> np.ndarray:
        states = pb.getJointStates(self.body, self.joints, physicsClientId=self.client)
        return np.array([s[1] for s in states])

    def moving(self) -> bool:
        """True while a set-point still travels towards its target or a trajectory is followed."""
        return self._trajectory is not None or bool(np.any(np.abs(self._goal() - self.setpoint) > 1e-9))

    def link_transforms(self) -> list[tuple[str, str, np.ndarray]]:
        """(parent link, child link, 4 x 4 parent_T_child) of every joint of the robot model,
        as it stands now (URDF link frames; the base link's frame is frames.WORLD_T_BASE)."""
        poses = {-1: frames.WORLD_T_BASE}
        out = []
        for parent, child, name in self._tree:
            poses[child] = self.link_pose(child)
            parent_t = poses[parent] if parent in poses else self.link_pose(parent)
            out.append((self._link_names[parent], name, np.linalg.inv(parent_t) @ poses[child]))
        return out

    def link_pose(self, link: int) -> np.ndarray:
        """4x4 world pose of a URDF link frame."""
        ls = pb.getLinkState(self.body, link, computeForwardKinematics=True, physicsClientId=self.client)
        t = np.eye(4)
        t[:3, :3] = np.array(pb.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
        t[:3, 3] = ls[4]
        return t


def _squared_to_pads(rel_orn: Sequence[float]) -> list[float]:
    """The block's orientation in the flange frame, turned about the tool axis (flange z) to
    the nearest orientation whose faces are square to the pads, when it is within
    SQUARE_SNAP_MAX_RAD of one.

    Two flat parallel pads squeezing a block turn it square to them. Bullet does so for large
    misalignments, but a pad arriving at full finger speed at a block a degree or two off
    square kicks it some 5 degrees round, and the two pads then hold it wedged there by
    friction (measured: 0.5 degrees off before the grasp, 5.2 degrees after, for a 31 mm wide
    block). The constraint therefore holds the block squared; it turns into that pose over
    a few steps, the pads no longer colliding with it."""
    r = np.array(pb.getMatrixFromQuaternion(rel_orn)).reshape(3, 3)
    yaw = float(np.arctan2(r[1, 0], r[0, 0]))          # block x axis about the flange z axis
    turn = round(yaw / (np.pi / 2)) * (np.pi / 2) - yaw
    if abs(turn) > SQUARE_SNAP_MAX_RAD:
        return list(rel_orn)
    c, s = np.cos(turn), np.sin(turn)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return list(frames.quaternion_from_rotation(rz @ r))
