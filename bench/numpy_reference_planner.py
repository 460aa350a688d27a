"""Plain-numpy reference implementation of the motion planner of the C++ core (planner.cpp,
differential_kinematics.cpp): the same section-3 plan, closed-loop differential kinematics with
quaternions, Nakamura damping, the null-space joint-limit task, time scaling and output
sampling, written with numpy arrays and Python loops, as the planner was before the
level-finger lean near the base axis and the time-optimal timing with rounded corners (it
keeps the older per-segment time scaling that stops at every segment). It exists to measure what the C++ core
gains (bench/motion_bench.py) and to cross-check its output; the system uses the C++ core.

Frames: UR5 base frame (z down), metres, radians, seconds. Quaternions as (x, y, z, w).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ur5_block_sorter import block_classes, frames, gripper, ur5_motion
from ur5_block_sorter.motion.joint_state import JOINT_NAMES

SEGMENTS = ("up_to_std", "to_circle", "circle", "to_block", "open", "down_to_block", "close",
            "up_from_block", "to_circle_2", "circle_2", "to_slot", "down_to_slot", "release",
            "up_from_slot")
S = {name: i for i, name in enumerate(SEGMENTS)}


@dataclass
class Params:
    """The defaults of ur5_motion.PlannerParams / ClikParams."""
    std_height: float = 0.4
    radius: float = 0.26
    n_circle: int = 40
    near_axis_wrist_radius: float = 0.16
    max_tilt: float = 0.45
    wall_clearance: float = 0.065
    v_joint: float = 3.0
    a_joint: float = 12.0
    v_tcp: float = 1.5
    a_tcp: float = 4.0
    w_tcp: float = 3.0
    finger_speed: float = gripper.FINGER_SPEED_M_S * 0.95
    settle: float = 0.3
    fine_m: float = 0.002
    fine_rad: float = 0.01
    out_joint: float = 0.05
    out_tcp: float = 0.02
    out_dt: float = 0.1
    grasp_above_table: float = 0.012
    release_above_slot: float = 0.005
    tol_m: float = 0.004
    tol_rad: float = 0.03
    kp: float = 300.0
    ko: float = 300.0
    dt: float = 1e-3
    max_joint_step: float = 0.005
    lambda0: float = 0.002
    w_t: float = 0.003
    k0: float = 20.0
    tool: float = gripper.TOOL_LENGTH_M


class PlanningError(RuntimeError):
    pass


# ---- quaternions (x, y, z, w) ----

def qmul(a, b):
    x1, y1, z1, w1 = a
    x2, y2, z2, w2 = b
    return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])


def qconj(q):
    return np.array([-q[0], -q[1], -q[2], q[3]])


def qaxis(axis, angle):
    return np.r_[np.asarray(axis) * math.sin(angle / 2), math.cos(angle / 2)]


def slerp(q0, q1, s):
    c = float(np.dot(q0, q1))
    if c < 0:
        q1, c = -q1, -c
    if c > 1 - 1e-12:
        out = (1 - s) * q0 + s * q1
    else:
        h = math.acos(min(1.0, c))
        out = (math.sin((1 - s) * h) * q0 + math.sin(s * h) * q1) / math.sin(h)
    return out / np.linalg.norm(out)


def rotvec(q):
    q = q / np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    s = np.linalg.norm(q[:3])
    if s < 1e-12:
        return 2 * q[:3]
    return q[:3] * (2 * math.atan2(s, q[3]) / s)


def angle_between(a, b):
    return float(np.linalg.norm(rotvec(qmul(b, qconj(a)))))


def quat_from_matrix(r):
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s])
    i = int(np.argmax([r[0, 0], r[1, 1], r[2, 2]]))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2
    q = np.zeros(4)
    q[i] = 0.25 * s
    q[j] = (r[j, i] + r[i, j]) / s
    q[k] = (r[k, i] + r[i, k]) / s
    q[3] = (r[k, j] - r[j, k]) / s
    return q


# ---- kinematics ----

class Model:
    def __init__(self, model=None):
        model = model or ur5_motion.Ur5Model.course()
        self.a, self.d, self.alpha = np.array(model.a), np.array(model.d), np.array(model.alpha)
        self.q_min, self.q_max = np.array(model.q_min), np.array(model.q_max)

    def flange(self, q):
        """4x4 base -> flange."""
        t = np.eye(4)
        for i in range(6):
            ct, st = math.cos(q[i]), math.sin(q[i])
            ca, sa = math.cos(self.alpha[i]), math.sin(self.alpha[i])
            t = t @ np.array([[ct, -st * ca, st * sa, self.a[i] * ct],
                              [st, ct * ca, -ct * sa, self.a[i] * st],
                              [0, sa, ca, self.d[i]], [0, 0, 0, 1.0]])
        return t

    def tcp(self, q, tool):
        """TCP position, quaternion and 6x6 tool Jacobian (base frame)."""
        t = np.eye(4)
        z = np.empty((6, 3))
        o = np.empty((6, 3))
        for i in range(6):
            z[i], o[i] = t[:3, 2], t[:3, 3]
            ct, st = math.cos(q[i]), math.sin(q[i])
            ca, sa = math.cos(self.alpha[i]), math.sin(self.alpha[i])
            t = t @ np.array([[ct, -st * ca, st * sa, self.a[i] * ct],
                              [st, ct * ca, -ct * sa, self.a[i] * st],
                              [0, sa, ca, self.d[i]], [0, 0, 0, 1.0]])
        p = t[:3, 3] + tool * t[:3, 2]
        jac = np.empty((6, 6))
        jac[:3] = np.cross(z, p - o).T
        jac[3:] = z.T
        return p, quat_from_matrix(t[:3, :3]), jac


def tool_down(yaw):
    return qaxis([0, 0, 1.0], yaw)


def clik_step(model, q, p, quat, jac, pd, qd, twist, prm):
    e_p = pd - p
    diff = qmul(qd, qconj(quat))
    e_o = diff[:3] if diff[3] >= 0 else -diff[:3]
    w = abs(np.linalg.det(jac))
    lam = prm.lambda0 * (1 - w / prm.w_t) ** 2 if w < prm.w_t else 0.0
    v = twist + np.r_[prm.kp * e_p, prm.ko * e_o]
    if lam > 0:
        qd_ = jac.T @ np.linalg.solve(jac @ jac.T + lam * np.eye(6), v)
        proj = np.eye(6) - np.linalg.pinv(jac, rcond=1e-6) @ jac
        qd_ += proj @ (-prm.k0 * q / (6 * (2 * math.pi) ** 2))
    else:
        qd_ = np.linalg.solve(jac, v)
    return qd_, w


def track(model, q0, des_p, des_q, prm):
    qs = [q0]
    q = q0.copy()
    max_p = max_r = 0.0
    n = len(des_p)
    for k in range(n):
        p, quat, jac = model.tcp(q, prm.tool)
        max_p = max(max_p, float(np.linalg.norm(des_p[k] - p)))
        max_r = max(max_r, angle_between(des_q[k], quat))
        if k + 1 == n:
            break
        twist = np.r_[(des_p[k + 1] - des_p[k]) / prm.dt,
                      rotvec(qmul(des_q[k + 1], qconj(des_q[k]))) / prm.dt]
        qdot, _ = clik_step(model, q, p, quat, jac, des_p[k], des_q[k], twist, prm)
        move = prm.dt * np.abs(qdot).max()
        if move <= prm.max_joint_step:
            q = q + prm.dt * qdot
        else:
            m = min(200, math.ceil(move / prm.max_joint_step))
            h = prm.dt / m
            q = q + h * qdot
            for j in range(1, m):
                f = j / m
                pd = des_p[k] + f * (des_p[k + 1] - des_p[k])
                qd = slerp(des_q[k], des_q[k + 1], f)
                p, quat, jac = model.tcp(q, prm.tool)
                qdot, _ = clik_step(model, q, p, quat, jac, pd, qd, twist, prm)
                q = q + h * qdot
        qs.append(q)
    return qs, max_p, max_r


# ---- the planner ----

@dataclass
class Orient:
    yaw: float = 0.0
    tilt: float = 0.0
    axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0]))

    def quat(self):
        return qmul(qaxis(self.axis, self.tilt), tool_down(self.yaw))


STRIP_LEVELS = 6


def with_strip_lean(o, level, max_tilt):
    """o leaned further for strip level `level` (see planner.cpp: none; flange y by 0.2, 0.35 rad;
    base -x by 0.15, 0.3, 0.45 rad), the flange moving towards world +y."""
    if level == 0:
        return o
    if level <= 2:
        a = np.array([-math.sin(o.yaw), math.cos(o.yaw), 0.0])
        if abs(a[0]) < 0.3:
            raise PlanningError("unreachable: leaning about flange y would not clear the strip")
        if a[0] > 0:
            a = -a
        tilt = 0.2 if level == 1 else 0.35
    else:
        a, tilt = np.array([-1.0, 0, 0]), 0.15 * (level - 2)
    q = qmul(qaxis(a, tilt), qaxis(o.axis, o.tilt))
    if q[3] < 0:
        q = -q
    s = np.linalg.norm(q[:3])
    angle = 2 * math.atan2(s, q[3])
    axis = q[:3] / s if s > 1e-12 else np.array([1.0, 0, 0])
    if angle > max_tilt + 1e-9:
        raise PlanningError("unreachable: the tool would lean more than max_tilt")
    return Orient(o.yaw, angle, axis)


def blend(a, b, s):
    return Orient(a.yaw + s * (b.yaw - a.yaw), a.tilt + s * (b.tilt - a.tilt),
                  b.axis if b.tilt != 0 else a.axis)


def wrap(a):
    return math.remainder(a, 2 * math.pi)


class Planner:
    def __init__(self, model=None, prm: Params | None = None):
        self.model = Model(model)
        self.d6 = float(self.model.d[5])
        self.prm = prm or Params()
        z = self.prm.std_height + self.prm.tool
        k = np.arange(self.prm.n_circle) * 2 * math.pi / self.prm.n_circle
        self.circle = np.c_[self.prm.radius * np.cos(k), self.prm.radius * np.sin(k), np.full(len(k), z)]

    # fine path: lists of q, fingers, desired p, desired quat, dt, segment
    def plan(self, q_start, fingers_start, block_p, block_yaw, class_name):
        self.Q, self.F, self.P, self.R, self.DT, self.SEG = [], [], [], [], [], []
        p0, quat0, _ = self.model.tcp(np.asarray(q_start, float), self.prm.tool)
        self.push(np.asarray(q_start, float), np.asarray(fingers_start, float), p0, quat0, 0.0, 0)
        self.homed = False
        return self._plan(block_p, block_yaw, class_name)

    def go_home(self):
        """Joint-space move to HOME_Q (see planner.cpp goHome); False if not possible."""
        if self.homed:
            return False
        self.homed = True
        self.truncate(1)
        q0, q1 = self.Q[0], np.array(block_classes.world.HOME_Q_RAD)
        n = max(1, math.ceil(float(np.abs(q1 - q0).max()) / self.prm.max_joint_step))
        table_z = frames.world_to_base(np.array([0.5, 0.35, block_classes.world.TABLE_TOP_Z_M]))[2]
        poses = []
        for i in range(1, n + 1):
            qi = q0 + (q1 - q0) * (i / n)
            p, quat, _ = self.model.tcp(qi, self.prm.tool)
            poses.append((qi, p, quat))
            if p[2] > table_z - 0.05:
                return False
        for qi, p, quat in poses:
            self.push(qi, self.F[-1], p, quat, 0.0, 0)
        for i, h in enumerate(self.time_scale(0, len(self.Q) - 1)):
            self.DT[1 + i] = h
        return True

    def _plan(self, block_p, block_yaw, class_name):
        prm = self.prm
        self.block_p = block_p
        cls = block_classes.block_class(class_name)
        p0, quat0, _ = self.model.tcp(self.Q[-1], prm.tool)
        table_base_z = frames.world_to_base(np.array([0.5, 0.35, block_classes.world.TABLE_TOP_Z_M]))[2]
        grasp = np.array([block_p[0], block_p[1], min(block_p[2], table_base_z - prm.grasp_above_table)])
        sx, sy, sz = cls.slot_position_m()
        release = frames.world_to_base(np.array([sx, sy, sz + prm.release_above_slot]))
        zt = prm.std_height + prm.tool
        brick_std = np.array([grasp[0], grasp[1], zt])
        slot_std = np.array([release[0], release[1], zt])
        start_std = np.array([p0[0], p0[1], zt])
        r0 = _matrix(quat0)
        yaw0 = math.atan2(r0[1, 0], r0[0, 0])
        w = cls.width_m
        open_, closed = gripper.finger_position_open(w), gripper.finger_position_closed(w)
        so = self.lean(start_std, prm.near_axis_wrist_radius)
        so.yaw = yaw0
        goal = so.quat()
        n = max(1, math.ceil(max(np.linalg.norm(start_std - p0) / prm.fine_m, angle_between(quat0, goal) / prm.fine_rad)))
        ps = [p0] + [p0 + (i / n) * (start_std - p0) for i in range(1, n + 1)]
        qs = [quat0] + [slerp(quat0, goal, i / n) for i in range(1, n + 1)]
        try:
            self.track_append(ps, qs, [0] * (n + 1), "up to the travel height")
        except PlanningError:
            if not self.go_home():
                raise
            return self._plan(block_p, block_yaw, class_name)
        mark = len(self.Q)
        radii = [prm.near_axis_wrist_radius]
        r_block = math.hypot(grasp[0], grasp[1])
        for extra in (0.20, 0.23, 0.26):
            if extra > radii[-1] and extra > r_block:
                radii.append(extra)
        levels = STRIP_LEVELS
        n_attempts = len(radii) * levels
        reason = ""
        attempt = 0
        while attempt < n_attempts:
            wrist_r, strip_level = radii[attempt // levels], attempt % levels
            self.truncate(mark)
            try:
                self.pick_and_place(start_std, so, brick_std, grasp, slot_std, release, open_, closed,
                                    wrist_r, strip_level, block_yaw, cls)
                gripper_ok = self.gripper_clear(mark)
                if gripper_ok and self.wall_clear(mark):
                    reason = ""
                    break
                strip_may_help = not gripper_ok
                failure = ("unreachable: the forearm would come too close to the back wall" if gripper_ok
                           else "unreachable: the gripper would hit the strip or the back wall")
            except PlanningError as exc:
                failure = str(exc)
                strip_may_help = strip_level > 0
            if strip_level == 0 or not reason:
                reason = failure
            if not strip_may_help:
                attempt = (attempt // levels) * levels + levels - 1
            attempt += 1
        if reason:
            raise PlanningError(reason)
        return self.output()

    def pick_and_place(self, start_std, so, brick_std, grasp, slot_std, release, open_, closed,
                       wrist_r, strip_level, block_yaw, cls):
        def at_block(yaw):
            o = self.lean(brick_std, wrist_r)
            o.yaw = yaw
            return with_strip_lean(o, strip_level, self.prm.max_tilt)
        def over_strip(yaw):
            block_world = frames.base_to_world(np.asarray(self.block_p, float))
            ext = ((2 * (gripper.FINGER_MAX_M + 0.008) + 0.01) / 2 * abs(math.cos(yaw))
                   + 0.025 * abs(math.sin(yaw)))
            strip_front = block_classes.world.STRIP_CENTRE_M[1] + block_classes.world.STRIP_SIZE_M[1] / 2
            return block_world[1] - ext < strip_front + 0.003
        # a square with a sloped top is grasped across its slope only (grasp symmetry pi)
        grasp_sym = math.pi if cls.top != "STUDS" else cls.yaw_symmetry_rad
        go = self.transfer(start_std, so, brick_std, block_yaw, (1, 2, 3), "the block", cls, at_block, over_strip,
                           sym=grasp_sym)
        g = np.array([grasp[0], grasp[1], min(grasp[2], self.grasp_z_limit(go, open_))])
        if g[2] < self.block_p[2] - cls.height_m / 2 + 0.004:
            raise PlanningError("unreachable: leaning this far, the pads would pass above the block")
        self.gripper(open_, S["open"])
        self.line(brick_std, g, go, S["down_to_block"])
        self.gripper(closed, S["close"])
        self.line(g, brick_std, go, S["up_from_block"])

        def at_slot(yaw):
            c, s_ = math.cos(yaw - go.yaw), math.sin(yaw - go.yaw)
            axis = np.array([c * go.axis[0] - s_ * go.axis[1], s_ * go.axis[0] + c * go.axis[1], go.axis[2]])
            return Orient(yaw, go.tilt, axis)
        # A square block is released with its fingers across the strip when, opened along it,
        # they would come within 15 mm of a 2-unit block in the next slot (1/11 m away).
        room = 1.0 / len(block_classes.CLASS_NAMES) - (block_classes.UNIT_XY_M - block_classes.SIDE_GAP_M) - 0.015

        def reaches_neighbours(yaw):
            along_strip = abs(math.sin(yaw)) > abs(math.cos(yaw))
            return cls.nx == cls.ny and along_strip and open_ + gripper.PAD_THICKNESS_M > room
        ro = self.transfer(brick_std, go, slot_std, -block_classes.SLOT_YAW_RAD, (8, 9, 10), "the slot", cls, at_slot,
                           reaches_neighbours)
        offset = np.asarray(self.block_p, float) - g
        held = _matrix(ro.quat()) @ (_matrix(go.quat()).T @ offset)
        rel = release - held
        self.line(slot_std, rel, ro, S["down_to_slot"])
        self.gripper(open_, S["release"])
        self.line(rel, slot_std, ro, S["up_from_slot"])

    def gripper_clear(self, start):
        m = 0.003
        hx, hy, hz = 0.025, (2 * (gripper.FINGER_MAX_M + 0.008) + 0.01) / 2, 0.03
        z_pad = self.prm.tool + gripper.PAD_HEIGHT_M / 2
        sy0 = block_classes.world.STRIP_CENTRE_M[1] - block_classes.world.STRIP_SIZE_M[1] / 2
        sy1 = block_classes.world.STRIP_CENTRE_M[1] + block_classes.world.STRIP_SIZE_M[1] / 2
        for k in range(start, len(self.Q)):
            t = frames.WORLD_T_BASE @ self.model.flange(self.Q[k])
            f = max(self.F[k]) + gripper.PAD_THICKNESS_M
            pts = np.array([[sx * hx, sy * hy, z] for z in (0.0, hz) for sx in (1, -1) for sy in (1, -1)]
                           + [[sx * gripper.PAD_WIDTH_M / 2, sy * f, z_pad] for sx in (1, -1) for sy in (1, -1)])
            w = pts @ t[:3, :3].T + t[:3, 3]
            in_strip = ((w[:, 0] > -m) & (w[:, 0] < 1 + m) & (w[:, 1] > sy0 - m) & (w[:, 1] < sy1 + m)
                        & (w[:, 2] < block_classes.world.STRIP_TOP_Z_M + m))
            if in_strip.any() or (w[:, 1] < block_classes.world.BACK_WALL_Y_M + m).any():
                return False
        return True

    def truncate(self, n):
        for lst in (self.Q, self.F, self.P, self.R, self.DT, self.SEG):
            del lst[n:]

    def forearm_max_base_y(self, q):
        t = np.eye(4)
        y = -math.inf
        for i in range(3):
            ct, st = math.cos(q[i]), math.sin(q[i])
            ca, sa = math.cos(self.model.alpha[i]), math.sin(self.model.alpha[i])
            t = t @ np.array([[ct, -st * ca, st * sa, self.model.a[i] * ct],
                              [st, ct * ca, -ct * sa, self.model.a[i] * st],
                              [0, sa, ca, self.model.d[i]], [0, 0, 0, 1.0]])
            if i >= 1:
                y = max(y, t[1, 3])
        return y

    def wall_clear(self, start):
        wall_base_y = frames.world_to_base(np.array([0.5, block_classes.world.BACK_WALL_Y_M, 1.0]))[1]
        worst = max(self.forearm_max_base_y(q) for q in self.Q[start:])
        return worst <= wall_base_y - self.prm.wall_clearance

    def grasp_z_limit(self, o, finger_open):
        r = _matrix(o.quat())
        drop = ((finger_open + gripper.PAD_THICKNESS_M) * abs(r[2, 1]) + gripper.PAD_WIDTH_M / 2 * abs(r[2, 0])
                + gripper.PAD_HEIGHT_M / 2 * abs(r[2, 2]))
        table_z = frames.world_to_base(np.array([0.5, 0.35, block_classes.world.TABLE_TOP_Z_M]))[2]
        return table_z - max(self.prm.grasp_above_table, drop + 0.002)

    def push(self, q, f, p, quat, dt, seg):
        self.Q.append(q), self.F.append(f), self.P.append(p), self.R.append(quat)
        self.DT.append(dt), self.SEG.append(seg)

    def lean(self, p, wrist_r):
        o = Orient()
        r = math.hypot(p[0], p[1])
        if r >= wrist_r:
            return o
        radial = np.array([p[0] / r, p[1] / r, 0.0]) if r > 1e-9 else np.array([1.0, 0, 0])
        o.axis = np.cross(radial, [0, 0, 1.0])
        o.tilt = min(self.prm.max_tilt, math.asin(min(1.0, (wrist_r - r) / (self.d6 + self.prm.tool))))
        return o

    def fine_count(self, length, a, b):
        turn = abs(b.yaw - a.yaw) + abs(b.tilt - a.tilt)
        return math.ceil(max(length / self.prm.fine_m, turn / self.prm.fine_rad))

    def line_samples(self, ps, qs, labels, label, a, b, oa, ob):
        n = self.fine_count(np.linalg.norm(b - a), oa, ob)
        for i in range(1, n + 1):
            s = i / n
            ps.append(a + s * (b - a))
            qs.append(blend(oa, ob, s).quat())
            labels.append(label)

    def arc_samples(self, ps, qs, labels, label, phi_a, dphi, oa, ob):
        n = self.fine_count(abs(dphi) * self.prm.radius, oa, ob)
        z = self.prm.std_height + self.prm.tool
        for i in range(1, n + 1):
            s = i / n
            phi = phi_a + s * dphi
            ps.append(np.array([self.prm.radius * math.cos(phi), self.prm.radius * math.sin(phi), z]))
            qs.append(blend(oa, ob, s).quat())
            labels.append(label)

    def line(self, a, b, o, seg):
        ps, qs, labels = [self.P[-1]], [self.R[-1]], [seg]
        self.line_samples(ps, qs, labels, seg, a, b, o, o)
        self.track_append(ps, qs, labels, SEGMENTS[seg])

    def gripper(self, target, seg):
        f0 = self.F[-1][0]
        travel = abs(target - f0)
        n = max(1, math.ceil(travel / 0.002))
        h = travel / self.prm.finger_speed / n
        for i in range(1, n + 1):
            f = f0 + (target - f0) * i / n
            self.push(self.Q[-1], np.array([f, f]), self.P[-1], self.R[-1], max(h, 1e-3), seg)
        ns = max(1, math.ceil(self.prm.settle / 0.05))
        for _ in range(ns):
            self.push(self.Q[-1], self.F[-1], self.P[-1], self.R[-1], self.prm.settle / ns, seg)

    def track_append(self, ps, qs, labels, what, allow_limit_failure=False):
        if len(ps) < 2:
            return True
        out, max_p, max_r = track(self.model, self.Q[-1], ps, qs, self.prm)
        if max_p > self.prm.tol_m or max_r > self.prm.tol_rad:
            raise PlanningError(f"unreachable: the tool cannot follow the path {what} ({max_p * 1000:.1f} mm)")
        for q in out[1:]:
            if np.any(q < self.model.q_min) or np.any(q > self.model.q_max):
                if allow_limit_failure:
                    return False
                raise PlanningError(f"unreachable within the joint limits: the path {what}")
        first = len(self.Q) - 1
        for k in range(1, len(out)):
            self.push(out[k], self.F[-1], ps[k], qs[k], 0.0, labels[k])
        a = first
        while a + 1 < len(self.Q):
            b = a + 1
            while b + 1 < len(self.Q) and self.SEG[b + 1] == self.SEG[a + 1]:
                b += 1
            for i, h in enumerate(self.time_scale(a, b)):
                self.DT[a + 1 + i] = h
            a = b
        return True

    def time_scale(self, first, last):
        prm = self.prm
        n = last - first
        hv, acc = np.empty(n), np.empty(n)
        for i in range(n):
            a, b = first + i, first + i + 1
            dq = float(np.abs(self.Q[b] - self.Q[a]).max())
            dp = float(np.linalg.norm(self.P[b] - self.P[a]))
            dth = angle_between(self.R[a], self.R[b])
            hv[i] = max(dq / prm.v_joint, dp / prm.v_tcp, dth / prm.w_tcp, 1e-9)
            acc[i] = min(prm.a_joint / dq if dq > 0 else 1e12, prm.a_tcp / dp if dp > 0 else 1e12)
            if dq == 0 and dp == 0:
                acc[i] = 1e12
        u = np.zeros(n + 1)
        for i in range(1, n):
            u[i] = min(1 / hv[i - 1], 1 / hv[i])
        for i in range(n):
            u[i + 1] = min(u[i + 1], math.sqrt(u[i] ** 2 + 2 * acc[i]))
        for i in range(n - 1, -1, -1):
            u[i] = min(u[i], math.sqrt(u[i + 1] ** 2 + 2 * acc[i]))
        h = []
        for i in range(n):
            s = u[i] + u[i + 1]
            h.append(max(2 / s if s > 0 else math.sqrt(4 / acc[i]), hv[i]))
        return h

    def predicted_pan_change(self, a, b, dphi):
        q1 = self.Q[-1][0]
        z1 = np.array([math.sin(q1), -math.cos(q1)])
        off = float(a[:2] @ z1)

        def beta(p):
            return math.asin(max(-1.0, min(1.0, off / max(math.hypot(p[0], p[1]), 1e-6))))
        return dphi + beta(b) - beta(a)

    def nearest(self, p):
        return int(np.argmin(np.sum((self.circle[:, :2] - p[:2]) ** 2, axis=1)))

    def transfer(self, a, oa, b, yaw_target, segs, goal, cls, final_orient, avoid=None, sym=None):
        n = self.prm.n_circle
        ka, kb = self.nearest(a), self.nearest(b)
        phi_a = 2 * math.pi * ka / n

        def pan_change(steps):
            d_arc = 2 * math.pi * steps / n
            dphi = wrap(phi_a - math.atan2(a[1], a[0])) + d_arc + wrap(math.atan2(b[1], b[0]) - (phi_a + d_arc))
            return self.predicted_pan_change(a, b, dphi)

        def pan_inside(d):
            q1 = self.Q[-1][0] + d
            return self.model.q_min[0] + 0.3 < q1 < self.model.q_max[0] - 0.3

        d = ((kb - ka) % n + n) % n
        steps = d - n if d > n // 2 else d
        dq1 = pan_change(steps)
        directions = [steps]
        if steps != 0:
            other = steps - n if steps > 0 else steps + n
            if not pan_inside(dq1) and pan_inside(pan_change(other)):
                directions.insert(0, other)
            else:
                directions.append(other)
        reach = self.d6 + self.prm.tool

        def towards_wall(yaw):
            z_tool = _matrix(final_orient(yaw).quat())[:, 2]
            return -reach * z_tool[1] > 1e-6
        for di, steps in enumerate(directions):
            dq1 = pan_change(steps)
            last_dir = di + 1 == len(directions)
            d_arc = 2 * math.pi * steps / n
            l_in = float(np.linalg.norm(self.circle[ka] - a))
            l_out = float(np.linalg.norm(b - self.circle[kb]))
            l_arc = abs(d_arc) * self.prm.radius
            length = max(l_in + l_arc + l_out, 1e-9)
            sym = cls.yaw_symmetry_rad if sym is None else sym
            q6 = self.Q[-1][5]
            base = oa.yaw + wrap(yaw_target - oa.yaw)
            cands = []
            for k in range(-8, 9):
                y = base + k * sym
                turn = (y - oa.yaw) - dq1
                inside = self.model.q_min[5] + 0.3 < q6 + turn < self.model.q_max[5] - 0.3
                cands.append((not inside, bool(avoid(y)) if avoid else False, towards_wall(y), abs(turn), y))
            cands.sort(key=lambda c: (c[0], c[1], c[2], c[3]))
            for t in range(3):
                ob = final_orient(cands[t][4])
                o1 = Orient(oa.yaw + (ob.yaw - oa.yaw) * l_in / length, 0.0, oa.axis)
                o2 = Orient(oa.yaw + (ob.yaw - oa.yaw) * (l_in + l_arc) / length, 0.0, ob.axis)
                ps, qs, labels = [self.P[-1]], [self.R[-1]], [segs[0]]
                self.line_samples(ps, qs, labels, segs[0], a, self.circle[ka], oa, o1)
                self.arc_samples(ps, qs, labels, segs[1], phi_a, d_arc, o1, o2)
                self.line_samples(ps, qs, labels, segs[2], self.circle[kb], b, o2, ob)
                if self.track_append(ps, qs, labels, "to above " + goal, not (last_dir and t == 2)):
                    return ob
        raise PlanningError("unreachable within the joint limits: no wrist turn reaches above " + goal)

    def output(self):
        prm = self.prm
        n = len(self.Q)
        keep = [0]
        t_since = 0.0
        for j in range(1, n):
            last = keep[-1]
            t_since += self.DT[j]
            too_far = (np.abs(self.Q[j] - self.Q[last]).max() > prm.out_joint
                       or np.linalg.norm(self.P[j] - self.P[last]) > prm.out_tcp
                       or t_since > prm.out_dt + 1e-12)
            if too_far and j - 1 > last:
                keep.append(j - 1)
                t_since = self.DT[j]
            if (j + 1 == n or self.SEG[j + 1] != self.SEG[j]) and keep[-1] != j:
                keep.append(j)
                t_since = 0.0
        t_abs = np.cumsum(self.DT)
        positions = np.array([np.r_[self.Q[j], self.F[j]] for j in keep])
        names = list(JOINT_NAMES)
        return names, positions, t_abs[keep]


def _matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
