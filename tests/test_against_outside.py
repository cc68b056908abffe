"""Issue 16's new surface against references outside robodyn's code paths.

- MuJoCo, an independent engine, for the arm variants (payloads and joint dynamics composed in
  any order) and for batch rollouts (``mujoco.rollout``, RK4 at 1 ms): its models are built
  here from the URDF text, the payload added as a MuJoCo body, armature and damping as MuJoCo's
  joint attributes, PD as MuJoCo position servos.
- ``scipy.integrate.solve_ivp`` (DOP853, tolerances 1e-12) of closed-loop equations written
  here by hand: the elbow's M, V, G from Lagrange's equation on its energies (sympy, in this
  file), the integral state z' = q_d - q, the DC motor's and a first-order lag's equations.
- Closed-form steady states of the PI current loop on one motor and a pendulum.

No oracle here calls robodyn: robodyn only builds and runs what is checked.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import sympy as sp
from lxml import etree
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import robodyn as rd
from robodyn.actuators import DCMotor

IVP = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}
ELBOW = {"m1": 1.0, "m2": 1.0, "a1": 1.0, "a2": 1.0, "g": 9.81}
#: MuJoCo refuses a moving body without rotational inertia (the elbow's point masses); such
#: bodies get this much [kg m^2] about each axis, 1e-12 of the elbow's M, far below every
#: tolerance here.
INERTIA_FLOOR = 1e-12


def assert_agrees(got, expected, tol, what, relative=True):
    """max |got - expected| <= tol (times max |expected| when relative); prints the number."""
    got, expected = np.asarray(got, dtype=float), np.asarray(expected, dtype=float)
    assert got.shape == expected.shape, f"{what}: shape {got.shape}, expected {expected.shape}"
    error = float(np.abs(got - expected).max())
    scale = max(float(np.abs(expected).max()), 1e-300) if relative else 1.0
    print(f"{what}: largest difference {error:.2e} (scale {scale:.3g})")
    assert error <= tol * scale, (
        f"{what}: largest difference {error:.3e} > {tol:g} x {scale:.3g}; "
        f"got {got.ravel()[:6]}, expected {expected.ravel()[:6]}"
    )


# --- MuJoCo models of a URDF, built without robodyn ---------------------------------------------


def mujoco_model(
    urdf, joint_names, *, payloads=(), armature=None, damping=None, pd_gains=None, dt=1e-3
):
    """MuJoCo's model of ``urdf``: geometry dropped, inertias as given (point masses floored),
    joint limits, effort limits and constraints off, RK4 at ``dt``.

    payloads: (mass [kg], com (3,) [m] in the body's axes, body name) each, added as massive
    child bodies; armature, damping: (n,) per joint name, MuJoCo's joint armature and damping;
    pd_gains: (Kp (n,), Kv (n,)) adds one position servo per joint,
    force = Kp (ctrl - q) - Kv qd.
    """
    mujoco = pytest.importorskip("mujoco")
    root = etree.fromstring(urdf.encode())
    etree.strip_elements(root, "visual", "collision")  # no geometry: no meshes to find
    for inertia in root.iter("inertia"):
        mass = float(inertia.getparent().find("mass").get("value"))
        if mass > 0 and all(float(inertia.get(k)) == 0 for k in ("ixx", "iyy", "izz")):
            for k in ("ixx", "iyy", "izz"):
                inertia.set(k, repr(INERTIA_FLOOR))
    spec = mujoco.MjSpec.from_string(etree.tostring(root, encoding="unicode"))
    spec.compiler.fusestatic = False  # keep the URDF's fixed links (tool0, tool) as bodies
    spec.compiler.balanceinertia = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    for k, (mass, com, body) in enumerate(payloads):
        child = spec.body(body).add_body(name=f"payload{k}")
        child.mass, child.ipos, child.inertia = mass, list(com), [0.0, 0.0, 0.0]
        child.explicitinertial = True
    for joint in spec.joints:
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE  # the URDF's effort limit
        index = joint_names.index(joint.name)
        if armature is not None:
            joint.armature = armature[index]
        if damping is not None:
            joint.damping = [damping[index], 0.0, 0.0]  # linear, no higher orders
    if pd_gains is not None:
        for name, kp, kv in zip(joint_names, *pd_gains, strict=True):
            servo = spec.add_actuator(target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            servo.gaintype, servo.biastype = (
                mujoco.mjtGain.mjGAIN_FIXED,
                mujoco.mjtBias.mjBIAS_AFFINE,
            )
            servo.gainprm[0] = kp
            servo.biasprm[:3] = [0.0, -kp, -kv]
    model = spec.compile()
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = dt
    return model


def mujoco_terms(model, q, qd, tau):
    """MuJoCo's M(q) (mj_fullM), bias C qd + G, passive (damping) force and qdd under tau."""
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, qd, tau
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias.copy(), data.qfrc_passive.copy(), data.qacc.copy()


def mujoco_rollout(models, Q0, QD0, steps, ctrl=None):
    """q, qd of B runs, shape (B, steps, n) each, after each step, by mujoco.rollout; models:
    one, or one per run; ctrl: the servos' set point (nu,), held."""
    import mujoco
    from mujoco import rollout

    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(models[0])
    states = np.empty((len(Q0), mujoco.mj_stateSize(models[0], kind)))
    for state, q, qd in zip(states, Q0, QD0, strict=True):
        data.qpos[:], data.qvel[:], data.time = q, qd, 0.0
        mujoco.mj_getState(models[0], data, state, kind)
    control = None if ctrl is None else np.tile(ctrl, (len(Q0), 1, 1))
    out, _ = rollout.rollout(models, mujoco.MjData(models[0]), states, control, nstep=steps)
    n = models[0].nq
    return out[:, :, 1 : 1 + n], out[:, :, 1 + n : 1 + 2 * n]


# --- the elbow by hand: Lagrange's equation on its energies --------------------------------------


@cache
def elbow_by_lagrange():
    """(M, h) of the two-link point-mass elbow, M qdd + h = tau with h = V + G, from
    T and P (theta1 from the horizontal, theta2 relative, gravity along -y), as NumPy
    functions of (q, qd, m1, m2, a1, a2, g)."""
    m1, m2, a1, a2, g = sp.symbols("m1 m2 a1 a2 g", positive=True)
    q, qd = sp.symbols("q1 q2"), sp.symbols("qd1 qd2")
    x1, y1 = a1 * sp.cos(q[0]), a1 * sp.sin(q[0])
    x2, y2 = x1 + a2 * sp.cos(q[0] + q[1]), y1 + a2 * sp.sin(q[0] + q[1])

    def rate(expression):
        return sum(sp.diff(expression, qi) * qdi for qi, qdi in zip(q, qd, strict=True))

    T = (m1 * (rate(x1) ** 2 + rate(y1) ** 2) + m2 * (rate(x2) ** 2 + rate(y2) ** 2)) / 2
    P = m1 * g * y1 + m2 * g * y2
    momentum = sp.Matrix([sp.diff(T, v) for v in qd])
    M = momentum.jacobian(qd)
    # d/dt (dT/dqd) - dT/dq + dP/dq = tau, with d/dt (dT/dqd) = M qdd + (d momentum/dq) qd
    h = (
        momentum.jacobian(q) * sp.Matrix(qd)
        - sp.Matrix([sp.diff(T, v) for v in q])
        + sp.Matrix([sp.diff(P, v) for v in q])
    )
    args = (q, qd, m1, m2, a1, a2, g)
    return sp.lambdify(args, M, "numpy", cse=True), sp.lambdify(args, h, "numpy", cse=True)


def elbow_qdd(q, qd, tau, extra_inertia=(0.0, 0.0), params=ELBOW):
    """The elbow's qdd under joint torques tau, with extra_inertia on M's diagonal."""
    M, h = elbow_by_lagrange()
    values = tuple(params[k] for k in ("m1", "m2", "a1", "a2", "g"))
    mass = np.array(M(q, qd, *values), dtype=float) + np.diag(extra_inertia)
    return np.linalg.solve(mass, tau - np.ravel(h(q, qd, *values)))


def test_the_hand_lagrange_elbow_is_robodyns_elbow_on_random_states(rng):
    """The oracle of the solve_ivp tests below, checked once against the loaded arm."""
    arm = rd.load("elbow")
    for _ in range(5):
        q, qd, tau = rng.uniform(-3, 3, 2), rng.standard_normal(2), 10 * rng.standard_normal(2)
        assert_agrees(arm.forward_dynamics(q, qd, tau), elbow_qdd(q, qd, tau), 1e-12, "qdd")


# --- 1. arm variants against MuJoCo ----------------------------------------------------------


ARMS = {  # name: (tool body, another body for a payload)
    "ur5": ("tool0", "wrist_2_link"),
    "elbow": ("tool", "link1"),
}


def _variants(arm, tool, other):
    """(name, robodyn variant, MuJoCo extras) of the arm: payloads and joint dynamics composed in
    both orders, payloads added twice, joint dynamics given twice (the last wins)."""
    n = arm.n
    armature, damping = np.linspace(0.1, 0.6, n), np.linspace(0.2, 0.9, n)
    first, second = (0.8, (0.02, -0.03, 0.05)), (0.5, (-0.04, 0.01, 0.03))
    both = [(*first, tool), (*second, other)]
    dynamics = {"armature": armature, "damping": damping}
    return [
        ("one payload at the tool", arm.with_payload(*first), {"payloads": [(*first, tool)]}),
        (
            "payloads twice",
            arm.with_payload(*first).with_payload(*second, frame=other),
            {"payloads": both},
        ),
        (
            "payload, then joint dynamics, then payload",
            arm.with_payload(*first).with_joint_dynamics(**dynamics).with_payload(*second, other),
            {"payloads": both, **dynamics},
        ),
        (
            "joint dynamics twice, then payloads",
            arm.with_joint_dynamics(armature=2 * armature, damping=3 * damping)
            .with_joint_dynamics(**dynamics)
            .with_payload(*second, frame=other)
            .with_payload(*first),
            {"payloads": both[::-1], **dynamics},
        ),
    ]


@pytest.mark.parametrize("name", sorted(ARMS))
def test_composed_payloads_and_joint_dynamics_match_mujoco_with_the_same_masses_added(name, rng):
    arm = rd.load(name)
    tool, other = ARMS[name]
    for label, variant, extras in _variants(arm, tool, other):
        model = mujoco_model(arm.urdf, arm.joint_names, **extras)
        for _ in range(4):
            q, qd = rng.uniform(-np.pi, np.pi, arm.n), rng.standard_normal(arm.n)
            tau = 5 * rng.standard_normal(arm.n)
            M, bias, passive, qdd = mujoco_terms(model, q, qd, tau)
            assert_agrees(variant.M(q), M, 1e-8, f"{name}, {label}: M")
            assert_agrees(variant.V(q, qd) + variant.G(q), bias, 1e-8, f"{name}, {label}: V + G")
            assert_agrees(variant.G(q), mujoco_terms(model, q, 0 * qd, 0 * tau)[1], 1e-8, "G")
            if "damping" in extras:
                assert_agrees(variant.F(qd), -passive, 1e-12, f"{name}, {label}: F")
            assert_agrees(variant.forward_dynamics(q, qd, tau), qdd, 1e-8, f"{name}, {label}: qdd")


@pytest.mark.parametrize("name", sorted(ARMS))
def test_a_plant_on_a_payload_arm_matches_mujoco_with_the_rotors_as_armature(name, rng):
    """rd.actuated keeps the payload; its motors (L = 0) add gear^2 Jm to M's diagonal and
    gear^2 (Bm + Km Kb / R) of viscous damping: MuJoCo's joint armature and damping."""
    arm = rd.load(name)
    tool, _ = ARMS[name]
    payload = (1.2, (0.01, 0.02, -0.03))
    gears = np.linspace(20.0, 60.0, arm.n)
    motors = [DCMotor(Km=0.05, Kb=0.06, R=1.5, Jm=2e-5, Bm=1e-5, gear=g) for g in gears]
    plant = rd.actuated(arm.with_payload(*payload), motors)
    model = mujoco_model(
        arm.urdf,
        arm.joint_names,
        payloads=[(*payload, tool)],
        armature=gears**2 * 2e-5,
        damping=gears**2 * (1e-5 + 0.05 * 0.06 / 1.5),
    )
    for _ in range(4):
        q, qd = rng.uniform(-np.pi, np.pi, arm.n), rng.standard_normal(arm.n)
        M, bias, passive, _ = mujoco_terms(model, q, qd, np.zeros(arm.n))
        assert_agrees(plant.M(q), M, 1e-8, f"{name} plant: M")
        assert_agrees(plant.V(q, qd) + plant.G(q), bias, 1e-8, f"{name} plant: V + G")
        assert_agrees(plant.F(qd), -passive, 1e-10, f"{name} plant: F")


def test_the_symbolic_derivation_of_a_composed_elbow_sees_its_payloads_and_armature(rng):
    """Payloads of 1 and 0.5 kg at the tool make m2 = 2.5 kg; the armature adds to M's
    diagonal: the hand Lagrange elbow with those numbers."""
    armature = np.array([0.3, 0.1])
    arm = (
        rd.load("elbow").with_joint_dynamics(armature=armature).with_payload(1.0).with_payload(0.5)
    )
    derived = rd.symbolic.derive(arm).lambdify()
    M, h = elbow_by_lagrange()
    values = (ELBOW["m1"], 2.5, ELBOW["a1"], ELBOW["a2"], ELBOW["g"])
    for _ in range(4):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.standard_normal(2)
        expected = np.array(M(q, qd, *values), dtype=float) + np.diag(armature)
        assert_agrees(derived.M(q), expected, 1e-12, "derived M of the composed elbow")
        bias = derived.V(q, qd) + derived.G(q)
        assert_agrees(
            bias, np.ravel(h(q, qd, *values)), 1e-12, "derived V + G of the composed elbow"
        )


# --- 2. controllers with memory against solve_ivp ------------------------------------------------

KP, KI, KV = np.array([200.0, 150.0]), np.array([400.0, 300.0]), np.array([40.0, 30.0])


def _reference(t):
    """A moving set point (q_d, qd_d, qdd_d), written by hand."""
    q_d = np.array([0.4 + 0.2 * np.sin(2 * t), -0.3 + 0.1 * np.cos(3 * t)])
    qd_d = np.array([0.4 * np.cos(2 * t), -0.3 * np.sin(3 * t)])
    return q_d, qd_d, np.array([-0.8 * np.sin(2 * t), -0.9 * np.cos(3 * t)])


def _pid_torque(t, q, qd, z):
    q_d, qd_d, _ = _reference(t)
    return KP * (q_d - q) + KI * z + KV * (qd_d - qd)


@pytest.mark.slow
def test_a_continuous_pid_on_the_elbow_follows_the_hand_written_closed_loop_ode():
    arm = rd.load("elbow")
    pid = rd.control.PID(arm, _reference, KP, KI, KV)
    q0, qd0, duration = np.array([0.0, 0.1]), np.array([0.5, -0.5]), 2.0

    def closed_loop(t, x):
        q, qd, z = x[:2], x[2:4], x[4:]
        qdd = elbow_qdd(q, qd, _pid_torque(t, q, qd, z))
        return np.concatenate([qd, qdd, _reference(t)[0] - q])

    rk4 = rd.simulate(arm, q0, qd0, duration, dt=1e-3, controller=pid)
    adaptive = rd.simulate(arm, q0, qd0, duration, controller=pid, **IVP)
    x0 = np.concatenate([q0, qd0, np.zeros(2)])
    oracle = solve_ivp(closed_loop, (0, duration), x0, t_eval=rk4.t, **IVP).y.T
    assert rk4.controller_state_names == ["theta1.integral", "theta2.integral"]
    assert_agrees(rk4.controller_state[0], np.zeros(2), 0.0, "z0", relative=False)
    assert_agrees(rk4.q, oracle[:, :2], 1e-7, "PID, RK4 1 ms: q", relative=False)
    assert_agrees(rk4.controller_state, oracle[:, 4:], 1e-7, "PID, RK4 1 ms: z", relative=False)
    assert_agrees(rk4.qd, oracle[:, 2:4], 1e-5, "PID, RK4 1 ms: qd", relative=False)
    assert_agrees(adaptive.q, oracle[:, :2], 1e-9, "PID, DOP853: q", relative=False)
    assert_agrees(adaptive.controller_state, oracle[:, 4:], 1e-9, "PID, DOP853: z", relative=False)


def test_a_pid_sampled_every_10_ms_matches_a_zero_order_hold_loop_integrated_between_samples():
    arm = rd.load("elbow")
    period, duration = 0.01, 1.0
    pid = rd.control.PID(arm, _reference, KP, KI, KV, period=period)
    q0, qd0 = np.array([0.0, 0.1]), np.array([0.5, -0.5])
    traj = rd.simulate(arm, q0, qd0, duration, dt=1e-3, controller=pid)
    adaptive = rd.simulate(arm, q0, qd0, duration, controller=pid, **IVP)

    def held(t, x, tau):
        return np.concatenate([x[2:], elbow_qdd(x[:2], x[2:], tau)])

    x, z = np.concatenate([q0, qd0]), np.zeros(2)
    samples_q, samples_z = [x[:2]], [z]
    for k in range(round(duration / period)):
        t_k = k * period
        tau = _pid_torque(t_k, x[:2], x[2:], z)  # computed at t_k, held until t_(k+1)
        z = z + period * (_reference(t_k)[0] - x[:2])  # z_(k+1) = z_k + T e_k
        x = solve_ivp(held, (t_k, t_k + period), x, args=(tau,), **IVP).y[:, -1]
        samples_q.append(x[:2])
        samples_z.append(z)
    at_samples = np.arange(0, len(traj.t), round(period / 1e-3))
    np.testing.assert_allclose(traj.t[at_samples], period * np.arange(len(samples_q)), atol=1e-12)
    assert_agrees(traj.q[at_samples], samples_q, 1e-8, "sampled PID, RK4: q", relative=False)
    assert_agrees(
        traj.controller_state[at_samples], samples_z, 1e-8, "sampled PID, RK4: z", relative=False
    )
    assert_agrees(adaptive.q[at_samples], samples_q, 1e-10, "sampled PID, DOP853: q", False)
    assert_agrees(
        adaptive.controller_state[at_samples], samples_z, 1e-10, "sampled PID, DOP853: z", False
    )


@pytest.mark.slow
def test_a_pid_with_anti_windup_matches_the_hand_written_clamped_integrator():
    """z' = e, except 0 while |z| >= limit and e pushes z further; the output uses the clamped
    z. The switching ODE is matched by robodyn's DOP853 run; RK4 at 1 ms may pass the limit
    by at most one step's increment, dt |e| (the documented bound)."""
    arm = rd.load("elbow")
    goal, limit = np.array([0.4, -0.3]), np.array([0.02, 0.01])
    Kp, Ki, Kv = 100.0, 300.0, 20.0
    pid = rd.control.PID(arm, goal, Kp, Ki, Kv, integral_limit=limit)

    def clamped_loop(t, x):
        q, qd, z = x[:2], x[2:4], x[4:]
        e = goal - q
        tau = Kp * e + Ki * np.clip(z, -limit, limit) - Kv * qd
        zdot = np.where((np.abs(z) >= limit) & (e * z > 0), 0.0, e)
        return np.concatenate([qd, elbow_qdd(q, qd, tau), zdot])

    adaptive = rd.simulate(arm, [0, 0], [0, 0], 2.0, controller=pid, **IVP)
    oracle = solve_ivp(clamped_loop, (0, 2.0), np.zeros(6), t_eval=adaptive.t, max_step=1e-3, **IVP)
    np.testing.assert_allclose(np.abs(oracle.y[4:, -1]), limit, rtol=1e-6)  # limit reached
    assert_agrees(adaptive.q, oracle.y[:2].T, 1e-8, "anti-windup PID, DOP853: q", relative=False)
    assert_agrees(adaptive.controller_state, oracle.y[4:].T, 1e-8, "anti-windup z", relative=False)
    rk4 = rd.simulate(arm, [0, 0], [0, 0], 2.0, dt=1e-3, controller=pid)
    overshoot = np.abs(rk4.controller_state).max(axis=0) - limit
    assert np.all(overshoot <= 1e-3 * np.abs(goal - rk4.q).max(axis=0)), overshoot


# --- 3. simulate_batch against mujoco.rollout and solve_ivp -------------------------------------


def _ur5_batch(rng, B=8):
    return rng.uniform(-2.0, 2.0, (B, 6)), rng.standard_normal((B, 6))


def test_a_batch_of_ur5_runs_in_free_motion_matches_mujoco_rollout(rng):
    arm = rd.load("ur5")
    Q0, QD0 = _ur5_batch(rng)
    batch = rd.simulate_batch(arm, Q0, QD0, 0.2, dt=1e-3)
    q, qd = mujoco_rollout([mujoco_model(arm.urdf, arm.joint_names)], Q0, QD0, 200)
    assert batch.failed == {}
    assert_agrees(batch.q[:, 1:], q, 1e-6, "ur5 batch, free: q", relative=False)
    assert_agrees(batch.qd[:, 1:], qd, 1e-6, "ur5 batch, free: qd", relative=False)


def test_a_batch_of_ur5_runs_under_pd_with_per_run_gains_matches_mujoco_position_servos(rng):
    """MuJoCo's servos apply Kp (ctrl - q) - Kv qd at every RK4 stage, as robodyn's PD does
    with control_dt=None; one MuJoCo model per run carries that run's gains."""
    arm = rd.load("ur5")
    Q0, QD0 = _ur5_batch(rng)
    Kp, Kv = rng.uniform(50, 150, (8, 6)), rng.uniform(5, 15, (8, 6))
    q_ref = rng.uniform(-1, 1, 6)
    batch = rd.simulate_batch(arm, Q0, QD0, 0.2, dt=1e-3, controller=rd.control.PD(Kp, Kv, q_ref))
    models = [
        mujoco_model(arm.urdf, arm.joint_names, pd_gains=gains)
        for gains in zip(Kp, Kv, strict=True)
    ]
    q, qd = mujoco_rollout(models, Q0, QD0, 200, ctrl=q_ref)  # the set point as the control
    assert batch.failed == {}
    assert np.abs(batch.q[:, -1] - Q0).max() > 0.1  # the servos moved the arm
    assert_agrees(batch.q[:, 1:], q, 1e-6, "ur5 batch, PD: q", relative=False)
    assert_agrees(batch.qd[:, 1:], qd, 1e-6, "ur5 batch, PD: qd", relative=False)


MOTORS = [  # one per elbow joint, inductive
    {"Km": 0.05, "Kb": 0.06, "R": 1.2, "L": 0.05, "Jm": 1e-4, "Bm": 2e-5, "gear": 50.0},
    {"Km": 0.04, "Kb": 0.045, "R": 0.8, "L": 0.08, "Jm": 5e-5, "Bm": 1e-5, "gear": 30.0},
]


def _motor_column(key):
    return np.array([motor[key] for motor in MOTORS])


def test_a_batch_of_elbows_on_inductive_motors_matches_the_motor_and_arm_equations_row_by_row(
    rng,
):
    """L di/dt + R i + Kb gear qd = v; the joint gets gear Km i - gear^2 Bm qd and feels
    gear^2 Jm; v = Kp (q_ref - q) - Kv qd in volts, gains per run; currents start per run."""
    plant = rd.actuated(rd.load("elbow"), [DCMotor(**motor) for motor in MOTORS])
    B, duration, q_ref = 4, 0.5, np.array([0.5, -0.4])
    Q0, QD0 = rng.uniform(-1, 1, (B, 2)), rng.standard_normal((B, 2))
    I0 = rng.uniform(-2, 2, (B, 2))
    Kp, Kv = rng.uniform(20, 60, (B, 2)), rng.uniform(2, 6, (B, 2))
    law = rd.control.PD(Kp, Kv, q_ref)
    batch = rd.simulate_batch(plant, Q0, QD0, duration, dt=5e-4, controller=law, actuator_state0=I0)
    assert batch.failed == {}
    assert batch.actuator_state.shape == (B, len(batch.t), 2)
    gear, Km, Kb, R, L, Jm, Bm = map(_motor_column, ("gear", "Km", "Kb", "R", "L", "Jm", "Bm"))

    def motors_and_arm(t, x, kp, kv):
        q, qd, i = x[:2], x[2:4], x[4:]
        v = kp * (q_ref - q) - kv * qd
        qdd = elbow_qdd(q, qd, gear * Km * i - gear**2 * Bm * qd, extra_inertia=gear**2 * Jm)
        return np.concatenate([qd, qdd, (v - R * i - Kb * gear * qd) / L])

    for b in range(B):
        x0 = np.concatenate([Q0[b], QD0[b], I0[b]])
        oracle = solve_ivp(
            motors_and_arm, (0, duration), x0, t_eval=batch.t, args=(Kp[b], Kv[b]), **IVP
        ).y.T
        assert_agrees(batch.q[b], oracle[:, :2], 1e-7, f"plant batch row {b}: q", relative=False)
        assert_agrees(batch.qd[b], oracle[:, 2:4], 1e-7, f"plant batch row {b}: qd", False)
        assert_agrees(
            batch.actuator_state[b], oracle[:, 4:], 1e-7, f"plant batch row {b}: i", False
        )
        assert_agrees(
            batch.u[b],
            Kp[b] * (q_ref - oracle[:, :2]) - Kv[b] * oracle[:, 2:4],
            1e-6,
            f"plant batch row {b}: v",
            relative=False,
        )


# --- 4. the PI current loop's steady state in closed form ----------------------------------------

PENDULUM = {"m": 2.0, "l": 0.5, "I0": 0.01, "g": 9.81}


@cache
def pendulum():
    """A point-ish mass m at l on a horizontal axis, theta from the horizontal: G = m g l cos,
    M = m l^2 + I0, written here as URDF text."""
    mass, length, I0 = PENDULUM["m"], PENDULUM["l"], PENDULUM["I0"]
    inertia = f'ixx="{I0}" ixy="0" ixz="0" iyy="{I0}" iyz="0" izz="{I0}"'
    return rd.from_urdf_string(
        f'<robot name="pendulum"><link name="base"/><link name="rod"><inertial>'
        f'<origin xyz="{length} 0 0"/><mass value="{mass}"/><inertia {inertia}/></inertial></link>'
        '<joint name="theta" type="revolute"><parent link="base"/><child link="rod"/>'
        '<axis xyz="0 -1 0"/><limit lower="-10" upper="10" effort="1000" velocity="100"/>'
        "</joint></robot>"
    )


def _gravity(theta):
    return PENDULUM["m"] * PENDULUM["g"] * PENDULUM["l"] * np.cos(theta)


PENDULUM_MOTOR = {"Km": 0.05, "Kb": 0.05, "R": 1.0, "L": 0.02, "Jm": 1e-4, "Bm": 1e-5, "gear": 50}
LOOP_KP, LOOP_KV, SET_POINT, CURRENT_GAIN, R_REAL = 60.0, 13.0, 0.6, 20.0, 1.3


def _current_loop_run(integral_gain):
    """The loop designed on the nominal motor (R = 1) drives one whose R is 30 % higher."""
    nominal = rd.actuated(pendulum(), [DCMotor(**PENDULUM_MOTOR)])
    real = rd.actuated(pendulum(), [DCMotor(**{**PENDULUM_MOTOR, "R": R_REAL})])
    law = rd.control.PD(LOOP_KP, LOOP_KV, [SET_POINT])
    loop = rd.control.CurrentLoop(nominal, law, gain=CURRENT_GAIN, integral_gain=integral_gain)
    return rd.simulate(real, [0.0], [0.0], 3.0, dt=1e-3, controller=loop)


def test_the_pendulum_from_urdf_text_has_its_closed_form_gravity_and_inertia():
    arm = pendulum()
    for theta in (-1.0, 0.3, 2.0):
        assert_agrees(arm.G([theta]), [_gravity(theta)], 1e-12, "pendulum G")
        expected = PENDULUM["m"] * PENDULUM["l"] ** 2 + PENDULUM["I0"]
        assert_agrees(arm.M([theta]), [[expected]], 1e-12, "pendulum M")


@pytest.mark.slow
def test_the_pi_current_loop_settles_at_the_closed_form_current_voltage_and_integral():
    """At rest with Ki > 0: xi' = i_ref - i = 0, so gear Km i = tau_a = Kp (q_ref - q) =
    m g l cos q (q by brentq), v = R_real i, and the integral holds what the nominal
    feedforward misses: Ki xi = (R_real - R_nominal) i."""
    Ki = 200.0
    traj = _current_loop_run(Ki)
    gear_km = PENDULUM_MOTOR["gear"] * PENDULUM_MOTOR["Km"]
    q_rest = brentq(lambda q: LOOP_KP * (SET_POINT - q) - _gravity(q), -1.0, 2.0)
    i_rest = _gravity(q_rest) / gear_km
    assert traj.controller_state_names == ["theta.i_error"]
    assert_agrees(traj.q[-1], [q_rest], 1e-8, "PI loop: q at rest", relative=False)
    assert_agrees(traj.actuator_state[-1], [i_rest], 1e-8, "PI loop: current")
    assert_agrees(traj.u[-1], [R_REAL * i_rest], 1e-8, "PI loop: voltage")
    expected_integral = (R_REAL - PENDULUM_MOTOR["R"]) * i_rest / Ki
    assert_agrees(traj.controller_state[-1], [expected_integral], 1e-7, "PI loop: integral")


@pytest.mark.slow
def test_the_proportional_current_loop_settles_at_the_closed_form_offset_of_a_wrong_resistance():
    """With Ki = 0 at rest: R_real i = R_nom i_ref + K (i_ref - i), i_ref = Kp (q_ref - q) /
    (gear Km), gear Km i = m g l cos q: one equation in q (brentq); the offset from the
    exact-model rest point is the loop's steady error."""
    traj = _current_loop_run(0.0)
    gear_km = PENDULUM_MOTOR["gear"] * PENDULUM_MOTOR["Km"]
    R0 = PENDULUM_MOTOR["R"]

    def balance(q):
        i_ref, i = LOOP_KP * (SET_POINT - q) / gear_km, _gravity(q) / gear_km
        return R0 * i_ref + CURRENT_GAIN * (i_ref - i) - R_REAL * i

    q_rest = brentq(balance, -1.0, 2.0)
    i_rest = _gravity(q_rest) / gear_km
    exact = brentq(lambda q: LOOP_KP * (SET_POINT - q) - _gravity(q), -1.0, 2.0)
    assert abs(q_rest - exact) > 1e-3  # the error the integral removes
    assert_agrees(traj.q[-1], [q_rest], 1e-8, "P loop: q at rest", relative=False)
    assert_agrees(traj.actuator_state[-1], [i_rest], 1e-8, "P loop: current")
    assert_agrees(traj.u[-1], [R_REAL * i_rest], 1e-8, "P loop: voltage")


@pytest.mark.slow
def test_at_its_voltage_limit_the_pi_loop_rests_where_the_saturated_current_balances_gravity():
    """A set point the motor cannot hold: v stays at the limit V, so at rest i = V / R_real
    and gear Km V / R_real = m g l cos q (q < 0, the stable root: arccos); the integral does
    not wind up (it stays where it started while the error pushes into the limit)."""
    limit = 4.0
    nominal = rd.actuated(pendulum(), [DCMotor(**PENDULUM_MOTOR, voltage_limit=limit)])
    real_motor = {**PENDULUM_MOTOR, "R": R_REAL, "voltage_limit": limit}
    real = rd.actuated(pendulum(), [DCMotor(**real_motor)])
    law = rd.control.PD(LOOP_KP, LOOP_KV, [1.2])
    loop = rd.control.CurrentLoop(nominal, law, gain=CURRENT_GAIN, integral_gain=200.0)
    traj = rd.simulate(real, [-0.3], [0.0], 12.0, dt=5e-3, controller=loop)
    i_rest = limit / R_REAL
    gear_km = PENDULUM_MOTOR["gear"] * PENDULUM_MOTOR["Km"]
    m_g_l = PENDULUM["m"] * PENDULUM["g"] * PENDULUM["l"]
    q_rest = -np.arccos(gear_km * i_rest / m_g_l)
    assert_agrees(traj.u, np.full_like(traj.u, limit), 0.0, "saturated loop: voltage")
    assert_agrees(traj.q[-1], [q_rest], 1e-7, "saturated loop: q at rest", relative=False)
    assert_agrees(traj.actuator_state[-1], [i_rest], 1e-7, "saturated loop: current")
    assert_agrees(
        traj.controller_state,
        np.zeros_like(traj.controller_state),
        0.0,
        "saturated loop: integral",
        relative=False,
    )


# --- 5. a user's actuator: a torque source with a first-order lag --------------------------------


class Lag(rd.actuators.Actuator):
    """A torque source with a lag: tau' = (u - tau) / T; the joint receives tau."""

    state_names = ("tau",)
    input_name = "tau_command"
    reflected_inertia = 0.0
    damping = 0.0

    def __init__(self, T):
        self.T = T

    def torque(self, qd, z, u):
        return z[0]

    def derivative(self, qd, z, u):
        return np.array([(u - z[0]) / self.T])

    def stored_energy(self, z):
        return 0.0


LAG = 0.05


def _lagged_elbow(law):
    """x = [q, qd, s]: the elbow with the lag's torque s on joint 1, law(t, q, qd) =
    (u1, tau2)."""

    def rhs(t, x):
        q, qd, s = x[:2], x[2:4], x[4]
        u = law(t, q, qd)
        return np.concatenate([qd, elbow_qdd(q, qd, np.array([s, u[1]])), [(u[0] - s) / LAG]])

    return rhs


def test_a_users_lag_on_the_elbow_follows_the_exponential_step_response_while_the_arm_moves():
    """The lag ignores the joint's motion, so under constant inputs its torque is
    u + (s0 - u) exp(-t / T) whatever the arm does; the arm follows the hand ODE."""
    plant = rd.actuated(rd.load("elbow"), [Lag(LAG), None])
    assert plant.actuator_state_names == ["theta1.tau"]
    u1, tau2, s0 = 25.0, 5.0, 3.0
    traj = rd.simulate(
        plant, [0.1, 0.2], [0, 0], 1.0, controller=lambda t, q, qd: [u1, tau2], actuator_state0=[s0]
    )
    step = u1 + (s0 - u1) * np.exp(-traj.t / LAG)
    assert_agrees(traj.actuator_state[:, 0], step, 1e-8, "lag step response")
    rhs = _lagged_elbow(lambda t, q, qd: (u1, tau2))
    oracle = solve_ivp(rhs, (0, 1.0), [0.1, 0.2, 0, 0, s0], t_eval=traj.t, **IVP).y.T
    assert np.abs(traj.q[-1] - traj.q[0]).max() > 0.5  # the arm did move
    assert_agrees(traj.q, oracle[:, :2], 1e-8, "lagged elbow, constant inputs: q", relative=False)


def test_a_users_lag_under_feedback_on_the_elbow_matches_the_hand_written_ode():
    plant = rd.actuated(rd.load("elbow"), [Lag(LAG), None])

    def law(t, q, qd):
        return np.array([30 * (0.5 - q[0]) - 8 * qd[0] + 20, 10 * (-0.3 - q[1]) - 3 * qd[1]])

    traj = rd.simulate(plant, [0.1, 0.2], [0, 0], 1.0, controller=law, actuator_state0=[3.0])
    oracle = solve_ivp(_lagged_elbow(law), (0, 1.0), [0.1, 0.2, 0, 0, 3.0], t_eval=traj.t, **IVP)
    assert_agrees(traj.q, oracle.y[:2].T, 1e-8, "lagged elbow, feedback: q", relative=False)
    assert_agrees(traj.actuator_state[:, 0], oracle.y[4], 1e-7, "lagged elbow, feedback: s")


def test_a_users_lag_on_a_pendulum_matches_its_hand_ode_in_simulate_batch_and_linearize(rng):
    """I theta'' = s - m g l cos(theta), s' = (u - s) / T, u = Kp (0.5 - theta) - Kv theta';
    linearized at any (theta, s, u): A = [[0, 1, 0], [m g l sin / I, 0, 1 / I], [0, 0, -1/T]],
    B = [0, 0, 1/T]."""
    plant = rd.actuated(pendulum(), [Lag(LAG)])
    inertia = PENDULUM["m"] * PENDULUM["l"] ** 2 + PENDULUM["I0"]

    def law(t, q, qd):
        return 40.0 * (0.5 - q) - 6.0 * qd

    def rhs(t, x):
        theta, rate, s = x
        u = law(t, theta, rate)
        return [rate, (s - _gravity(theta)) / inertia, (u - s) / LAG]

    Q0, QD0, S0 = rng.uniform(-1, 1, (3, 1)), rng.standard_normal((3, 1)), rng.uniform(0, 8, (3, 1))
    batch = rd.simulate_batch(plant, Q0, QD0, 1.0, controller=law, actuator_state0=S0)
    assert batch.failed == {}
    for b in range(3):
        x0 = [Q0[b, 0], QD0[b, 0], S0[b, 0]]
        oracle = solve_ivp(rhs, (0, 1.0), x0, t_eval=batch.t, **IVP).y.T
        assert_agrees(batch.q[b], oracle[:, :1], 1e-8, f"lagged pendulum row {b}: q", False)
        assert_agrees(batch.actuator_state[b], oracle[:, 2:], 1e-7, f"row {b}: s", False)
    theta, s, u = 0.7, 4.0, 6.0
    A, B = plant.linearize([theta], [0.0], [u], z0=[s])
    m_g_l = PENDULUM["m"] * PENDULUM["g"] * PENDULUM["l"]
    A_hand = [[0, 1, 0], [m_g_l * np.sin(theta) / inertia, 0, 1 / inertia], [0, 0, -1 / LAG]]
    assert_agrees(A, A_hand, 1e-8, "lagged pendulum: A")
    assert_agrees(B, [[0], [0], [1 / LAG]], 1e-8, "lagged pendulum: B")
