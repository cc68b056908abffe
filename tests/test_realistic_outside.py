"""Issue 18's realistic runs (torque limits, joint stops, sensors) against references outside
robodyn's code paths.

- MuJoCo (an independent engine) for effort clipping: ur5 with one motor per joint whose
  ``ctrlrange`` is the URDF's effort, RK4 at the same step, driven by a sampled PD written here.
- An event-driven integration written here (``scipy.integrate.solve_ivp`` with terminal
  events) of the elbow with a stop on its second joint: its M, V, G written by hand from the
  elbow's energies, the impact law derived from an impulse on joint 2 alone (joint 1's
  generalized momentum conserved, qd2+ = -e qd2-), the resting reaction from the constrained
  equations (qdd2 = 0), the departure when that reaction would pull.
- Closed forms of a mass dropped onto a stop (the cylindrical arm's vertical slider): impact
  times, apex heights, the geometric series of the time to rest.
- A sensor modelled here (y_k = r round(q_true[k - d] / r), yd = (y_k - y_(k-1)) / T) inside a
  closed loop integrated here by RK4 on the elbow's hand-written dynamics.

No oracle here calls robodyn: robodyn only builds and runs what is checked.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_against_outside import assert_agrees, mujoco_model

import robodyn as rd

IVP = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}
ROBODYN_IVP = {"method": "DOP853", "rtol": 1e-11, "atol": 1e-11}

# --- 1. effort clipping against MuJoCo's limited motors -------------------------------------


def _limited_motors(arm, effort, dt):
    """MuJoCo's ur5 (the project's model: no joint limits or constraints, no damping or
    armature, RK4 at dt) with one direct motor per joint: force = ctrl, ctrl clamped to
    +-effort (ctrllimited) and the force to +-effort (forcelimited)."""
    n = arm.n
    model = mujoco_model(arm.urdf, arm.joint_names, pd_gains=(np.zeros(n), np.zeros(n)), dt=dt)
    model.actuator_gainprm[:, :3] = [1.0, 0.0, 0.0]
    model.actuator_biasprm[:, :3] = 0.0
    model.actuator_ctrllimited[:] = True
    model.actuator_ctrlrange[:] = np.column_stack([-effort, effort])
    model.actuator_forcelimited[:] = True
    model.actuator_forcerange[:] = np.column_stack([-effort, effort])
    assert np.all(model.dof_damping == 0) and np.all(model.dof_armature == 0)
    return model


def test_a_saturating_sampled_pd_on_ur5_matches_mujoco_motors_with_the_urdf_ctrlrange():
    """PD at 1 kHz with gains that ask for thousands of N m: robodyn clips to the URDF's effort
    and holds the torque over the RK4 step; MuJoCo clamps ctrl and holds it over its RK4 step."""
    mujoco = pytest.importorskip("mujoco")

    arm = rd.load("ur5")
    dt, steps = 1e-3, 300
    effort = np.asarray(arm.model.effortLimit, dtype=float)
    q0, qd0 = np.array([0.3, -1.2, 1.0, -0.5, 0.8, 0.2]), np.array([0.5, -0.3, 0.2, 1.0, -1.0, 0.4])
    # gains the 1 kHz loop survives unsaturated (Kv dt = 0.1 M_ii, damping ratio 0.7) but
    # that ask for up to 100 times the effort on a step of about 1 rad
    inertia = np.diag(arm.M(q0))
    Kv = 0.1 * inertia / dt
    Kp = inertia * (Kv / (1.4 * inertia)) ** 2
    q_ref = q0 + np.array([1.0, -0.8, 0.9, -1.2, 1.1, -0.9])
    pd = rd.control.PD(Kp, Kv, q_ref)
    traj = rd.simulate(
        arm,
        q0,
        qd0,
        dt * steps,
        dt=dt,
        controller=pd,
        control_dt=dt,
        limits=rd.Limits(effort=effort),
    )
    model = _limited_motors(arm, effort, dt)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q0, qd0
    q, applied, asked = [q0.copy()], [], []
    for _ in range(steps):
        command = Kp * (q_ref - data.qpos) - Kv * data.qvel  # sampled at the step's start
        data.ctrl[:] = command
        mujoco.mj_step(model, data)
        q.append(data.qpos.copy())
        asked.append(command)
        applied.append(data.actuator_force.copy())
    asked, applied = np.array(asked), np.array(applied)
    saturated = np.abs(asked) > effort
    assert saturated.any(axis=0).all() and saturated.mean() > 0.4, saturated.mean(axis=0)
    assert np.all(np.abs(traj.tau) <= effort)
    assert_agrees(traj.tau_command[:-1], asked, 1e-6, "ur5 PD: the commands", relative=False)
    assert_agrees(traj.tau[:-1], applied, 1e-6, "ur5 PD: the clipped torques", relative=False)
    assert np.abs(traj.q[-1] - q0).max() > 0.1  # it moved
    q = np.array(q)
    assert np.abs(traj.q[-1] - q_ref).max() > 0.3  # saturation slowed it: still on its way
    assert_agrees(traj.q, q, 1e-12, "ur5 saturated PD vs MuJoCo: q", relative=False)


# --- 2. the elbow with a stop on joint 2, event-driven by hand ---------------------------------


def elbow_terms(q, qd, m1, m2, a1, a2, g):
    """The elbow's M (2, 2) and h = V + G (2,), M qdd + h = tau, from T and P of its point
    masses (theta1 from the horizontal, theta2 relative, gravity along -y):
    T = m1 a1^2 qd1^2 / 2 + m2 |v2|^2 / 2, P = m1 g a1 s1 + m2 g (a1 s1 + a2 s12)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    k = m2 * a1 * a2
    M = np.array(
        [
            [(m1 + m2) * a1**2 + m2 * a2**2 + 2 * k * c2, m2 * a2**2 + k * c2],
            [m2 * a2**2 + k * c2, m2 * a2**2],
        ]
    )
    V = np.array([-k * s2 * (2 * qd[0] * qd[1] + qd[1] ** 2), k * s2 * qd[0] ** 2])
    G = np.array([(m1 + m2) * g * a1 * c1 + m2 * g * a2 * c12, m2 * g * a2 * c12])
    return M, V + G


def test_the_hand_elbow_is_robodyns_elbow(rng):
    """The oracle below, checked once against the arm it is compared with."""
    params = (1.3, 0.7, 0.9, 0.6, 9.81)
    arm = rd.arms.elbow(*params)
    for _ in range(5):
        q, qd, tau = rng.uniform(-3, 3, 2), rng.standard_normal(2), 5 * rng.standard_normal(2)
        M, h = elbow_terms(q, qd, *params)
        assert_agrees(arm.forward_dynamics(q, qd, tau), np.linalg.solve(M, tau - h), 1e-12, "qdd")


class HandStop:
    """The elbow with stops on joint 2 at ``lower`` and ``upper``, restitution e, external
    torque ``torque(t)`` (2,), integrated event to event by solve_ivp.

    Free flight: M qdd = tau - h. An impact is an impulse P on joint 2 alone: M dqd = (0, P),
    so joint 1's generalized momentum p1 = M11 qd1 + M12 qd2 is conserved, and
    qd2+ = -e qd2- gives qd1+ = qd1- + (M12 / M11) (1 + e) qd2-. Resting (qd2 = qdd2 = 0):
    row 1 gives qdd1 = (tau1 - h1) / M11, row 2 the stop's reaction
    lam = M21 qdd1 + h2 - tau2; a stop pushes (lam >= 0 at the lower, <= 0 at the upper), and
    the joint leaves when lam falls through zero."""

    def __init__(self, params, lower, upper, e, torque):
        self.params, self.bounds, self.e, self.torque = params, (lower, upper), e, torque
        self.segments = []  # (t0, t1, dense q(t) -> (2,), side); side -1, +1 resting, 0 free
        self.impacts = []  # (t, qd-, qd+)

    def _free(self, t, x):
        M, h = elbow_terms(x[:2], x[2:], *self.params)
        return np.concatenate([x[2:], np.linalg.solve(M, self.torque(t) - h)])

    def _rest_terms(self, t, y, side):
        q = np.array([y[0], self.bounds[side > 0]])
        M, h = elbow_terms(q, np.array([y[1], 0.0]), *self.params)
        tau = self.torque(t)
        qdd1 = (tau[0] - h[0]) / M[0, 0]
        return qdd1, M[1, 0] * qdd1 + h[1] - tau[1]

    def reaction(self, t, q1, qd1, side):
        """The stop's reaction on joint 2 while resting at ``side``."""
        return self._rest_terms(t, np.array([q1, qd1]), side)[1]

    def run(self, q0, qd0, duration):
        t, x, side = 0.0, np.concatenate([q0, qd0]), 0
        while t < duration:
            if side == 0:
                x, side, t = self._fly(t, x, duration)
            else:
                x, side, t = self._rest(t, x, side, duration)
        return self

    def _fly(self, t, x, duration):
        lower, upper = self.bounds

        def at_lower(t, x):
            return x[1] - lower

        def at_upper(t, x):
            return upper - x[1]

        for event in (at_lower, at_upper):
            event.terminal, event.direction = True, -1
        sol = solve_ivp(
            self._free, (t, duration), x, events=(at_lower, at_upper), dense_output=True, **IVP
        )
        end = sol.t[-1]
        self.segments.append((t, end, lambda s, f=sol.sol: f(s)[:2], 0))
        x = sol.y[:, -1].copy()
        if sol.status != 1:
            return x, 0, duration
        side = -1 if sol.t_events[0].size else 1
        x[1] = self.bounds[side > 0]
        M, _ = elbow_terms(x[:2], x[2:], *self.params)
        before = x[2:].copy()
        x[3] = -self.e * before[1]
        x[2] = before[0] + M[0, 1] / M[0, 0] * (1 + self.e) * before[1]
        self.impacts.append((end, before, x[2:].copy()))
        if self.e == 0.0 and side * self.reaction(end, x[0], x[2], side) <= 0.0:
            return x, side, end  # pressed into the stop: it rests
        return x, 0, end

    def _rest(self, t, x, side, duration):
        def rate(t, y):
            return np.array([y[1], self._rest_terms(t, y, side)[0]])

        def pulls(t, y):
            return -side * self._rest_terms(t, y, side)[1]

        pulls.terminal, pulls.direction = True, -1
        bound = self.bounds[side > 0]
        sol = solve_ivp(rate, (t, duration), x[[0, 2]], events=pulls, dense_output=True, **IVP)
        end = sol.t[-1]
        self.segments.append(
            (t, end, lambda s, f=sol.sol: np.array([f(s)[0], np.full(np.shape(s), bound)]), side)
        )
        q1, qd1 = sol.y[:, -1]
        return np.array([q1, bound, qd1, 0.0]), 0, end

    def q(self, times):
        """q at ``times``, shape (N, 2)."""
        out = np.empty((len(times), 2))
        for k, s in enumerate(times):
            for t0, t1, f, _ in self.segments:
                if t0 <= s <= t1:
                    out[k] = f(s)
                    break
        return out

    def side(self, times):
        """-1 / +1 where joint 2 rests on its lower / upper stop, 0 where free, shape (N,)."""
        out = np.zeros(len(times), dtype=int)
        for k, s in enumerate(times):
            for t0, t1, _, side in self.segments:
                if t0 <= s < t1:
                    out[k] = side
        return out


def _stop_runs(arm, lower, upper, e, q0, qd0, duration, torque=None):
    """robodyn's DOP853 (tolerances 1e-11) and RK4 (dt = 1e-4) runs with the stops."""
    limits = rd.Limits(lower=[-np.inf, lower], upper=[np.inf, upper], restitution=e)
    kwargs = {"limits": limits, "disturbance": torque}
    adaptive = rd.simulate(arm, q0, qd0, duration, dt=1e-3, **ROBODYN_IVP, **kwargs)
    rk4 = rd.simulate(arm, q0, qd0, duration, dt=1e-4, **kwargs)
    return adaptive, rk4


@pytest.mark.slow
def test_a_bouncing_elbow_matches_the_hand_event_driven_integration():
    """No gravity, e = 0.6, stops at +-0.5 on joint 2: several impacts on both stops, each
    felt by joint 1 through M12 / M11."""
    params = (1.0, 0.8, 1.0, 0.7, 0.0)
    arm = rd.arms.elbow(*params)
    q0, qd0, duration, e = np.array([0.2, 0.1]), np.array([0.5, 3.0]), 2.0, 0.6
    hand = HandStop(params, -0.5, 0.5, e, lambda t: np.zeros(2)).run(q0, qd0, duration)
    assert len(hand.impacts) >= 3 and len({np.sign(b[1]) for _, b, _ in hand.impacts}) == 2
    assert all(abs(after[0] - before[0]) > 0.05 for _, before, after in hand.impacts)
    adaptive, rk4 = _stop_runs(arm, -0.5, 0.5, e, q0, qd0, duration)
    expected = hand.q(adaptive.t)
    assert_agrees(adaptive.q, expected, 1e-9, "bouncing elbow, DOP853: q", relative=False)
    assert_agrees(rk4.q, hand.q(rk4.t), 1e-9, "bouncing elbow, RK4 1e-4: q", relative=False)
    assert np.all(rk4.limit_torque == 0) and np.all(adaptive.limit_torque == 0)


@pytest.mark.slow
def test_an_elbow_resting_on_its_stop_feels_the_hand_reaction_and_leaves_when_pulled_off():
    """Link 1 hanging, link 2 raised: gravity drops link 2 onto its stop at q2 = 0.3 (e = 0);
    it rests there with the reaction of the constrained equations while the arm sways, until a
    torque on joint 2 ramping up, 3 t N m, pulls it off (gravity alone would still hold it)."""
    params = (1.0, 1.0, 1.0, 1.0, 9.81)
    arm = rd.arms.elbow(*params)
    lower, upper, duration = 0.3, 2.5, 1.5

    def torque(t):
        return np.array([0.0, 3.0 * t])

    q0, qd0 = np.array([-np.pi / 2, 1.2]), np.zeros(2)
    hand = HandStop(params, lower, upper, 0.0, torque).run(q0, qd0, duration)
    sides = [side for *_, side in hand.segments]
    assert sides == [0, -1, 0], sides  # falls, rests, is pulled off
    landed, left = hand.segments[1][:2]
    assert 0.1 < landed < left - 0.2 < duration - 0.3
    assert torque(left)[1] > 1.0  # the reaction without the torque, at the departure: pushing
    adaptive, rk4 = _stop_runs(arm, lower, upper, 0.0, q0, qd0, duration, torque)
    for label, traj, tol in (("DOP853", adaptive, 1e-9), ("RK4 1e-4", rk4, 1e-8)):
        assert_agrees(traj.q, hand.q(traj.t), tol, f"resting elbow, {label}: q", relative=False)
        resting = hand.side(traj.t) == -1
        on_stop = traj.limit_torque[:, 1] != 0
        mismatch = np.flatnonzero(resting != on_stop)
        assert mismatch.size <= 2, traj.t[mismatch]  # the samples at landing and leaving
        inside = resting & on_stop
        reaction = [
            hand.reaction(t, q[0], qd[0], -1)
            for t, q, qd in zip(traj.t[inside], traj.q[inside], traj.qd[inside], strict=True)
        ]
        assert min(reaction) >= 0.0 and max(reaction) > 0.2  # pushing, and not a trace
        assert_agrees(traj.limit_torque[inside, 1], reaction, 1e-9, f"{label}: the reaction")
        assert np.all(traj.limit_torque[:, 0] == 0)


# --- 3. a mass dropped onto a stop: closed forms ---------------------------------------------


def bouncing_ball(H, g, e, t):
    """Height of a mass dropped from rest at H onto a floor at 0, restitution e, at times t:
    impact k at T_k = T0 (1 + 2 e + ... + 2 e^k), T0 = sqrt(2 H / g); flight k rebounds at
    e^k v0 (v0 = g T0) to the apex e^(2k) H; at rest on the floor from
    T_inf = T0 (1 + 2 e / (1 - e)) on. Returns (h(t), the impact times, T_inf)."""
    T0 = np.sqrt(2 * H / g)
    flights = 2 * T0 * e ** np.arange(1, 60)  # after impact k, k = 0, 1, ...: 2 e^(k+1) T0
    impacts = T0 + np.concatenate([[0.0], np.cumsum(flights)])
    h = np.zeros_like(t)
    before = t < T0
    h[before] = H - g * t[before] ** 2 / 2
    for k in range(len(impacts) - 1):
        inside = (t >= impacts[k]) & (t < impacts[k + 1])
        s, v = t[inside] - impacts[k], e ** (k + 1) * g * T0
        h[inside] = v * s - g * s**2 / 2
    return h, impacts, T0 * (1 + 2 * e / (1 - e))


@pytest.mark.parametrize("method", ["rk4", "DOP853"])
def test_the_cylindrical_slider_dropped_on_its_stop_bounces_as_the_closed_form(method):
    """h from 0.5 m onto the stop at 0, e = 0.5: the heights, impact times and apexes e^(2k) H
    of the closed form; robodyn rests a rebound whose flight 2 e^(k+1) T0 is shorter than dt
    at the impact T_K before it, so it rests at most dt / (1 - e) before T_inf, and the
    reaction is then (m1 + m2) g."""
    H, g, e, dt, duration = 0.5, 9.81, 0.5, 1e-3, 1.5
    arm = rd.arms.cylindrical(J=1.0, m1=1.0, m2=2.0, g=g)
    limits = rd.Limits(lower=[-np.inf, 0.0, -np.inf], upper=np.inf, restitution=e)
    kwargs = {"method": method} if method == "rk4" else ROBODYN_IVP
    traj = rd.simulate(arm, [0.0, H, 0.5], np.zeros(3), duration, dt=dt, limits=limits, **kwargs)
    expected, impacts, T_inf = bouncing_ball(H, g, e, traj.t)
    T0 = impacts[0]
    K = int(np.argmax(2 * T0 * e ** np.arange(1, len(impacts) + 1) < dt))  # the last impact
    T_K = impacts[K]
    on_stop = traj.limit_torque[:, 1] != 0
    rests_from = traj.t[np.argmax(on_stop)]
    assert on_stop[traj.t >= rests_from].all()  # once resting, it stays
    print(
        f"{method}: rests at sample {rests_from:.4f} s; T_K = {T_K:.6f} s (impact {K}), "
        f"T_inf = {T_inf:.6f} s: {T_inf - T_K:.2e} s early (bound dt / (1 - e) = "
        f"{dt / (1 - e):.1e})"
    )
    assert T_K <= rests_from < T_K + dt + 1e-12
    assert 0 < T_inf - T_K <= dt / (1 - e)
    flying = traj.t < T_K - dt
    assert_agrees(
        traj.q[flying, 1], expected[flying], 1e-9, f"{method}: h(t) before the rest", False
    )
    late = ~flying
    still = expected[late].max()
    print(f"{method}: height the closed form still bounces after the rest: {still:.1e} m")
    assert_agrees(traj.q[late, 1], expected[late], e ** (2 * K + 2) * H + 1e-12, "after", False)
    for k in range(min(K, 4)):  # the apexes, from the samples of each flight
        flight = (traj.t > impacts[k]) & (traj.t < impacts[k + 1])
        apex = traj.q[flight, 1].max()
        assert abs(apex - e ** (2 * k + 2) * H) <= g * dt**2 / 8 + 1e-9, (k, apex)
    assert_agrees(
        traj.limit_torque[on_stop, 1], np.full(on_stop.sum(), 3.0 * g), 1e-12, "(m1 + m2) g"
    )
    assert np.all(traj.q[:, [0, 2]] == [0.0, 0.5])


# --- 4. an encoder with delay in a sampled loop, by hand ---------------------------------------


def test_a_sampled_pd_on_a_delayed_encoder_matches_a_hand_loop_with_its_own_sensor_model():
    """The controller at sample k sees y_k = r round(q_true[k - d] / r) (the first measurement
    before d samples have passed) and yd_k = (y_k - y_(k-1)) / T (0 at k = 0); the torque is
    held for T. The hand loop: RK4 at robodyn's step on the hand elbow (elbow_terms)."""
    params = (1.0, 1.0, 1.0, 1.0, 9.81)
    arm = rd.arms.elbow(*params)
    Kp, Kv, q_ref = np.array([200.0, 80.0]), np.array([15.0, 6.0]), np.array([0.6, -0.4])
    r, d, T, dt, duration = 2 * np.pi / 2**10, 3, 2e-3, 1e-3, 1.0
    q0, qd0 = np.array([0.1, 0.2]), np.array([0.3, -0.2])
    sensor = rd.Sensor(resolution=r, delay=d)
    traj = rd.simulate(
        arm,
        q0,
        qd0,
        duration,
        dt=dt,
        controller=rd.control.PD(Kp, Kv, q_ref),
        control_dt=T,
        sensor=sensor,
    )

    def rate(x, tau):
        M, h = elbow_terms(x[:2], x[2:], *params)
        return np.concatenate([x[2:], np.linalg.solve(M, tau - h)])

    x, per = np.concatenate([q0, qd0]), round(T / dt)
    states, seen, measured = [x], [], []
    for k in range(round(duration / T)):
        measured.append(r * np.round(x[:2] / r))  # round half to even, as np.rint
        y = measured[max(k - d, 0)]
        y_before = measured[max(k - 1 - d, 0)] if k > 0 else y
        tau = Kp * (q_ref - y) - Kv * (y - y_before) / T
        seen += [y] * per
        for _ in range(per):
            k1 = rate(x, tau)
            k2 = rate(x + dt / 2 * k1, tau)
            k3 = rate(x + dt / 2 * k2, tau)
            k4 = rate(x + dt * k3, tau)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            states.append(x)
    states = np.array(states)
    assert np.abs(states[-1, :2] - q_ref).max() < 0.3  # the loop works despite the sensor
    assert len(np.unique(np.round(np.array(measured)[:, 0] / r))) > 10  # many encoder steps
    assert_agrees(traj.q, states[:, :2], 1e-12, "delayed encoder PD vs hand loop: q", False)
    assert_agrees(traj.qd, states[:, 2:], 1e-10, "delayed encoder PD vs hand loop: qd", False)
    assert_agrees(traj.q_measured[:-1], np.array(seen), 1e-12, "what the controller saw", False)
    truly_seen = np.array(seen)[::per]
    lag = states[::per][np.maximum(np.arange(len(truly_seen)) - d, 0), :2]
    assert np.all(np.abs(truly_seen - lag) <= r / 2 + 1e-15)  # within half a step of q d ago
