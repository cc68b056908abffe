"""SlotineLi: built on the nominal model and run on a different plant, it tracks where computed
torque on the same wrong model does not; its Lyapunov function (with the true parameters) never
increases and its derivative is the proof's -s^T Kd s; the estimate stays inside the ball V(0)
allows; projection keeps it physical; bad arguments."""

import warnings

import numpy as np
import pytest

import robodyn as rd
from robodyn.errors import InputError

LAMBDA, KD, GAMMA = 5.0, 50.0, 10.0


@pytest.fixture(scope="module")
def elbow():
    return rd.load("elbow")


@pytest.fixture(scope="module")
def heavy():
    return rd.arms.elbow(m2=2)


@pytest.fixture(scope="module")
def reference():
    return rd.trajectory.sinusoid([0.3, -0.2], [0.8, 0.8], [0.5, 0.8])


def _tracking_error(reference, traj):
    return np.abs(np.array([reference(t)[0] for t in traj.t]) - traj.q).max(axis=1)


def _sliding(reference, traj, Lambda):
    desired = [reference(t) for t in traj.t]
    q_d, qd_d = np.array([d[0] for d in desired]), np.array([d[1] for d in desired])
    return traj.qd - qd_d - Lambda * (q_d - traj.q)


@pytest.fixture(scope="module")
def adaptive_run(elbow, heavy, reference):
    controller = rd.control.SlotineLi(elbow, reference, LAMBDA, KD, GAMMA)
    q0, qd0, _ = reference(0.0)
    traj = rd.simulate(heavy, q0, qd0, 12.0, dt=2e-3, controller=controller)
    return controller, traj


@pytest.mark.slow
def test_slotine_li_on_the_nominal_elbow_tracks_a_heavier_one_ten_times_better_than_computed_torque(
    elbow, heavy, reference, adaptive_run
):
    controller, traj = adaptive_run
    computed = rd.control.ComputedTorque(elbow, reference, LAMBDA**2, 2 * LAMBDA)
    q0, qd0, _ = reference(0.0)
    wrong = rd.simulate(heavy, q0, qd0, 12.0, dt=2e-3, controller=computed)
    last = slice(-1000, None)  # the last 2 s
    adaptive, fixed = (
        _tracking_error(reference, traj)[last].max(),
        _tracking_error(reference, wrong)[last].max(),
    )
    assert adaptive < 2e-3
    assert adaptive < fixed / 10


def test_slotine_li_estimate_stays_in_the_ball_its_lyapunov_function_allows(heavy, adaptive_run):
    controller, traj = adaptive_run
    truth = heavy.parameters()
    V0 = controller.lyapunov(0.0, traj.q[0], traj.qd[0], traj.controller_state[0], truth)
    distance = np.linalg.norm(traj.controller_state - truth, axis=1)
    assert distance[0] > 0.5  # it starts wrong
    assert distance.max() <= np.sqrt(2 * GAMMA * V0) * (1 + 1e-6)


@pytest.fixture(scope="module")
def fine_run(elbow, heavy, reference):
    controller = rd.control.SlotineLi(elbow, reference, LAMBDA, 20.0, GAMMA)
    traj = rd.simulate(heavy, [0.6, 0.1], [0.0, 0.0], 3.0, dt=1e-3, controller=controller)
    V = np.array(
        [
            controller.lyapunov(t, q, qd, z, heavy.parameters())
            for t, q, qd, z in zip(traj.t, traj.q, traj.qd, traj.controller_state)
        ]
    )
    return traj, V


@pytest.mark.slow
def test_slotine_li_lyapunov_function_with_the_true_parameters_never_increases(fine_run):
    _, V = fine_run
    assert V[0] > 1.0
    assert np.diff(V).max() <= 1e-7 * V[0]
    assert V[-1] < V[0] / 2


def test_slotine_li_lyapunov_derivative_is_minus_s_kd_s(reference, fine_run):
    traj, V = fine_run
    s = _sliding(reference, traj, LAMBDA)
    measured = (V[2:] - V[:-2]) / (2 * (traj.t[1] - traj.t[0]))
    proof = -(20.0 * s**2).sum(axis=1)[1:-1]
    later = slice(20, None)  # after the first 20 ms, where s changes too fast for differences
    np.testing.assert_allclose(
        measured[later], proof[later], rtol=2e-3, atol=1e-3 * np.abs(proof).max()
    )


def test_slotine_li_with_the_true_estimate_is_passivity_based_and_stops_adapting_at_s_zero(
    elbow, heavy, reference
):
    adaptive = rd.control.SlotineLi(elbow, reference, [3.0, 4.0], 9.0, 2.0)
    known = rd.control.PassivityBased(heavy, reference, [3.0, 4.0], 9.0)
    rng = np.random.default_rng(0)
    truth = heavy.parameters()
    for t in rng.uniform(0, 3, 4):
        q, qd = rng.normal(size=2), rng.normal(size=2)
        tau, zdot = adaptive.evaluate(t, q, qd, truth)
        np.testing.assert_allclose(tau, known(t, q, qd), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(tau, adaptive.output(t, q, qd, truth), rtol=1e-14)
        np.testing.assert_allclose(zdot, adaptive.derivative(t, q, qd, truth), rtol=1e-14)
        q_d, qd_d, _ = reference(t)
        qd_on_surface = qd_d + np.array([3.0, 4.0]) * (q_d - q)  # s = 0
        assert np.abs(adaptive.derivative(t, q, qd_on_surface, truth)).max() < 1e-12


def test_slotine_li_gamma_as_scalar_vector_and_matrix_agree(elbow, reference):
    p = len(elbow.parameters())
    rng = np.random.default_rng(1)
    weights = rng.uniform(0.5, 2.0, p)
    by_vector = rd.control.SlotineLi(elbow, reference, 2.0, 3.0, weights)
    by_matrix = rd.control.SlotineLi(elbow, reference, 2.0, 3.0, np.diag(weights))
    scalar = rd.control.SlotineLi(elbow, reference, 2.0, 3.0, 4.0)
    vector = rd.control.SlotineLi(elbow, reference, 2.0, 3.0, np.full(p, 4.0))
    q, qd, z = rng.normal(size=2), rng.normal(size=2), elbow.parameters()
    np.testing.assert_allclose(
        by_vector.derivative(0.2, q, qd, z), by_matrix.derivative(0.2, q, qd, z), rtol=1e-12
    )
    np.testing.assert_allclose(
        scalar.derivative(0.2, q, qd, z), vector.derivative(0.2, q, qd, z), rtol=1e-14
    )
    truth = z + rng.normal(size=p)
    assert by_vector.lyapunov(0.2, q, qd, z, truth) == pytest.approx(
        by_matrix.lyapunov(0.2, q, qd, z, truth), rel=1e-12
    )


def test_slotine_li_stacked_states_answer_as_each_row_and_batch_as_single_runs(
    elbow, heavy, reference
):
    controller = rd.control.SlotineLi(elbow, reference, 3.0, 10.0, 5.0)
    rng = np.random.default_rng(2)
    Q, QD = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    Z = elbow.parameters() + 0.1 * rng.normal(size=(3, 26))
    tau, zdot = controller.evaluate(0.4, Q, QD, Z)
    for b in range(3):
        one_tau, one_zdot = controller.evaluate(0.4, Q[b], QD[b], Z[b])
        np.testing.assert_allclose(tau[b], one_tau, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(zdot[b], one_zdot, rtol=1e-12, atol=1e-12)
    batch = rd.simulate_batch(heavy, Q[:2], QD[:2], 0.2, controller=controller)
    for b in range(2):
        alone = rd.simulate(heavy, Q[b], QD[b], 0.2, controller=controller)
        np.testing.assert_allclose(batch.q[b], alone.q, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(
            batch.controller_state[b], alone.controller_state, rtol=1e-9, atol=1e-12
        )


def test_slotine_li_names_its_state_by_the_parameters_and_starts_at_the_nominal_model(
    elbow, heavy, reference
):
    controller = rd.control.SlotineLi(elbow, reference, 1.0, 1.0, 1.0)
    assert controller.state_names == elbow.parameter_names()
    np.testing.assert_array_equal(controller.initial_state([0, 0], [0, 0]), elbow.parameters())
    given = rd.control.SlotineLi(elbow, reference, 1.0, 1.0, 1.0, estimate=heavy.parameters())
    np.testing.assert_array_equal(given.initial_state([0, 0], [0, 0]), heavy.parameters())
    traj = rd.simulate(heavy, [0.1, 0.1], [0, 0], 0.01, controller=controller)
    assert traj.controller_state_names == elbow.parameter_names()


def test_slotine_li_on_ur5_with_an_unknown_payload_tracks_where_computed_torque_does_not():
    ur5 = rd.load("ur5")
    plant = ur5.with_payload(2.0)
    reference = rd.trajectory.sinusoid(
        [0, -1.2, 1.2, -1.5, -1.5, 0], 0.4, [0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    )
    Kd = np.array([20.0, 20.0, 10.0, 1.0, 1.0, 0.3])  # the wrist's inertias are small
    controller = rd.control.SlotineLi(ur5, reference, 5.0, Kd, 30.0)
    computed = rd.control.ComputedTorque(ur5, reference, 25.0, 10.0)
    q0, qd0, _ = reference(0.0)
    traj = rd.simulate(plant, q0, qd0, 4.0, dt=2e-3, controller=controller)
    wrong = rd.simulate(plant, q0, qd0, 4.0, dt=2e-3, controller=computed)
    last = slice(-250, None)  # the last 0.5 s
    adaptive = _tracking_error(reference, traj)[last].max()
    assert adaptive < 2e-3
    assert adaptive < _tracking_error(reference, wrong)[last].max() / 10
    truth = plant.parameters()
    V0 = controller.lyapunov(0.0, q0, qd0, traj.controller_state[0], truth)
    distance = np.linalg.norm(traj.controller_state - truth, axis=1)
    assert distance.max() <= np.sqrt(2 * 30.0 * V0) * (1 + 1e-6)


def _physical(theta, n):
    """Masses >= 0 and each body's inertia about its COM positive semi-definite with the
    triangle inequality (the independent check of the projection)."""
    for i in range(n):
        m, mc, (xx, xy, yy, xz, yz, zz) = (
            theta[10 * i],
            theta[10 * i + 1 : 10 * i + 4],
            theta[10 * i + 4 : 10 * i + 10],
        )
        if m < 0:
            return False
        if m == 0:
            continue
        c = mc / m
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) - m * (
            c @ c * np.eye(3) - np.outer(c, c)
        )
        w = np.linalg.eigvalsh(inertia)
        scale = 1e-9 * max(1.0, np.abs(w).max())
        if w.min() < -scale or any(w[k] > w.sum() - w[k] + scale for k in range(3)):
            return False
    return (theta[10 * n :] >= 0).all()


def test_slotine_li_projection_leaves_physical_parameters_alone_and_mends_the_rest(elbow):
    controller = rd.control.SlotineLi(elbow, [0, 0], 1.0, 1.0, 1.0, projection=True)
    physical = rd.arms.elbow(m2=2).parameters()
    np.testing.assert_allclose(controller.consistent(physical), physical, atol=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(20):
        theta = physical + rng.normal(size=physical.shape)
        assert _physical(controller.consistent(theta), 2)
    massless = physical.copy()
    massless[10] = -0.5
    mended = controller.consistent(massless)
    assert mended[10] >= 0 and _physical(mended, 2)


@pytest.mark.slow
def test_slotine_li_with_projection_keeps_its_masses_physical_while_it_tracks(
    elbow, heavy, reference
):
    start = elbow.parameters()
    start[10:20] *= 0.05  # a second link of the same shape, 20 times too light
    controller = rd.control.SlotineLi(
        elbow, reference, LAMBDA, KD, GAMMA, estimate=start, projection=True
    )
    q0, qd0, _ = reference(0.0)
    traj = rd.simulate(heavy, q0, qd0, 4.0, dt=2e-3, controller=controller)
    assert all(_physical(controller.consistent(z), 2) for z in traj.controller_state)
    rates = [
        controller.derivative(t, q, qd, z)
        for t, q, qd, z in zip(traj.t, traj.q, traj.qd, traj.controller_state)
    ]
    step = 2e-3 * np.abs(rates).max(axis=0)  # a state may pass zero by one step's increment
    floor = np.r_[0, 10, np.arange(20, 26)]
    assert (traj.controller_state[:, floor] >= -step[floor]).all()
    assert traj.controller_state[:, 10].min() < 0.05  # the clamp was needed
    assert _tracking_error(reference, traj)[-500:].max() < 2e-2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"Lambda": np.nan}, "Lambda must be finite; got"),
        ({"Kd": -1.0}, "Kd must be >= 0"),
        ({"Kd": [1.0, 2.0, 3.0]}, r"Kd must be .* shape \(2,\)"),
        ({"Gamma": np.nan}, "Gamma must be a finite"),
        ({"Gamma": -1.0}, "Gamma must be positive definite"),
        ({"Gamma": np.ones(3)}, r"Gamma must be .*shape \(26,\) or \(26, 26\); got shape \(3,\)"),
        ({"Gamma": np.diag(np.r_[np.ones(25), 0.0])}, "Gamma must be positive definite"),
        ({"Gamma": np.eye(26) + np.triu(np.ones((26, 26)), 1)}, "positive definite"),
        ({"estimate": np.ones(5)}, r"estimate .*26"),
        ({"estimate": np.full(26, np.nan)}, "estimate"),
        ({"projection": 1}, "projection"),
    ],
)
def test_slotine_li_rejects_bad_arguments(elbow, reference, kwargs, match):
    arguments = {"Lambda": 1.0, "Kd": 1.0, "Gamma": 1.0, **kwargs}
    projection = arguments.pop("projection", False)
    with pytest.raises(InputError, match=match):
        rd.control.SlotineLi(elbow, reference, **arguments, projection=projection)


def test_slotine_li_lyapunov_needs_the_true_parameters_of_the_right_size(elbow, reference):
    controller = rd.control.SlotineLi(elbow, reference, 1.0, 1.0, 1.0)
    z = elbow.parameters()
    with pytest.raises(InputError, match="needs the true parameters"):
        controller.lyapunov(0.0, [0, 0], [0, 0], z)
    with pytest.raises(InputError, match="parameters"):
        controller.lyapunov(0.0, [0, 0], [0, 0], z, parameters=np.ones(4))
    with pytest.raises(InputError, match="z of shape"):
        controller.output(0.0, [0, 0], [0, 0], np.ones(4))
    with pytest.raises(InputError, match="SlotineLi needs an arm"):
        rd.control.SlotineLi(None, reference, 1.0, 1.0, 1.0)


def test_slotine_li_initial_state_refuses_a_start_with_nan(elbow, reference):
    controller = rd.control.SlotineLi(elbow, reference, 1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="NaN"):
        controller.initial_state([np.nan, 0.0], [0.0, 0.0])


def test_slotine_li_computes_its_regressor_once_per_integrator_stage(heavy, reference):
    model = rd.load("elbow")
    calls = []
    regressor = model.reference_regressor

    def counted(*arguments):
        calls.append(1)
        return regressor(*arguments)

    model.reference_regressor = counted
    controller = rd.control.SlotineLi(model, reference, 1.0, 1.0, 1.0)
    rd.simulate(heavy, [0.1, 0.1], [0.0, 0.0], 0.01, dt=1e-3, controller=controller)
    assert len(calls) == 4 * 10 + 1  # RK4: four stages a step, and the last sample's output


@pytest.mark.parametrize("name", ["elbow", "panda"])
def test_payload_mass_is_the_tool_mass_the_estimate_added(name: str) -> None:
    # the tool body is the one with_payload loads (panda's: link7, not the right finger last
    # in parameter order)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)  # panda's <mimic> fingers
        arm = rd.load(name)
    law = rd.control.SlotineLi(arm, np.zeros(arm.n), 10.0, 20.0, 1.0)
    theta = arm.with_payload(0.7).parameters()  # the exact estimate of a 0.7 kg payload
    assert law.payload_mass(theta) == pytest.approx(0.7, rel=1e-12)
    assert law.payload_mass(arm.parameters()) == 0.0
    stacked = law.payload_mass(np.stack([theta, arm.parameters()]))
    np.testing.assert_allclose(stacked, [0.7, 0.0], rtol=1e-12)
    with pytest.raises(rd.RobodynError, match="theta_hat of shape"):
        law.payload_mass(theta[:-1])
