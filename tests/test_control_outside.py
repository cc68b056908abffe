"""The control schemes' new surface against references outside robodyn's code paths.

- The elbow's reference regressor Y(q, qd, qd_r, qdd_r), derived here with sympy from the
  energies of two general rigid bodies (10 inertial parameters each, in robodyn's layout) moving
  in the vertical plane: M(theta) from the kinetic energy, the Christoffel C from M's
  derivatives, G from the potential, the joints' damping, Coulomb friction and armature.
- ur5 against MuJoCo: M (mj_fullM), the bias h(qd) + G (qfrc_bias); the Christoffel C(q, qd) qd_r
  by polarizing MuJoCo's quadratic h (C(q, a) b is symmetric in a, b for the Christoffel C), and
  the skew symmetry of Mdot - 2C with Mdot from finite differences of MuJoCo's M.
- PassivityBased and SlotineLi closed loops written by hand on the sympy elbow and integrated by
  ``scipy.integrate.solve_ivp``; their Lyapunov identities along the runs.
- Robust on a one-joint vertical slider, whose steady state is a closed form.

No oracle here calls robodyn: robodyn only builds and runs what is checked.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import cumulative_simpson, solve_ivp
from test_against_outside import assert_agrees, mujoco_model, mujoco_terms

import robodyn as rd
from robodyn.actuators import DCMotor

IVP = {"method": "DOP853", "rtol": 1e-11, "atol": 1e-11}
#: The elbow of the regressor checks: not the defaults, and with joint friction of each kind.
SHAPE = {"m1": 1.3, "m2": 0.8, "a1": 0.7, "a2": 0.5}
G0 = 9.81


# --- the elbow by hand: two rigid bodies in the vertical plane ---------------------------------


def _body_symbols(name):
    """m, m c (3), the inertia at the body's frame (xx, xy, yy, xz, yz, zz): robodyn's order."""
    return sp.symbols(
        f"{name}_m {name}_mcx {name}_mcy {name}_mcz {name}_Ixx {name}_Ixy "
        f"{name}_Iyy {name}_Ixz {name}_Iyz {name}_Izz"
    )


def _rz(angle):
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@cache
def elbow_by_hand(a1):
    """NumPy functions of the elbow whose second joint sits a1 [m] along link 1 (theta1 from the
    horizontal, theta2 relative, gravity -g along the plane's y, both axes the plane's z):

    Y(q, qd, qd_r, qdd_r, sgn) (2, 26) with Y theta = M qdd_r + C(q, qd) qd_r + G + F(qd), sgn the
    sign of qd (the Coulomb columns); M(q, theta), C(q, qd, theta), G(q, theta)."""
    q, qd = sp.symbols("q1 q2"), sp.symbols("qd1 qd2")
    qd_r, qdd_r, sgn = sp.symbols("qr1 qr2"), sp.symbols("ar1 ar2"), sp.symbols("sg1 sg2")
    bodies = [_body_symbols("b1"), _body_symbols("b2")]
    joints = [sp.symbols(f"d{i} f{i} J{i}") for i in (1, 2)]
    theta = [*bodies[0], *bodies[1], *joints[0], *joints[1]]
    rotations = [_rz(q[0]), _rz(q[0] + q[1])]
    origins = [sp.zeros(3, 1), rotations[0] * sp.Matrix([a1, 0, 0])]
    rates = [qd[0], qd[0] + qd[1]]
    T, P = 0, 0
    for (m, mcx, mcy, mcz, xx, xy, yy, xz, yz, zz), R, p, w in zip(
        bodies, rotations, origins, rates, strict=True
    ):
        mc = sp.Matrix([mcx, mcy, mcz])
        inertia = sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        omega = sp.Matrix([0, 0, w])  # in the body's axes
        v = R.T * sp.Matrix([sum(sp.diff(pk, qi) * vi for qi, vi in zip(q, qd)) for pk in p])
        # T = 1/2 m v.v + v.(omega x m c) + 1/2 omega^T I_o omega, in the body's axes
        T += m * v.dot(v) / 2 + v.dot(omega.cross(mc)) + (omega.T * inertia * omega)[0] / 2
        P += G0 * (m * p[1] + (R * mc)[1])  # gravity -g along the plane's y
    M = sp.Matrix(2, 2, lambda i, j: sp.expand(sp.diff(T, qd[i], qd[j])))
    M += sp.diag(joints[0][2], joints[1][2])  # armature
    # c_ijk = 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i), C_ij = sum_k c_ijk qd_k
    C = sp.Matrix(
        2,
        2,
        lambda i, j: sum(
            (sp.diff(M[i, j], q[k]) + sp.diff(M[i, k], q[j]) - sp.diff(M[j, k], q[i])) / 2 * qd[k]
            for k in range(2)
        ),
    )
    G = sp.Matrix([sp.diff(P, qi) for qi in q])
    F = sp.Matrix([joints[i][0] * qd[i] + joints[i][1] * sgn[i] for i in range(2)])
    tau = M * sp.Matrix(qdd_r) + C * sp.Matrix(qd_r) + G + F
    Y = tau.jacobian(theta)
    assert not any(s in Y.free_symbols for s in theta)  # linear in the parameters

    def numeric(args, expression):
        f = sp.lambdify(args, expression, "numpy", cse=True)
        return lambda *values: np.array(f(*values), dtype=float)

    mf = numeric((q, theta), M)
    cf = numeric((q, qd, theta), C)
    gf = numeric((q, theta), G)
    return numeric((q, qd, qd_r, qdd_r, sgn), Y), mf, cf, lambda q, t: gf(q, t).ravel()


def elbow_parameters(m1, m2, a1, a2, damping=(0.0, 0.0), friction=(0.0, 0.0), payload=0.0):
    """theta of point masses m1 at (a1, 0, 0) of link 1 and m2 + payload at (a2, 0, 0) of link 2,
    written from the definitions: m, m c, and the inertia m (|c|^2 1 - c c^T) at the frame."""
    theta = []
    for m, a in ((m1, a1), (m2 + payload, a2)):
        theta += [m, m * a, 0.0, 0.0, 0.0, 0.0, m * a * a, 0.0, 0.0, m * a * a]
    for d, f in zip(damping, friction, strict=True):
        theta += [d, f, 0.0]
    return np.array(theta)


def hand_Y(q, qd, qd_r, qdd_r, a1=SHAPE["a1"]):
    return elbow_by_hand(a1)[0](q, qd, qd_r, qdd_r, np.sign(qd))


# --- 1a. the reference regressor on the elbow ------------------------------------------------


def test_elbow_reference_regressor_is_the_christoffel_form_of_the_hand_lagrangian(rng):
    damping, friction = (0.3, 0.15), (0.2, 0.4)
    arm = rd.arms.elbow(**SHAPE, damping=damping, friction=friction)
    theta = elbow_parameters(**SHAPE, damping=damping, friction=friction)
    assert_agrees(arm.parameters(), theta, 1e-14, "elbow parameters()")
    _, M, C, G = elbow_by_hand(SHAPE["a1"])
    for _ in range(6):
        q, qd, qd_r, qdd_r = rng.uniform(-3, 3, 2), *rng.standard_normal((3, 2))
        Y = arm.reference_regressor(q, qd, qd_r, qdd_r)
        assert_agrees(Y, hand_Y(q, qd, qd_r, qdd_r), 1e-12, "elbow Y (2, 26)")
        F = np.multiply(damping, qd) + np.multiply(friction, np.sign(qd))
        tau = M(q, theta) @ qdd_r + C(q, qd, theta) @ qd_r + G(q, theta) + F
        assert_agrees(Y @ theta, tau, 1e-12, "elbow Y theta = M qdd_r + C qd_r + G + F")
        assert_agrees(arm.C(q, qd), C(q, qd, theta), 1e-12, "elbow arm.C: Christoffel")
        # the symmetry the implementation's polarization rests on: C(q, a) b = C(q, b) a
        assert_agrees(C(q, qd, theta) @ qd_r, C(q, qd_r, theta) @ qd, 1e-12, "C(a) b = C(b) a")
        regressor = arm.regressor(q, qd, qdd_r)
        assert_agrees(arm.reference_regressor(q, qd, qd, qdd_r), regressor, 1e-12, "qd_r = qd")
        heavy = elbow_parameters(**SHAPE, damping=damping, friction=friction, payload=2.0)
        assert_agrees(arm.with_payload(2.0).parameters(), heavy, 1e-14, "payload parameters")
        tau = M(q, heavy) @ qdd_r + C(q, qd, heavy) @ qd_r + G(q, heavy) + F
        assert_agrees(Y @ arm.with_payload(2.0).parameters(), tau, 1e-12, "Y theta, 2 kg payload")


def test_a_wrong_christoffel_form_would_fail_the_elbow_check(rng):
    """C^T in place of C keeps Mdot - 2C skew-symmetric but is not the Christoffel form: the
    elbow check above would see it."""
    arm = rd.arms.elbow(**SHAPE)
    theta = arm.parameters()
    _, M, C, G = elbow_by_hand(SHAPE["a1"])
    q, qd, qd_r, qdd_r = rng.uniform(-3, 3, 2), *rng.standard_normal((3, 2))
    wrong = M(q, theta) @ qdd_r + C(q, qd, theta).T @ qd_r + G(q, theta)
    error = np.abs(arm.reference_regressor(q, qd, qd_r, qdd_r) @ theta - wrong).max()
    assert error > 1e-3, error


# --- 1b. the reference regressor on ur5 against MuJoCo ---------------------------------------


def mujoco_M(model, q):
    """MuJoCo's M(q) (mj_fullM), (n, n)."""
    return mujoco_terms(model, q, np.zeros(model.nv), np.zeros(model.nv))[0]


def mujoco_bias(model, q, v):
    """MuJoCo's qfrc_bias at (q, v): C(q, v) v + G(q), (n,)."""
    return mujoco_terms(model, q, v, np.zeros(model.nv))[1]


def polarized(model, q, a, b):
    """C(q, a) b = (h(a + b) - h(a - b)) / 4 of MuJoCo's quadratic h(v) = C(q, v) v (G cancels)."""
    return (mujoco_bias(model, q, a + b) - mujoco_bias(model, q, a - b)) / 4


def test_ur5_reference_regressor_matches_mujocos_polarized_bias_and_skew_symmetry(rng):
    """MuJoCo's h(v) = bias(q, v) - G(q) = C(q, v) v is quadratic in v, so its polarization
    (h(a + b) - h(a - b)) / 4 is the symmetric bilinear form C(q, a) b of the Christoffel C; that
    it is this C is checked too: its matrix C_mj satisfies C_mj + C_mj^T = Mdot, Mdot from
    central differences of mj_fullM along qd."""
    base = rd.load("ur5")
    n = base.n
    damping, armature = np.linspace(0.2, 0.7, n), np.linspace(0.05, 0.3, n)
    payload = (2.0, (0.01, -0.02, 0.04))
    arms = {
        "ur5": (base, {}),
        "ur5 + payload + joints": (
            base.with_joint_dynamics(damping=damping, armature=armature).with_payload(*payload),
            {"payloads": [(*payload, "tool0")], "damping": damping, "armature": armature},
        ),
    }
    # a plant of DC motors without inductance: gear^2 Jm of armature, gear^2 (Bm + Km Kb / R)
    # of viscous damping (MuJoCo's joint armature and damping)
    gears = np.linspace(20.0, 60.0, n)
    motors = [DCMotor(Km=0.05, Kb=0.06, R=1.5, Jm=2e-5, Bm=1e-5, gear=g) for g in gears]
    arms["ur5 plant + payload"] = (
        rd.actuated(base.with_payload(*payload), motors),
        {
            "payloads": [(*payload, "tool0")],
            "damping": gears**2 * (1e-5 + 0.05 * 0.06 / 1.5),
            "armature": gears**2 * 2e-5,
        },
    )
    eye = np.eye(n)
    for label, (arm, extras) in arms.items():
        model = mujoco_model(base.urdf, base.joint_names, **extras)
        theta = arm.parameters()
        F = extras.get("damping", np.zeros(n))  # viscous: F(qd) = F * qd
        rows = []
        for _ in range(3):
            q = rng.uniform(-np.pi, np.pi, n)
            qd, qd_r, qdd_r = rng.standard_normal((3, n))

            M_mj, G_mj = mujoco_M(model, q), mujoco_bias(model, q, 0 * qd)
            expected = M_mj @ qdd_r + polarized(model, q, qd, qd_r) + G_mj + F * qd
            Y = arm.reference_regressor(q, qd, qd_r, qdd_r)
            assert_agrees(Y @ theta, expected, 1e-8, f"{label}: Y theta vs MuJoCo")
            same = M_mj @ qdd_r + mujoco_bias(model, q, qd) + F * qd  # qd_r = qd: M qdd + bias
            assert_agrees(
                arm.reference_regressor(q, qd, qd, qdd_r) @ theta, same, 1e-8, f"{label}: qd_r=qd"
            )
            C_mj = np.column_stack([polarized(model, q, qd, e) for e in eye])
            step = 1e-6
            Mdot = (mujoco_M(model, q + step * qd) - mujoco_M(model, q - step * qd)) / (2 * step)
            assert_agrees(C_mj + C_mj.T, Mdot, 1e-7, f"{label}: MuJoCo C + C^T = Mdot")
            # robodyn's C column by column from Y alone: Y(q, qd, e_j, 0) - Y(q, qd, 0, 0)
            zero = np.zeros(n)
            rest = arm.reference_regressor(q, qd, zero, zero) @ theta
            C_rd = np.column_stack(
                [arm.reference_regressor(q, qd, e, zero) @ theta - rest for e in eye]
            )
            assert_agrees(C_rd, C_mj, 1e-8, f"{label}: C(q, qd) from Y vs MuJoCo")
            skew = Mdot - 2 * C_rd
            assert_agrees(skew, -skew.T, 1e-7, f"{label}: Mdot - 2C skew", relative=False)
            assert_agrees(rest, G_mj + F * qd, 1e-8, f"{label}: Y(q, qd, 0, 0) theta = G + F")
            rows.append((q, qd, qd_r, qdd_r, expected))
        Q, QD, QD_R, QDD_R, expected = (np.array(x) for x in zip(*rows, strict=True))
        stacked = arm.reference_regressor(Q, QD, QD_R, QDD_R)
        assert stacked.shape == (3, n, len(theta))
        assert_agrees(stacked @ theta, expected, 1e-8, f"{label}: stacked rows vs MuJoCo")


# --- 2. PassivityBased and SlotineLi against hand-written closed loops -----------------------

LAMBDA, KD, GAMMA = 5.0, 20.0, 2.0
TRUE = {"m1": 1.0, "m2": 2.0, "a1": 1.0, "a2": 1.0}  # rd.arms.elbow(m2=2)
NOMINAL = {"m1": 1.0, "m2": 1.0, "a1": 1.0, "a2": 1.0}  # rd.arms.elbow()


def reference(t):
    """(q_d, qd_d, qdd_d), written by hand."""
    q_d = np.array([0.3 + 0.5 * np.sin(2 * t), -0.4 + 0.6 * np.cos(1.5 * t)])
    qd_d = np.array([1.0 * np.cos(2 * t), -0.9 * np.sin(1.5 * t)])
    return q_d, qd_d, np.array([-2.0 * np.sin(2 * t), -1.35 * np.cos(1.5 * t)])


def sliding_by_hand(t, q, qd):
    q_d, qd_d, qdd_d = reference(t)
    e, e_dot = q_d - q, qd_d - qd
    qd_r, qdd_r = qd_d + LAMBDA * e, qdd_d + LAMBDA * e_dot
    return e, e_dot, qd_r, qdd_r, qd - qd_r


def elbow_qdd(q, qd, tau, theta):
    _, M, C, G = elbow_by_hand(1.0)
    return np.linalg.solve(M(q, theta), tau - C(q, qd, theta) @ qd - G(q, theta))


def hand_loop(theta_true, theta_model, adaptive):
    """x' of the closed loop, x = (q, qd[, theta_hat]): tau = Y theta_hat - Kd s and
    theta_hat' = -Gamma Y^T s (adaptive), else tau = Y theta_model - Kd s."""

    def rhs(t, x):
        q, qd = x[:2], x[2:4]
        _, _, qd_r, qdd_r, s = sliding_by_hand(t, q, qd)
        Y = hand_Y(q, qd, qd_r, qdd_r, a1=1.0)
        estimate = x[4:] if adaptive else theta_model
        tau = Y @ estimate - KD * s
        rest = [-GAMMA * Y.T @ s] if adaptive else []
        return np.concatenate([qd, elbow_qdd(q, qd, tau, theta_true), *rest])

    return rhs


def derivative(values, dt):
    """dV/dt at the interior samples (all but two at each end), 4th-order central differences."""
    v = np.asarray(values)
    return (-v[4:] + 8 * v[3:-1] - 8 * v[1:-3] + v[:-4]) / (12 * dt)


DURATION, DT = 2.0, 1e-3
#: relative tolerance of the 4th-order differences of V at DT (their truncation error)
FD = 5e-6
Q0, QD0 = np.array([0.1, 0.0]), np.array([0.4, 0.5])


@cache
def slotine_li_runs():
    true, nominal = rd.arms.elbow(m2=2.0), rd.arms.elbow()
    law = rd.control.SlotineLi(nominal, reference, Lambda=LAMBDA, Kd=KD, Gamma=GAMMA)
    adaptive = rd.simulate(true, Q0, QD0, DURATION, dt=DT, controller=law, **IVP)
    rk4 = rd.simulate(true, Q0, QD0, DURATION, dt=DT, controller=law)
    theta0 = elbow_parameters(**NOMINAL)
    x0 = np.concatenate([Q0, QD0, theta0])
    rhs = hand_loop(elbow_parameters(**TRUE), None, adaptive=True)
    oracle = solve_ivp(rhs, (0, DURATION), x0, t_eval=adaptive.t, **IVP).y.T
    return true, law, adaptive, rk4, oracle, rk4_by_hand(rhs, x0, adaptive.t)


def rk4_by_hand(rhs, x0, t):
    """The classical RK4 on the samples t (fixed step), the controller state stepped with the
    arm's: rows x(t_k)."""
    x = [np.asarray(x0, dtype=float)]
    for t0, t1 in zip(t[:-1], t[1:], strict=True):
        h, y = t1 - t0, x[-1]
        k1 = rhs(t0, y)
        k2 = rhs(t0 + h / 2, y + h / 2 * k1)
        k3 = rhs(t0 + h / 2, y + h / 2 * k2)
        k4 = rhs(t1, y + h * k3)
        x.append(y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    return np.array(x)


@pytest.mark.slow
def test_slotine_li_on_the_heavier_elbow_follows_the_hand_written_adaptive_loop():
    """DOP853 against solve_ivp's DOP853 of the hand loop; RK4 against the same RK4 steps of
    the hand loop (the Coulomb columns sign(qd) jump where qd crosses 0, where any fixed step
    is first order: RK4 at 1 ms is 9e-7 rad and 3e-4 in theta_hat from the exact run)."""
    true, law, adaptive, rk4, oracle, stepped = slotine_li_runs()
    assert_agrees(true.parameters(), elbow_parameters(**TRUE), 1e-14, "true parameters")
    assert np.abs(oracle[-1, 4:] - oracle[0, 4:]).max() > 0.05  # the estimate moved
    assert_agrees(adaptive.q, oracle[:, :2], 1e-8, "Slotine-Li, DOP853: q", relative=False)
    assert_agrees(adaptive.qd, oracle[:, 2:4], 1e-8, "Slotine-Li, DOP853: qd", relative=False)
    assert_agrees(adaptive.controller_state, oracle[:, 4:], 1e-8, "DOP853: theta_hat", False)
    assert_agrees(rk4.q, stepped[:, :2], 1e-10, "Slotine-Li, RK4 1 ms: q", relative=False)
    assert_agrees(rk4.qd, stepped[:, 2:4], 1e-10, "Slotine-Li, RK4 1 ms: qd", relative=False)
    assert_agrees(rk4.controller_state, stepped[:, 4:], 1e-10, "RK4: theta_hat", False)
    assert_agrees(rk4.q, oracle[:, :2], 1e-5, "Slotine-Li, RK4 1 ms vs exact: q", False)


@pytest.mark.slow
def test_slotine_li_lyapunov_decreases_at_exactly_minus_s_kd_s():
    true, law, traj, *_ = slotine_li_runs()
    runs = list(zip(traj.t, traj.q, traj.qd, traj.controller_state, strict=True))
    slides = np.array([sliding_by_hand(t, q, qd)[4] for t, q, qd, _ in runs])
    rate = -KD * np.sum(slides * slides, axis=1)
    V = np.array([law.lyapunov(t, q, qd, z, parameters=true.parameters()) for t, q, qd, z in runs])
    # the differences' truncation error, dt^4 V^(5) / 30, peaks in the first fast milliseconds
    assert_agrees(derivative(V, DT), rate[2:-2], FD, "Slotine-Li dV/dt vs -s^T Kd s")
    integral = cumulative_simpson(rate, x=traj.t, initial=0.0)
    assert_agrees(V - V[0], integral, 1e-6, "Slotine-Li V(t) - V(0) vs -int s^T Kd s")
    # V by hand: 1/2 s^T M s + 1/2 |theta_hat - theta|^2 / Gamma
    _, M, _, _ = elbow_by_hand(1.0)
    theta = elbow_parameters(**TRUE)
    mine = [
        0.5 * s @ M(q, theta) @ s + 0.5 * np.sum((z - theta) ** 2) / GAMMA
        for (t, q, qd, z), s in zip(runs, slides, strict=True)
    ]
    assert_agrees(V, mine, 1e-12, "Slotine-Li V vs by hand")
    # with the nominal parameters in place of the true ones the identity fails
    wrong = [law.lyapunov(t, q, qd, z, parameters=law.estimate) for t, q, qd, z in runs]
    miss = np.abs(derivative(wrong, DT) - rate[2:-2]).max() / np.abs(rate).max()
    print(f"Slotine-Li dV/dt with the nominal parameters misses by {miss:.2e} (relative)")
    assert miss > 100 * FD


@pytest.mark.parametrize("exact", [True, False], ids=["exact model", "nominal model"])
@pytest.mark.slow
def test_passivity_based_follows_the_hand_loop_and_its_lyapunov_identity(exact):
    """On the exact model V' = -(e_dot^T Kd e_dot + e^T Lambda Kd Lambda e) for the law's V, and
    d/dt (1/2 s^T M s) = -s^T Kd s + s^T Y (theta_0 - theta) in general (0 mismatch if exact)."""
    true = rd.arms.elbow(m2=2.0)
    nominal = true if exact else rd.arms.elbow()
    theta, theta_0 = elbow_parameters(**TRUE), elbow_parameters(**(TRUE if exact else NOMINAL))
    law = rd.control.PassivityBased(nominal, reference, Lambda=LAMBDA, Kd=KD)
    traj = rd.simulate(true, Q0, QD0, DURATION, dt=DT, controller=law, **IVP)
    rhs = hand_loop(theta, theta_0, adaptive=False)
    oracle = solve_ivp(rhs, (0, DURATION), np.concatenate([Q0, QD0]), t_eval=traj.t, **IVP).y.T
    assert_agrees(traj.q, oracle[:, :2], 1e-8, "PassivityBased, DOP853: q", relative=False)
    assert_agrees(traj.qd, oracle[:, 2:], 1e-8, "PassivityBased, DOP853: qd", relative=False)
    _, M, _, _ = elbow_by_hand(1.0)
    states = list(zip(traj.t, traj.q, traj.qd, strict=True))
    parts = [sliding_by_hand(t, q, qd) for t, q, qd in states]
    kinetic = [0.5 * p[4] @ M(q, theta) @ p[4] for (_, q, _), p in zip(states, parts)]
    mismatch = [
        p[4] @ hand_Y(q, qd, p[2], p[3], a1=1.0) @ (theta_0 - theta)
        for (_, q, qd), p in zip(states, parts, strict=True)
    ]
    rate = np.array([-KD * p[4] @ p[4] for p in parts]) + mismatch
    assert_agrees(derivative(kinetic, DT), rate[2:-2], FD, "d/dt 1/2 s^T M s")
    if exact:
        assert np.abs(mismatch).max() == 0.0
        V = [law.lyapunov(t, q, qd) for t, q, qd in states]
        expected = [-KD * (p[1] @ p[1] + LAMBDA**2 * p[0] @ p[0]) for p in parts]
        assert_agrees(derivative(V, DT), expected[2:-2], FD, "PassivityBased dV/dt")
    else:
        assert np.abs(mismatch).max() > 1.0  # the heavier link is felt


# --- 3. Robust on a one-joint vertical slider: the steady state by hand ----------------------

SLIDER = """<robot name="slider">
  <link name="base"/>
  <link name="carriage">
    <inertial><origin xyz="0 0 0"/><mass value="{m}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="h" type="prismatic"><parent link="base"/><child link="carriage"/>
    <axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1000" velocity="10"/></joint>
</robot>"""


@pytest.mark.slow
def test_robust_on_a_vertical_slider_settles_at_the_hand_steady_state_within_its_bound():
    """m h'' + m g = tau, the model m_0: the model error is (m - m_0)(qdd_r + g). With a set
    point, at rest s = -Lambda e and inside the layer 0 = -Kd s - rho s / epsilon - (m - m_0) g,
    so s = -(m - m_0) g / (Kd + rho / epsilon): delta = epsilon rho / (rho + epsilon Kd) when
    the error reaches rho; here M is constant (m1 = m2), so the ultimate bound on |s| is delta."""
    m, m_0, goal = 3.0, 2.0, np.array([0.2])
    Lambda, Kd, epsilon = 4.0, 10.0, 0.05
    rho = 1.2 * (m - m_0) * G0  # covers (m - m_0) |qdd_r + g| along the run (checked)
    true, nominal = (rd.Manipulator(SLIDER.format(m=v), name="slider") for v in (m, m_0))
    law = rd.control.Robust(nominal, goal, Lambda=Lambda, Kd=Kd, bound=rho, boundary_layer=epsilon)
    traj = rd.simulate(true, [0.0], [0.0], 6.0, dt=1e-3, controller=law, **IVP)
    assert law.check(traj, true).ok
    s_end = float(traj.qd[-1, 0] - Lambda * (goal[0] - traj.q[-1, 0]))
    s_hand = -(m - m_0) * G0 / (Kd + rho / epsilon)
    assert_agrees(s_end, s_hand, 1e-6, "Robust: steady |s| vs hand")
    e_end = float(goal[0] - traj.q[-1, 0])
    assert_agrees(e_end, -s_hand / Lambda, 1e-6, "Robust: steady e vs hand")
    bound = law.ultimate_bound(true)
    delta = epsilon * rho / (rho + epsilon * Kd)
    assert_agrees(bound["s"], delta, 1e-12, "Robust: ultimate bound s = delta (m1 = m2)")
    assert_agrees(bound["e"], delta / Lambda, 1e-12, "Robust: ultimate bound e")
    late = traj.t >= 3.0
    s_late = np.abs(traj.qd[late, 0] - Lambda * (goal[0] - traj.q[late, 0]))
    assert s_late.max() <= bound["s"]
    ratio = abs(s_hand) / bound["s"]
    print(f"Robust: |s| at rest / ultimate bound = {ratio:.3f} (hand worst case: 1 at rho)")
    assert 0.5 < ratio <= 1.0
    # the worst case the bound is for: a model error of exactly rho (a push of rho) ends at delta
    push = rd.simulate(
        nominal, [0.0], [0.0], 6.0, dt=1e-3, controller=law, disturbance=lambda t: [-rho], **IVP
    )
    s_push = float(push.qd[-1, 0] - Lambda * (goal[0] - push.q[-1, 0]))
    assert_agrees(abs(s_push), delta, 1e-6, "Robust: |s| under a push of rho vs delta")


def robust_sliding(t, q, qd, goal, Lambda):
    """(e, e_dot, qd_r, qdd_r, s) for a set point."""
    e, e_dot = goal - q, -qd
    return e, e_dot, Lambda * e, Lambda * e_dot, qd - Lambda * e


@pytest.mark.slow
def test_robust_on_the_heavier_elbow_settles_at_the_hand_steady_state_within_its_bound():
    """At rest (qd = 0, qdd_r = 0, C(q, 0) = 0) the model error is G(q) - G_0(q), and inside the
    layer s = -(G - G_0)(q) / (Kd + rho / epsilon), G from the hand energies. The ultimate
    bound's sqrt(m2 / m1) (M's eigenvalue extremes over the joint range) makes it loose here."""
    goal, Lambda, Kd, epsilon = np.array([0.5, -0.3]), 4.0, 10.0, 0.05
    _, _, _, G = elbow_by_hand(1.0)
    theta, theta_0 = elbow_parameters(**TRUE), elbow_parameters(**NOMINAL)
    rho = 1.5 * np.linalg.norm(G(goal, theta) - G(goal, theta_0))
    true, nominal = rd.arms.elbow(m2=2.0), rd.arms.elbow()
    law = rd.control.Robust(nominal, goal, Lambda=Lambda, Kd=Kd, bound=rho, boundary_layer=epsilon)
    traj = rd.simulate(true, goal, [0.0, 0.0], 8.0, dt=1e-3, controller=law, **IVP)
    assert law.check(traj, true).ok
    q = traj.q[-1]
    s_end = traj.qd[-1] - Lambda * (goal - q)
    s_hand = -(G(q, theta) - G(q, theta_0)) / (Kd + rho / epsilon)
    assert_agrees(s_end, s_hand, 1e-6, "Robust elbow: s at rest vs hand")
    bound = law.ultimate_bound(true)
    s_late = np.linalg.norm(traj.qd - Lambda * (goal - traj.q), axis=1)[traj.t >= 4.0]
    e_late = np.linalg.norm(goal - traj.q, axis=1)[traj.t >= 4.0]
    assert s_late.max() <= bound["s"] and e_late.max() <= bound["e"]
    ratio = s_late.max() / bound["s"]
    print(
        f"Robust elbow: late |s| / ultimate bound = {ratio:.3f}, / delta = "
        f"{s_late.max() / bound['delta']:.3f}, sqrt(m2 / m1) = "
        f"{np.sqrt(bound['m2'] / bound['m1']):.2f}"
    )
    assert 0.01 < ratio < 1.0
    # V = 1/2 s^T M s of the true arm: V' = -s^T Kd s - rho s^T sat(s / epsilon)
    # - s^T Y (theta - theta_0), exactly (s stays inside the layer here)
    samples = list(zip(traj.t, traj.q, traj.qd, strict=True))
    V = [law.lyapunov(t, q, qd, None, parameters=true.parameters()) for t, q, qd in samples]
    rate = []
    for t, q, qd in samples:
        _, _, qd_r, qdd_r, s = robust_sliding(t, q, qd, goal, Lambda)
        v = rho * s / max(np.linalg.norm(s), epsilon)
        Y = hand_Y(q, qd, qd_r, qdd_r, a1=1.0)
        rate.append(-Kd * s @ s - s @ v - s @ Y @ (theta - theta_0))
    # after the layer's fast mode (rate rho / (epsilon m), ~3000/s) has died out: 1 ms samples
    # do not resolve it
    settled = traj.t[2:-2] >= 0.02
    got, expected = derivative(V, 1e-3)[settled], np.array(rate[2:-2])[settled]
    assert_agrees(got, expected, FD, "Robust elbow: dV/dt")
