"""PassivityBased, SlotineLi and Robust given what a demanding new user gives them: references
that misbehave, per-run gains with one state, empty stacks, overflowing gains, sampled runs and
batches, and the CLI's --control-dt. Each case once crashed, went silent or blamed the wrong
argument."""

import numpy as np
import pytest

import robodyn as rd
from robodyn.cli import main
from robodyn.errors import InputError

LAMBDA, KD = 5.0, 20.0


@pytest.fixture(scope="module")
def elbow():
    return rd.load("elbow")


def _law(name, arm, reference, Kd=KD):
    """One of the three laws on ``arm`` tracking ``reference``."""
    if name == "PassivityBased":
        return rd.control.PassivityBased(arm, reference, LAMBDA, Kd)
    if name == "SlotineLi":
        return rd.control.SlotineLi(arm, reference, LAMBDA, Kd, 1.0)
    return rd.control.Robust(arm, reference, LAMBDA, Kd, 1.0, boundary_layer=0.1)


def _tau(law, t, q, qd):
    """The law's output at (t, q, qd) from its initial state."""
    z = law.initial_state(np.zeros(2), np.zeros(2)) if law.state_size else np.zeros(0)
    if np.ndim(q) == 2:
        z = np.tile(z, (len(q), 1))
    return law.output(t, q, qd, z)


@pytest.mark.parametrize("name", ["PassivityBased", "SlotineLi", "Robust"])
def test_a_reference_whose_velocity_has_the_wrong_size_is_an_input_error(elbow, name):
    def reference(t):
        return np.zeros(2), np.zeros(3 if t > 0 else 2), np.zeros(2)

    law = _law(name, elbow, reference)
    with pytest.raises(InputError, match="reference") as err:
        _tau(law, 1.0, np.zeros(2), np.ones(2))
    assert err.value.argument == "reference"


@pytest.mark.parametrize("name", ["PassivityBased", "SlotineLi", "Robust"])
@pytest.mark.parametrize("which", [0, 1, 2])
def test_a_reference_that_turns_nan_is_blamed_not_the_state(elbow, name, which):
    def reference(t):
        values = [np.zeros(2), np.zeros(2), np.zeros(2)]
        if t > 0:
            values[which] = np.array([np.nan, 0.0])
        return tuple(values)

    law = _law(name, elbow, reference)
    with pytest.raises(InputError, match="reference") as err:
        _tau(law, 1.0, np.zeros(2), np.ones(2))
    assert err.value.argument == "reference"


@pytest.mark.parametrize("name", ["PassivityBased", "SlotineLi"])
def test_per_run_gains_with_one_state_or_another_count_are_an_input_error(elbow, name):
    """Kd of shape (2, 2) on the elbow is two runs' gains (simulate_batch), not a matrix: one
    state must not come back as a (2, 2) torque."""
    law = _law(name, elbow, [0.3, 0.2], Kd=np.eye(2) + 1.0)
    with pytest.raises(InputError, match="per-run") as err:
        _tau(law, 0.0, np.zeros(2), np.ones(2))
    assert err.value.argument == "Kd"
    with pytest.raises(InputError, match="per-run"):
        _tau(law, 0.0, np.zeros((3, 2)), np.ones((3, 2)))
    assert _tau(law, 0.0, np.zeros((2, 2)), np.ones((2, 2))).shape == (2, 2)


@pytest.mark.parametrize("name", ["PassivityBased", "SlotineLi", "Robust"])
def test_an_empty_stack_of_states_is_an_input_error(elbow, name):
    law = _law(name, elbow, [0.3, 0.2])
    empty, z = np.zeros((0, 2)), np.zeros((0, law.state_size))
    with pytest.raises(InputError, match="B >= 1"):
        _tau(law, 0.0, empty, empty)
    with pytest.raises(InputError, match="B >= 1"):
        law.lyapunov(0.0, empty, empty, z, elbow.parameters())


@pytest.mark.parametrize("name", ["PassivityBased", "SlotineLi", "Robust"])
def test_a_torque_that_overflows_is_an_input_error_not_infinity(elbow, name):
    law = _law(name, elbow, [0.0, 0.0], Kd=1e300)
    assert np.isfinite(_tau(law, 0.0, np.zeros(2), np.full(2, 1e-3))).all()
    with pytest.raises(InputError, match="overflow"):
        _tau(law, 0.0, np.zeros(2), np.full(2, 1e10))


def test_a_lyapunov_function_that_overflows_is_an_input_error(elbow):
    law = _law("SlotineLi", elbow, [0.3, 0.2])
    theta = elbow.parameters()
    assert np.isfinite(law.lyapunov(0.0, np.zeros(2), np.ones(2), theta + 1e3, theta))
    with pytest.raises(InputError, match="overflow"):
        law.lyapunov(0.0, np.zeros(2), np.ones(2), np.full(theta.shape, 1e300), theta)


def test_passivity_lyapunov_rejects_a_state_it_does_not_have(elbow):
    law = _law("PassivityBased", elbow, [0.3, 0.2])
    q = np.zeros(2)
    assert law.lyapunov(0.0, q, q, None) == law.lyapunov(0.0, q, q, np.zeros(0))
    with pytest.raises(InputError, match="z"):
        law.lyapunov(0.0, q, q, np.zeros(5))


def test_robust_lyapunov_of_stacked_states_is_each_row_s(elbow):
    reference = rd.trajectory.sinusoid([0.3, -0.2], [0.5, 0.4], [0.5, 0.7])
    law = _law("Robust", elbow, reference)
    rng = np.random.default_rng(1)
    q, qd = rng.normal(size=(2, 4, 2))
    true = elbow.with_payload(0.5).parameters()
    rows = [law.lyapunov(0.3, qi, qdi, np.zeros(0), true) for qi, qdi in zip(q, qd)]
    stacked = law.lyapunov(0.3, q, qd, np.zeros((4, 0)), true)
    assert np.shape(stacked) == (4,)
    np.testing.assert_allclose(stacked, rows, rtol=1e-12)


def test_slotine_li_payload_mass_of_nan_is_an_input_error(elbow):
    law = _law("SlotineLi", elbow, [0.3, 0.2])
    theta = elbow.parameters()
    assert law.payload_mass(theta) == 0.0
    with pytest.raises(InputError, match="NaN"):
        law.payload_mass(np.full(theta.shape, np.nan))


def test_slotine_li_consistent_of_no_rows_keeps_its_width(elbow):
    law = _law("SlotineLi", elbow, [0.3, 0.2])
    p = law.state_size
    assert law.consistent(np.zeros((0, p))).shape == (0, p)


def test_slotine_li_sampled_without_a_period_is_not_silently_frozen(elbow):
    """control_dt alone gives the update no period: the estimate must not stay at its start
    without a word (it did: z + 0 * zdot)."""
    reference = rd.trajectory.quintic([0.0, 0.0], [0.8, -0.5], 0.4)
    law = rd.control.SlotineLi(elbow, reference, LAMBDA, KD, 10.0)
    true = elbow.with_payload(1.0)
    with pytest.raises(InputError, match="period"):
        rd.simulate(true, np.zeros(2), np.zeros(2), 0.5, controller=law, control_dt=5e-3)
    law.period = 5e-3
    traj = rd.simulate(true, np.zeros(2), np.zeros(2), 0.5, controller=law, control_dt=5e-3)
    assert law.payload_mass(traj.controller_state[-1]) > 0.05


def test_slotine_li_sampled_in_a_batch_is_each_run_alone(elbow):
    reference = rd.trajectory.quintic([0.0, 0.0], [0.8, -0.5], 0.4)
    law = rd.control.SlotineLi(elbow, reference, LAMBDA, KD, 1.0)
    law.period = 5e-3
    true = elbow.with_payload(1.0)
    Q0 = np.array([[0.0, 0.0], [0.1, -0.1], [-0.1, 0.05]])
    batch = rd.simulate_batch(true, Q0, np.zeros_like(Q0), 0.3, controller=law)
    for q0, run in zip(Q0, batch.controller_state):
        alone = rd.simulate(true, q0, np.zeros(2), 0.3, controller=law)
        np.testing.assert_allclose(run, alone.controller_state, rtol=1e-9, atol=1e-12)
    assert np.ptp(batch.controller_state[0], axis=0).max() > 0  # it adapted


def test_cli_slotine_li_with_control_dt_adapts(capsys):
    code = main(
        [
            "simulate",
            "elbow",
            "--controller",
            "slotine-li",
            "--payload",
            "1",
            "--control-dt",
            "0.005",
            "--no-progress",
        ]
    )
    assert code == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("estimated"))
    assert float(line.split("=")[1].split()[0]) > 0.05


def test_a_sampled_adaptive_batch_that_diverges_stops_with_a_robodyn_error(elbow):
    """Euler steps of 5 ms with Gamma = 10 from an offset start diverge (a discrete
    adaptation too stiff for its period): the batch must say so, as rd.simulate does."""
    reference = rd.trajectory.quintic([0.0, 0.0], [0.8, -0.5], 0.4)
    law = rd.control.SlotineLi(elbow, reference, LAMBDA, KD, 10.0)
    law.period = 5e-3
    true = elbow.with_payload(1.0)
    with pytest.raises(rd.SimulationError):
        rd.simulate(true, [0.1, -0.1], np.zeros(2), 0.3, controller=law)
    Q0 = np.array([[0.1, -0.1], [0.0, 0.0]])
    traj = rd.simulate_batch(true, Q0, np.zeros_like(Q0), 0.3, controller=law)
    assert 0 in traj.failed  # the run that diverges alone stops in the batch too, saying why
    assert "diverged" in traj.failed[0][1] or "singular" in traj.failed[0][1]


def test_cli_a_demo_law_that_diverges_says_what_to_change(capsys):
    """A quintic over 75 ms is too fast for the demo's fixed gains at dt = 1 ms."""
    code = main(
        ["simulate", "elbow", "--controller", "slotine-li", "--payload", "1", "--duration", "0.1"]
    )
    assert code != 0
    err = capsys.readouterr().err
    assert "--dt" in err and "--duration" in err and "Traceback" not in err


def test_slotine_li_initial_state_checks_the_start_s_shape(elbow):
    law = _law("SlotineLi", elbow, [0.3, 0.2])
    np.testing.assert_array_equal(law.initial_state(np.zeros(2), np.zeros(2)), law.estimate)
    with pytest.raises(InputError, match="shape"):
        law.initial_state(np.zeros(3), np.zeros(3))
    with pytest.raises(InputError, match="one start"):
        law.initial_state(np.zeros((2, 2)), np.zeros((2, 2)))


def test_passivity_in_volts_runs_in_a_batch_on_dc_motors():
    from robodyn.actuators import DCMotor

    motor = DCMotor(Km=0.05, Kb=0.05, R=1.0, L=2e-3, Jm=1e-4, Bm=1e-5, gear=50)
    plant = rd.actuated(rd.load("elbow"), [motor, motor])
    reference = rd.trajectory.quintic([0.0, 0.0], [0.5, 0.3], 1.0)
    law = rd.control.Voltage(plant, rd.control.PassivityBased(plant, reference, LAMBDA, KD))
    Q0 = np.array([[0.0, 0.0], [0.1, -0.1], [0.05, 0.0]])
    batch = rd.simulate_batch(plant, Q0, np.zeros_like(Q0), 0.05, controller=law)
    alone = rd.simulate(plant, Q0[1], np.zeros(2), 0.05, controller=law)
    np.testing.assert_allclose(batch.q[1], alone.q, rtol=1e-9, atol=1e-12)


def test_a_controller_with_state_sampled_by_control_dt_alone_is_refused(elbow):
    """Its default update is z + period zdot: without a period z would never move."""
    law = rd.control.PID(elbow, [0.3, 0.2], 100.0, 50.0, 20.0)
    with pytest.raises(InputError, match="period"):
        rd.simulate(elbow, [0, 0], [0, 0], 0.1, controller=law, control_dt=5e-3)
    sampled = rd.control.PID(elbow, [0.3, 0.2], 100.0, 50.0, 20.0, period=5e-3)
    traj = rd.simulate(elbow, [0, 0], [0, 0], 0.1, controller=sampled)
    assert np.abs(traj.controller_state[-1]).min() > 0.0  # the integral moved
