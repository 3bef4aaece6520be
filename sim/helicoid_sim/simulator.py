"""The closed loop: MuJoCo hexapod <-> helicoid node.

Every physics step (1 ms):

1. ``mj_step1`` (kinematics, collisions, bias forces at the current state);
2. ground truth contacts of the six sphere feet with the terrain (MuJoCo contact point,
   terrain normal, the terrain's friction coefficient), expressed in the body frame; a
   foot is in stance when the gait schedules it so *and* it touches;
3. the body controller: desired wrench = gravity compensation + spring-damper on body
   position and orientation towards the reference (standing pose or walking reference),
   as the force and moment about the body origin the contact forces must exert, body
   frame;
4. publish ``ContactState`` (sequence k) on iceoryx2; with load-transfer ramps or torque
   limits on, ``ContactStateV2`` instead: per stance foot the gait's normal-force range
   (``ramp_s``) and the leg (its Jacobian J at the contact point, body frame, foot velocity
   = J qdot, and the motors' torque limits from the model minus the bias torque the
   simulator adds);
5. the forces: lockstep waits for the answer to sequence k (or a timeout); real time takes
   the newest answer that has arrived;
6. stance legs: tau = -J^T F_world + (leg gravity and Coriolis terms), J the foot Jacobian at
   the MuJoCo contact point; swing legs: joint PD along the swing trajectory (+ the same
   bias terms); no joint PD on stance legs;
7. ``mj_step2``; MuJoCo's contact forces of that step are compared with the commanded ones;
8. with a ``ClockOut``: the new simulated time on ROS 2 ``/clock`` (also once before the
   first step, and with every warm-up state), for a node with ``use_sim_time``: its input
   timeout, hold and ramp then run on the simulated time, and its stamps are it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import List, Optional, Sequence

import mujoco
import numpy as np

from . import model as M
from .gait import GaitScheduler
from .transport import Answer, ClockOut, ContactStateOut, ForcesIn, clock_ns, set_timer_slack

G = 9.81
N_LEGS = len(M.LEGS)
INITIAL_PENETRATION = 0.0009  # m
#: the normal row's contact damping, 1/s (SimOptions.normal_damping)
DEFAULT_NORMAL_DAMPING = 105.0
#: a motor counts as saturated when |its actuator force| >= its limit - this (N m)
SATURATION_EPS = 1e-3


@dataclass
class Push:
    """An external force on the body (world frame, N), ramped in and out."""

    force: tuple
    start: float
    duration: float
    ramp: float = 0.3

    def at(self, t: float) -> np.ndarray:
        f = np.asarray(self.force, dtype=float)
        if t < self.start or t > self.start + self.duration:
            return np.zeros(3)
        a = min(1.0, (t - self.start) / self.ramp, (self.start + self.duration - t) / self.ramp)
        return f * max(a, 0.0)


@dataclass
class BodyGains:
    """Spring-damper of the body controller (N/m, N s/m, N m/rad, N m s/rad)."""

    kp: float = 1500.0
    kd: float = 120.0
    kr: float = 40.0
    kw: float = 2.0


@dataclass
class SimOptions:
    mode: str = "lockstep"  # or "realtime"
    lockstep_timeout_s: float = 0.5
    lockstep_refresh_s: float = 0.02  # republish the state (new sequence) when no answer yet
    max_consecutive_timeouts: int = 50
    realtime_max_lag: int = 5  # real time: an answer older than this many steps is a miss
    realtime_factor: float = 1.0  # real time: simulated seconds per wall-clock second
    mu_override: bool = True  # send the terrain's true friction coefficient per contact
    swing_kp: float = 20.0
    swing_kd: float = 0.4
    gains: BodyGains = field(default_factory=BodyGains)
    warmup_timeout_s: float = 30.0
    fall_tilt_deg: float = 45.0
    fall_height_frac: float = 0.5
    impratio: float = 10.0  # MuJoCo contact settings (see model.mjcf)
    noslip_iterations: int = 10
    # MuJoCo contact damping b, 1/s (see model.mjcf): 1/timestep stops the creep of rolling
    # stance feet; None = MuJoCo's default solref (0.02, 1)
    contact_damping: Optional[float] = 1000.0
    # the normal row's own damping b_n, 1/s (model.mjcf): 105 /s (MuJoCo's default
    # 2 / (dmax timeconst)) lets a landing foot's impact spread over a few steps while the
    # friction rows keep contact_damping; None = contact_damping on every row
    normal_damping: Optional[float] = DEFAULT_NORMAL_DAMPING
    # load transfer: the gait's per-tick normal-force ramps over this window (s) before
    # lift-off and after touchdown (gait.GaitScheduler.normal_range); 0: off (no range sent)
    ramp_s: float = 0.0
    # the node's configured normal-force range per contact (N; the runner reads it from the
    # node's config): the ramps run from / to these
    normal_min: Sequence[float] = (2.0,) * 6
    normal_max: Sequence[float] = (150.0,) * 6
    # send each stance leg's Jacobian and joint-torque limits (payload v2 ``has_leg``)
    torque_limits: bool = False
    # torque kept free below each motor's limit besides the bias torque, N m: the
    # allocation's limit is tau_limit - |bias| - headroom
    torque_headroom: float = 0.02
    # landing feet (the last quarter of a swing) held at a world-fixed point horizontally,
    # with the body's actual twist fed forward: they touch down at rest relative to the
    # ground; False: the gait's body-frame target, which assumes the reference twist
    land_at_rest: bool = True
    # payload version: 0 = auto (2 when ramps or torque limits are on, else 1), 1 or 2
    payload_version: int = 0

    def version(self) -> int:
        if self.payload_version:
            return self.payload_version
        return 2 if (self.ramp_s > 0.0 or self.torque_limits) else 1


def _quat_to_mat(q) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return m.reshape(3, 3)


def _rot_vec(R: np.ndarray) -> np.ndarray:
    """Axis * angle of a rotation matrix."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.reshape(-1))
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


def _cross(a, b) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _rotx(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rotz(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


class Recorder:
    """Per-step arrays, preallocated."""

    def __init__(self, n_steps: int):
        n, L = n_steps, N_LEGS
        self.k = 0
        self.t = np.zeros(n)
        self.pos_err = np.zeros((n, 3))
        self.ori_err = np.zeros(n)
        self.body_pos = np.zeros((n, 3))
        self.stance = np.zeros((n, L), bool)  # sent as in contact
        self.scheduled = np.zeros((n, L), bool)
        self.f_cmd = np.zeros((n, L, 3))  # applied command, body frame
        self.f_real = np.zeros((n, L, 3))  # MuJoCo contact force on the foot, body frame
        self.real_ok = np.zeros((n, L), bool)  # stance foot touching during the step
        self.normal_cmd = np.zeros((n, L))
        self.normal_real = np.zeros((n, L))
        self.util_cmd = np.zeros((n, L))
        self.util_real = np.zeros((n, L))
        self.mu = np.zeros((n, L))
        self.slip_speed = np.zeros((n, L))
        self.residual_f = np.zeros((n, 3))
        self.residual_t = np.zeros((n, 3))
        self.wrench_f = np.zeros((n, 3))
        self.status = np.zeros(n, np.int16)
        self.lag = np.zeros(n, np.int32)
        self.wait_s = np.zeros(n)
        self.missed = np.zeros(n, bool)
        self.overrun = np.zeros(n, bool)
        self.act_force = np.zeros((n, L, 3))  # MuJoCo's actuator forces, N m
        self.saturated = np.zeros((n, L), bool)  # a motor of the leg at its limit
        self.tau_util = np.zeros((n, L))  # stance: max_k |(-J^T F)_k + b_k| / limit_k, commanded
        self.range_max = np.full((n, L), np.nan)  # normal_max sent (nan: none)
        self.clock_ns = np.zeros(n, np.int64)  # the simulated time of the state, ns (/clock)
        self.stamp_ns = np.full(n, -1, np.int64)  # the applied answer's ROS stamp (-1: none)

    def trim(self) -> "Recorder":
        k = self.k
        for name, v in list(vars(self).items()):
            if isinstance(v, np.ndarray):
                setattr(self, name, v[:k])
        return self


class Simulator:
    """One scenario on one node connection."""

    def __init__(self, scenario, out: ContactStateOut, forces_in: ForcesIn,
                 options: Optional[SimOptions] = None, seq_start: int = 0,
                 clock: Optional[ClockOut] = None):
        self.sc = scenario
        self.opt = options or SimOptions()
        self.out = out
        self.fin = forces_in
        self.clock = clock
        self.seq = seq_start
        self.m = mujoco.MjModel.from_xml_string(M.mjcf(scenario.terrain, impratio=self.opt.impratio,
                                                        noslip_iterations=self.opt.noslip_iterations,
                                                        contact_damping=self.opt.contact_damping,
                                                        normal_damping=self.opt.normal_damping,
                                                        payload_kg=getattr(scenario, "payload_kg", 0.0)))
        self.d = mujoco.MjData(self.m)
        m = self.m
        self.base = m.body("base").id
        self.foot_body = np.array([m.body(f"{l}_foot").id for l in M.LEGS])
        self.foot_geom = np.array([m.geom(f"{l}_foot").id for l in M.LEGS])
        self.geom_to_leg = {int(g): i for i, g in enumerate(self.foot_geom)}
        self.terrain_geoms = set(int(i) for i in range(m.ngeom) if m.geom_group[i] == 0)
        self.robot_geoms = set(int(i) for i in range(m.ngeom) if m.geom_group[i] == 1)
        self.dofs = []  # per leg: dof addresses (yaw, pitch, knee)
        self.qadr = []
        for l in M.LEGS:
            js = [m.joint(f"{l}_{j}") for j in ("yaw", "pitch", "knee")]
            self.dofs.append(np.array([m.jnt_dofadr[j.id] for j in js]))
            self.qadr.append(np.array([m.jnt_qposadr[j.id] for j in js]))
        self.act = [np.array([m.actuator(f"{l}_{j}").id for j in ("yaw", "pitch", "knee")]) for l in M.LEGS]
        self.mass = float(np.sum(m.body_mass))
        lim = M.actuator_torque_limits(m)
        if not (np.all(m.actuator_gear[:, 0] == 1.0) and np.all(m.actuator_gainprm[:, 0] == 1.0)):
            raise ValueError("the simulator writes joint torques as controls: gear and gain must be 1")
        self.torque_limit = np.array([lim[a] for a in self.act])  # (legs, 3) N m, from the model
        scale = float(getattr(scenario, "stance_scale", 1.0))
        self.feet = {l: (M.NOMINAL_FEET[l][0] * scale, M.NOMINAL_FEET[l][1] * scale) for l in M.LEGS}
        self.nominal = {l: np.array([x, y, -M.STAND_HEIGHT + M.FOOT_RADIUS]) for l, (x, y) in self.feet.items()}
        self._J = np.zeros((N_LEGS, 3, 3))  # stance legs: J at the contact point, body frame
        self._land_world: List[Optional[np.ndarray]] = [None] * N_LEGS  # landing target, world
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._place()
        self.gait = GaitScheduler(scenario.gait, scenario.period, scenario.step_height,
                                  start_time=scenario.gait_start, nominal=self.nominal,
                                  ramp_s=self.opt.ramp_s)
        self.last = Answer.zeros(N_LEGS)

    # ---------------------------------------------------------------- set-up
    def _place(self) -> None:
        """Body at standing height along the terrain normal, parallel to the terrain (plus
        the scenario's yaw), feet in the ground by MuJoCo's static penetration under the
        nominal load (measured 0.94 mm at 7.2 N), so that the first step starts near equilibrium."""
        m, d, sc = self.m, self.d, self.sc
        R0 = _rotx(sc.terrain.slope_deg) @ _rotz(sc.yaw_deg)
        n = sc.terrain.normal
        x, y = sc.start_xy
        p_ground = np.array([x, y, y * math.tan(math.radians(sc.terrain.slope_deg))])
        p0 = p_ground + n * M.STAND_HEIGHT
        d.qpos[0:3] = p0
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, R0.reshape(-1))
        d.qpos[3:7] = q
        mujoco.mj_forward(m, d)
        geomgroup = np.array([1, 0, 0, 0, 0, 0], np.uint8)
        gid = np.zeros(1, np.int32)
        for i, l in enumerate(M.LEGS):
            x, y = self.feet[l]
            start = p0 + R0 @ np.array([x, y, 0.0])
            dist = mujoco.mj_ray(m, d, start, -n, geomgroup, 1, -1, gid)
            depth = dist if dist >= 0 else M.STAND_HEIGHT
            # the static penetration grows with the load (heavy scenarios)
            pen = INITIAL_PENETRATION * self.mass / M.TOTAL_MASS
            centre_world = start - n * (depth - M.FOOT_RADIUS + pen)
            centre_body = R0.T @ (centre_world - p0)
            d.qpos[self.qadr[i]] = M.leg_ik(l, centre_body)
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        self.R_ref = R0
        self.p0 = p0.copy()
        self.height_axis = n

    # ---------------------------------------------------------------- sensing
    def _contacts(self):
        """Per leg: (contact point world, terrain normal world (into the foot), mu, list of
        (contact index, sign)) for feet touching the terrain; also whether any non-foot
        robot geom touches the terrain."""
        d = self.d
        per = [None] * N_LEGS
        lists: List[list] = [[] for _ in range(N_LEGS)]
        body_hit = False
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            if g1 in self.geom_to_leg and g2 in self.terrain_geoms:
                leg, sign = self.geom_to_leg[g1], -1.0  # normal points geom1 -> geom2: into ground
            elif g2 in self.geom_to_leg and g1 in self.terrain_geoms:
                leg, sign = self.geom_to_leg[g2], 1.0
            else:
                if (g1 in self.robot_geoms and g2 in self.terrain_geoms) or (g2 in self.robot_geoms and g1 in self.terrain_geoms):
                    body_hit = True
                continue
            lists[leg].append((c, sign))
            if per[leg] is None or con.dist < per[leg][3]:
                n = sign * np.array(con.frame[0:3])
                per[leg] = (np.array(con.pos), n, float(con.friction[0]), float(con.dist))
        return per, lists, body_hit

    def _foot_force(self, lists) -> np.ndarray:
        """MuJoCo's contact force on each foot (world frame) of the step just taken."""
        f6 = np.zeros(6)
        F = np.zeros((N_LEGS, 3))
        for leg in range(N_LEGS):
            for c, sign in lists[leg]:
                mujoco.mj_contactForce(self.m, self.d, c, f6)
                frame = np.array(self.d.contact[c].frame).reshape(3, 3)
                # the force of geom1 on geom2 in the contact frame; on the foot:
                F[leg] += sign * (frame.T @ f6[:3])
        return F

    # ---------------------------------------------------------------- run
    def warmup(self) -> float:
        """Publishes the initial state until the node answers it (DDS discovery); returns
        the seconds it took. Physics does not advance."""
        t0 = time.monotonic()
        mujoco.mj_step1(self.m, self.d)
        while time.monotonic() - t0 < self.opt.warmup_timeout_s:
            self.seq += 1
            self._tick_clock()
            self._publish_state(warm=True)
            if self.fin.wait_for(self.seq, 0.05) is not None:
                return time.monotonic() - t0
        v = self.opt.version()
        hint = " (payload v2 on helicoid/contact_state_v2: a node that reads v1 only never answers)" if v == 2 else ""
        raise RuntimeError(f"no answer from the node over {self.fin.name} within "
                           f"{self.opt.warmup_timeout_s:g} s{hint}")

    def _tick_clock(self) -> None:
        """The simulated time on /clock (with a ClockOut)."""
        if self.clock is not None:
            self.clock.publish(self.d.time)

    def _publish_state(self, warm: bool = False):
        d = self.d
        p = d.xpos[self.base].copy()
        R = d.xmat[self.base].reshape(3, 3).copy()
        per, lists, body_hit = self._contacts()
        self._sense = (p, R, per, lists, body_hit)
        t = d.time
        v_body_ref = self._v_ref_body(t)
        plans = []
        pos = np.zeros((N_LEGS, 3))
        nrm = np.zeros((N_LEGS, 3))
        stance = np.zeros(N_LEGS, bool)
        mu = [None] * N_LEGS
        ranges = [None] * N_LEGS
        legs = [None] * N_LEGS
        opt = self.opt
        for i, l in enumerate(M.LEGS):
            centre = R.T @ (d.xpos[self.foot_body[i]] - p)
            touching = per[i] is not None
            plan = self.gait.plan(l, t, centre, touching, v_body_ref)
            plans.append(plan)
            if plan.stance and touching:
                stance[i] = True
                pos[i] = R.T @ (per[i][0] - p)
                nrm[i] = R.T @ per[i][1]
                if opt.mu_override:
                    mu[i] = per[i][2]
                # J at the contact point, leg columns, body frame: foot velocity = J qdot
                mujoco.mj_jac(self.m, d, self._jacp, None, per[i][0], int(self.foot_body[i]))
                self._J[i] = R.T @ self._jacp[:, self.dofs[i]]
                if opt.ramp_s > 0.0:
                    ranges[i] = self.gait.normal_range(l, t, opt.normal_min[i], opt.normal_max[i])
                if opt.torque_limits:
                    # the simulator adds the bias torque b to -J^T F: the forces get what is left
                    head = self.torque_limit[i] - np.abs(d.qfrc_bias[self.dofs[i]]) - opt.torque_headroom
                    legs[i] = (self._J[i], np.maximum(head, 0.05 * self.torque_limit[i]))
            else:
                pos[i] = centre - np.array([0, 0, M.FOOT_RADIUS])
                nrm[i] = (0.0, 0.0, 1.0)
        Q, T = self._wrench(t, p, R)
        if opt.version() >= 2:
            self.out.publish(self.seq, Q, T, pos, nrm, stance, mu, normal_ranges=ranges, legs=legs)
        else:
            self.out.publish(self.seq, Q, T, pos, nrm, stance, mu)
        self._plans, self._stance, self._Q = plans, stance, Q
        self._ranges = ranges
        self._mu = [per[i][2] if per[i] is not None else 0.0 for i in range(N_LEGS)]
        return stance

    def _v_ref_world(self, t: float) -> np.ndarray:
        sc = self.sc
        ramp = min(max((t - sc.gait_start) / 1.0, 0.0), 1.0) if sc.gait != "stand" else 0.0
        v = np.array([sc.speed[0], sc.speed[1], 0.0]) * ramp
        return self.R_ref @ v

    def _p_ref(self, t: float) -> np.ndarray:
        sc = self.sc
        if sc.gait == "stand":
            return self.p0
        v = np.array([sc.speed[0], sc.speed[1], 0.0])
        s = t - sc.gait_start
        if s <= 0:
            dist = 0.0
        elif s < 1.0:
            dist = 0.5 * s * s
        else:
            dist = s - 0.5
        return self.p0 + self.R_ref @ (v * dist)

    def _v_ref_body(self, t: float) -> np.ndarray:
        R = self.d.xmat[self.base].reshape(3, 3)
        return R.T @ self._v_ref_world(t)

    def _wrench(self, t: float, p: np.ndarray, R: np.ndarray):
        d, g = self.d, self.opt.gains
        v = d.qvel[0:3]
        w_world = R @ d.qvel[3:6]
        F = np.array([0.0, 0.0, self.mass * G])
        F += g.kp * (self._p_ref(t) - p) + g.kd * (self._v_ref_world(t) - v)
        tau = g.kr * _rot_vec(self.R_ref @ R.T) - g.kw * w_world
        Q = R.T @ F
        com_b = R.T @ (d.subtree_com[self.base] - p)
        T = R.T @ tau + _cross(com_b, Q)
        return Q, T

    def _torques(self, ans: Answer) -> np.ndarray:
        """Joint torques from the answer (stance) and the swing plans; returns the applied
        force commands (body frame) per leg."""
        m, d, opt = self.m, self.d, self.opt
        p, R, per, lists, _ = self._sense
        f_cmd = np.zeros((N_LEGS, 3))
        self._tau_util = np.zeros(N_LEGS)
        for i in range(N_LEGS):
            dofs = self.dofs[i]
            bias = d.qfrc_bias[dofs]
            plan = self._plans[i]
            if self._stance[i]:
                self._land_world[i] = None
                F_b = ans.forces[i] if ans.in_contact[i] else np.zeros(3)
                f_cmd[i] = F_b
                # -J_world^T R F_b = -J_body^T F_b (J_body = R^T J_world, computed at publishing)
                tau = -self._J[i].T @ F_b + bias
                self._tau_util[i] = float(np.max(np.abs(tau) / self.torque_limit[i]))
            else:
                q = d.qpos[self.qadr[i]]
                qd = d.qvel[dofs]
                if plan.target is None:
                    # scheduled stance, not touching yet: reach down slowly
                    centre = R.T @ (d.xpos[self.foot_body[i]] - p)
                    target, tv = centre + np.array([0, 0, -0.002]), np.zeros(3)
                else:
                    target, tv = plan.target, plan.target_vel
                    if plan.landing and opt.land_at_rest:
                        # horizontally a world-fixed point (where the gait's target was when
                        # the landing began), its velocity in the body frame from the body's
                        # actual twist; vertically the gait's descent
                        if self._land_world[i] is None:
                            self._land_world[i] = p + R @ target
                        tb = R.T @ (self._land_world[i] - p)
                        w_b = d.qvel[3:6]  # free joint: angular velocity in the body frame
                        ground_v = -(R.T @ d.qvel[0:3] + _cross(w_b, tb))
                        target = np.array([tb[0], tb[1], target[2]])
                        tv = np.array([ground_v[0], ground_v[1], tv[2]])
                    else:
                        self._land_world[i] = None
                q_d = M.leg_ik(M.LEGS[i], target)
                mujoco.mj_jacBody(m, d, self._jacp, None, int(self.foot_body[i]))
                Jb = R.T @ self._jacp[:, dofs]
                try:
                    qd_d = np.linalg.solve(Jb, tv)
                except np.linalg.LinAlgError:
                    qd_d = np.zeros(3)
                qd_d = np.clip(qd_d, -20, 20)
                tau = opt.swing_kp * (q_d - q) + opt.swing_kd * (qd_d - qd) + bias
            d.ctrl[self.act[i]] = np.clip(tau, -self.torque_limit[i], self.torque_limit[i])
        return f_cmd

    def run(self, progress=None) -> Recorder:
        m, d, sc, opt = self.m, self.d, self.sc, self.opt
        set_timer_slack(1)
        n_steps = int(round(sc.duration / m.opt.timestep))
        rec = Recorder(n_steps)
        dt = m.opt.timestep
        realtime = opt.mode == "realtime"
        consecutive = 0
        t_wall0 = time.monotonic()
        period = dt / max(opt.realtime_factor, 1e-6)
        t_next = t_wall0 + period
        self.fell = False
        self.fall_time = None
        self.refreshes = 0
        for k in range(n_steps):
            mujoco.mj_step1(m, d)
            t = d.time
            if sc.push is not None:
                d.xfrc_applied[self.base, 0:3] = sc.push.at(t)
            self.seq += 1
            self._publish_state()
            w0 = time.monotonic()
            missed = False
            if realtime:
                a = self.fin.latest()
                if a is not None:
                    self.last = a
                if self.seq - self.last.seq > opt.realtime_max_lag:
                    missed = True
            else:
                first = self.seq
                a = self.fin.wait_for(first, min(opt.lockstep_refresh_s, opt.lockstep_timeout_s))
                while a is None and time.monotonic() - w0 < opt.lockstep_timeout_s:
                    # the node is late (a stall, CPU contention): same state, new sequence
                    # number and stamp, so the node never sees it as stale
                    self.seq += 1
                    self.refreshes += 1
                    self._tick_clock()  # the same time (best effort: in case it was lost)
                    self.out.republish(self.seq)
                    a = self.fin.wait_for(first, opt.lockstep_refresh_s)
                if a is None:
                    missed = True
                    consecutive += 1
                    if consecutive >= opt.max_consecutive_timeouts:
                        raise RuntimeError(f"the node stopped answering over {self.fin.name} "
                                           f"({consecutive} timeouts in a row at t = {t:.3f} s)")
                else:
                    consecutive = 0
                    self.last = a
            wait = time.monotonic() - w0
            ans = self.last
            f_cmd = self._torques(ans)
            p, R, per, lists, body_hit = self._sense
            # slip: velocity of the foot's material point at the contact point
            slip = np.zeros(N_LEGS)
            for i in range(N_LEGS):
                if self._stance[i]:
                    mujoco.mj_jac(m, d, self._jacp, None, per[i][0], int(self.foot_body[i]))
                    v = self._jacp @ d.qvel
                    n = per[i][1]
                    vt = v - (v @ n) * n
                    slip[i] = math.sqrt(vt @ vt)
            mujoco.mj_step2(m, d)
            # the new simulated time at once: the node has it before the next state comes
            self._tick_clock()
            F_real_w = self._foot_force(lists)
            # record
            j = rec.k
            rec.t[j] = t
            rec.body_pos[j] = p
            rec.pos_err[j] = p - self._p_ref(t)
            rec.ori_err[j] = math.degrees(np.linalg.norm(_rot_vec(self.R_ref @ R.T)))
            rec.stance[j] = self._stance
            rec.scheduled[j] = [pl.stance for pl in self._plans]
            rec.f_cmd[j] = f_cmd
            rec.f_real[j] = F_real_w @ R  # rows: R^T f
            rec.real_ok[j] = self._stance & np.array([len(x) > 0 for x in lists])
            rec.normal_cmd[j] = np.where(self._stance, ans.normal, 0.0)
            rec.util_cmd[j] = np.where(self._stance, ans.util, 0.0)
            for i in range(N_LEGS):
                if self._stance[i]:
                    n = per[i][1]
                    fn = F_real_w[i] @ n
                    rec.normal_real[j, i] = fn
                    ft = F_real_w[i] - fn * n
                    # below 0.2 N the ratio means little (a foot about to lift)
                    rec.util_real[j, i] = math.sqrt(ft @ ft) / (per[i][2] * fn) if fn > 0.2 else 0.0
            rec.mu[j] = self._mu
            for i in range(N_LEGS):
                af = d.actuator_force[self.act[i]]
                rec.act_force[j, i] = af
                rec.saturated[j, i] = bool(np.any(np.abs(af) >= self.torque_limit[i] - SATURATION_EPS))
                r_i = self._ranges[i]
                if r_i is not None:
                    rec.range_max[j, i] = r_i[1]
            rec.tau_util[j] = self._tau_util
            rec.slip_speed[j] = slip
            rec.residual_f[j] = ans.residual_force
            rec.residual_t[j] = ans.residual_torque
            rec.wrench_f[j] = self._Q
            rec.status[j] = ans.status
            rec.clock_ns[j] = clock_ns(t)
            rec.stamp_ns[j] = ans.stamp_ns
            rec.lag[j] = max(self.seq - ans.seq, 0)
            rec.wait_s[j] = wait
            rec.missed[j] = missed
            rec.k += 1
            # fall?
            h = (p - self._ground_point(p)) @ self.height_axis
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, R[:, 2] @ self.height_axis))))
            if body_hit or tilt > opt.fall_tilt_deg or h < opt.fall_height_frac * M.STAND_HEIGHT:
                self.fell = True
                self.fall_time = t
                break
            if realtime:
                # soft real time: sleep to the next period; a step that ends more than one
                # period late is a miss and the schedule restarts from now (no catching up)
                now = time.monotonic()
                if now > t_next + period:
                    rec.overrun[j] = True
                    t_next = now
                elif now < t_next:
                    time.sleep(t_next - now)
                t_next += period
            if progress is not None and k % 1000 == 0:
                progress(k, n_steps)
        self.wall_s = time.monotonic() - t_wall0
        return rec.trim()

    def _ground_point(self, p: np.ndarray) -> np.ndarray:
        """The point of the (tilted) ground plane under p along its normal."""
        n = self.height_axis
        return p - (p @ n) * n  # the plane passes through the origin
