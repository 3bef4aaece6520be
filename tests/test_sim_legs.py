"""The simulator's side of issue 14 without the node: the gait's load-transfer ramps, the
motor limits read from the model, the leg Jacobians the simulator sends (body frame, at the
contact point, foot velocity = J qdot) and the sign of tau = -J^T F against MuJoCo's own
contact forces, and the payload-v2 samples it builds (valid by helicoid_ipc's rules).
No node, no DDS: a few seconds."""

import math

import mujoco
import numpy as np
import pytest

from helicoid_sim import model as M
from helicoid_sim.gait import GaitScheduler
from helicoid_sim.metrics import transition_metrics
from helicoid_sim.scenarios import all_scenarios, shortened
from helicoid_sim.simulator import Simulator, SimOptions
from helicoid_sim.transport import Answer, ContactStateOut, ForcesIn


def test_ramps_unload_before_lift_off_and_load_after_touchdown():
    g = GaitScheduler("tripod", 0.8, start_time=0.5, ramp_s=0.1)
    # lf lifts off at 0.5 (offset 0), lm at 0.9 (offset 0.5)
    assert g.next_lift_off("lf", 0.2) == pytest.approx(0.5)
    assert g.next_lift_off("lm", 0.2) == pytest.approx(0.9)
    assert g.next_lift_off("lf", 0.6) == pytest.approx(1.3)
    # ripple: rm (offset 1/6) is inside its swing window when the gait starts, lifts at once;
    # lm (offset 2/3) first at start + (1 - 2/3) period
    r = GaitScheduler("ripple", 1.2, start_time=0.5, ramp_s=0.1)
    assert r.next_lift_off("rm", 0.2) == pytest.approx(0.5)
    assert r.next_lift_off("lm", 0.2) == pytest.approx(0.5 + 0.4)
    assert r.next_lift_off("rm", 0.6) == pytest.approx(0.5 + 1.2 * (1 - 1 / 6))
    # lf (offset 1/3 = 1 - duty) sits on the window's end at the start: no zero-length swing
    assert r.next_lift_off("lf", 0.2) == pytest.approx(0.5 + 1.2 * (1 - 1 / 3))
    assert r.plan("lf", 0.5, np.zeros(3), True, np.zeros(3)).stance
    assert g.normal_range("lf", 0.35, 2.0, 150.0) is None  # outside the window
    lo, hi = g.normal_range("lf", 0.45, 2.0, 150.0)  # half way: linear
    assert (lo, hi) == (pytest.approx(1.0), pytest.approx(75.0))
    assert g.normal_range("lf", 0.5, 2.0, 150.0) == (0.0, 0.0)
    # a touchdown seen by plan() starts the loading window: min 0, max rising from 0
    nom = {l: M.nominal_foot_centre(l) for l in M.LEGS}
    g = GaitScheduler("tripod", 0.8, start_time=0.5, nominal=nom, ramp_s=0.1)
    g.plan("lf", 0.5, nom["lf"], True, np.zeros(3))  # the swing starts
    assert g.plan("lf", 0.75, nom["lf"], True, np.zeros(3)).stance  # touchdown
    lo, hi = g.normal_range("lf", 0.775, 2.0, 150.0)
    assert lo == 0.0 and hi == pytest.approx(37.5)
    assert g.normal_range("lf", 0.86, 2.0, 150.0) is None
    # the cap changes by at most normal_max * dt / ramp_s a step, loading and unloading
    caps = [g.normal_range("lf", t, 2.0, 150.0) for t in np.arange(0.75, 1.3 + 1e-9, 0.001)]
    his = np.array([150.0 if c is None else c[1] for c in caps])
    assert np.abs(np.diff(his)).max() <= 150.0 * 0.001 / 0.1 + 1e-9
    # off: no range ever
    g0 = GaitScheduler("tripod", 0.8, start_time=0.5, ramp_s=0.0)
    assert all(g0.normal_range("lf", t, 2.0, 150.0) is None for t in np.arange(0, 2, 0.01))
    with pytest.raises(ValueError):
        GaitScheduler("tripod", ramp_s=-1.0)
    with pytest.raises(ValueError):
        GaitScheduler("tripod", ramp_s=math.nan)


def test_torque_limits_come_from_the_model():
    m = mujoco.MjModel.from_xml_string(M.mjcf(M.flat()))
    lim = M.actuator_torque_limits(m)
    assert lim.shape == (18,) and np.all(lim == M.TORQUE_LIMIT)
    # a force range tighter than the control range wins; the joint gets gear times the force
    xml = M.mjcf(M.flat()).replace('gear="1" ctrllimited="true"', 'gear="2" ctrllimited="true"', 1)
    xml = xml.replace('ctrlrange="-5.0 5.0"/>', 'ctrlrange="-5.0 5.0" forcelimited="true" forcerange="-3 3"/>', 1)
    m2 = mujoco.MjModel.from_xml_string(xml)
    lim2 = M.actuator_torque_limits(m2)
    assert lim2[0] == pytest.approx(6.0) and lim2[1] == pytest.approx(5.0)


class _Out(ContactStateOut):
    """ContactStateOut without iceoryx2: validates and keeps every v2 sample it would send."""

    def __init__(self):
        import helicoid_ipc as hi

        self.n, self.version = 6, 2
        self._msg = hi.ContactStateV2.new()
        self._msg.contact_count = 6
        self.errors, self.sent = [], []
        out = self

        class _Pub:
            def publish(self, m):
                e = m.validate()
                if e:
                    out.errors.append(e)
                out.sent.append(bytes(m))

        self._pub = _Pub()


class _EqualShare(ForcesIn):
    """A stand-in for the node in this node-free test only: the desired force shared
    equally by the stance feet (no cones, no ramps)."""

    name = "local"

    def __init__(self, sim):
        self.sim = sim

    def wait_for(self, seq, timeout_s):
        st = self.sim._stance
        F = np.zeros((6, 3))
        F[st] = self.sim._Q / max(int(st.sum()), 1)
        return Answer(seq, 0, F, F[:, 2].copy(), np.zeros(6), st.copy(), np.zeros(3), np.zeros(3))


def _sim(name, duration, **opts):
    out = _Out()
    sim = Simulator(shortened(all_scenarios()[name], duration), out, None, SimOptions(**opts))
    sim.fin = _EqualShare(sim)
    return sim, out


def test_v2_samples_carry_ranges_and_legs_and_are_valid():
    sim, out = _sim("walk_flat", 1.2, ramp_s=0.1, torque_limits=True)
    rec = sim.run()
    assert not sim.fell and len(out.sent) == len(rec.t)
    assert out.errors == []
    import helicoid_ipc as hi

    ranges = legs = 0
    for raw in out.sent:
        s = hi.ContactStateV2.from_buffer_copy(raw)
        for i in range(6):
            c = s.contacts[i]
            assert c.has_leg == (1 if c.in_contact else 0)  # every stance leg, only those
            ranges += c.has_normal_range
            legs += c.has_leg
            if c.has_leg:
                assert all(0 < t <= M.TORQUE_LIMIT for t in c.torque_max)
    assert ranges > 0 and legs > 0
    # ranges only inside the windows around lift-offs (from 0.4 s) and touchdowns
    assert np.all(np.isnan(rec.range_max[rec.t < 0.4 - 1e-9]))
    assert np.nanmin(rec.range_max) == 0.0


def test_jacobian_is_the_body_frame_contact_point_jacobian_and_tau_is_minus_jt_f():
    """Stand with a joint PD hold (the simulator's tau = -J^T F is not used), let MuJoCo
    settle, then: actuator torque - bias = -J^T F_contact for every leg with MuJoCo's own
    contact forces (the sign the node's allocation uses: F the ground's force on the robot),
    and J is d(contact point, body frame)/dq by finite differences."""
    sim, _ = _sim("stand_flat", 0.1)
    m, d = sim.m, sim.d
    q0 = d.qpos.copy()
    for _ in range(2000):
        mujoco.mj_step1(m, d)
        for i in range(6):
            dofs, qa = sim.dofs[i], sim.qadr[i]
            d.ctrl[sim.act[i]] = 30 * (q0[qa] - d.qpos[qa]) - 0.3 * d.qvel[dofs] + d.qfrc_bias[dofs]
        mujoco.mj_step2(m, d)
    mujoco.mj_forward(m, d)
    per, lists, _ = sim._contacts()
    F = sim._foot_force(lists)
    R = d.xmat[sim.base].reshape(3, 3)
    jacp = np.zeros((3, m.nv))
    for i in range(6):
        assert per[i] is not None
        mujoco.mj_jac(m, d, jacp, None, per[i][0], int(sim.foot_body[i]))
        J = R.T @ jacp[:, sim.dofs[i]]
        Fb = R.T @ F[i]
        assert Fb[2] > 5.0  # carrying its share
        tau = d.actuator_force[sim.act[i]] - d.qfrc_bias[sim.dofs[i]]
        assert np.allclose(tau, -J.T @ Fb, atol=2e-3), (M.LEGS[i], tau, -J.T @ Fb)
    # finite differences of the contact point fixed in the foot, body frame (leg 0)
    i, qs = 0, d.qpos.copy()
    mujoco.mj_jac(m, d, jacp, None, per[i][0], int(sim.foot_body[i]))
    J = R.T @ jacp[:, sim.dofs[i]]
    fb = int(sim.foot_body[i])
    off = d.xmat[fb].reshape(3, 3).T @ (per[i][0] - d.xpos[fb])

    def point(q):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        Rb, Rf = d.xmat[sim.base].reshape(3, 3), d.xmat[fb].reshape(3, 3)
        return Rb.T @ (d.xpos[fb] + Rf @ off - d.xpos[sim.base])

    Jn = np.zeros((3, 3))
    for c in range(3):
        e = np.zeros(m.nq)
        e[sim.qadr[i][c]] = 1e-6
        Jn[:, c] = (point(qs + e) - point(qs - e)) / 2e-6
    d.qpos[:] = qs
    mujoco.mj_forward(m, d)
    assert np.abs(Jn - J).max() < 1e-8


def test_transition_metrics_see_a_step_and_a_saturation():
    class R:
        pass

    n, dt = 400, 0.001
    r = R()
    r.t = np.arange(n) * dt
    r.stance = np.ones((n, 6), bool)
    r.stance[200:, 0] = False  # foot 0 lifts off at step 200
    r.f_cmd = np.zeros((n, 6, 3))
    r.f_cmd[:, :, 2] = 7.0
    r.f_cmd[200:, 0, 2] = 0.0
    r.f_real = r.f_cmd.copy()
    r.f_real[199, 1, 2] += 4.0  # an error just before the lift-off
    r.real_ok = r.stance.copy()
    r.saturated = np.zeros((n, 6), bool)
    r.saturated[10:30, 2] = True
    r.saturated[300:310, 0] = True  # a swing leg: not counted in sat_ms
    r.tau_util = np.full((n, 6), 0.5)
    r.slip_speed = np.zeros((n, 6))
    m = transition_metrics(r, dt)
    assert m["step_max_N"] == pytest.approx(7.0) and m["step_tr_N"] == pytest.approx(7.0)
    assert m["lo_err_N"] == pytest.approx(4.0) and m["td_err_N"] == 0.0
    assert m["sat_ms"] == pytest.approx(20.0) and m["sat_any_ms"] == pytest.approx(30.0)
