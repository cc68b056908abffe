"""simulate_batch: B runs in one vectorized RK4 equal B single simulations; failures stay alone."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd


@pytest.mark.parametrize("control_dt", [None, 2e-3])
def test_every_row_equals_its_own_simulation(control_dt):
    arm = rd.load("ur5")
    rng = np.random.default_rng(4)
    Q0, QD0 = 0.2 * rng.standard_normal((6, 6)), 0.1 * rng.standard_normal((6, 6))
    goal = np.array([0.6, -0.5, 0.8, -0.4, 0.5, 0.3])
    controller = rd.control.ComputedTorque(
        arm, rd.trajectory.quintic(np.zeros(6), goal, 0.3), 100, 20
    )
    batch = rd.simulate_batch(arm, Q0, QD0, 0.3, controller=controller, control_dt=control_dt)
    assert len(batch) == 6 and batch.q.shape == (6, 301, 6) and batch.energy.shape == (6, 301)
    for b in (0, 3, 5):
        single = rd.simulate(arm, Q0[b], QD0[b], 0.3, controller=controller, control_dt=control_dt)
        np.testing.assert_allclose(batch[b].q, single.q, atol=1e-12)
        np.testing.assert_allclose(batch[b].qd, single.qd, atol=1e-12)
        np.testing.assert_allclose(batch[b].tau, single.tau, atol=1e-9)
        np.testing.assert_allclose(batch[b].energy, single.energy, atol=1e-9)


@pytest.mark.parametrize(
    "make",
    [
        lambda arm: rd.control.PD(40.0, 8.0, [0.3, -0.2]),
        lambda arm: rd.control.PDGravity(arm, 40.0, 8.0, [0.3, -0.2]),
    ],
)
def test_the_joint_controllers_work_on_stacked_states(make):
    arm = rd.arms.elbow(damping=[0.1, 0.2], friction=[0.05, 0.0])
    Q0 = np.array([[0.0, 0.0], [0.5, 0.4], [-0.3, 1.0]])
    controller = make(arm)
    batch = rd.simulate_batch(arm, Q0, np.zeros((3, 2)), 0.2, controller=controller)
    for b in range(3):
        single = rd.simulate(arm, Q0[b], [0, 0], 0.2, controller=controller)
        np.testing.assert_allclose(batch[b].q, single.q, atol=1e-12)


def test_a_failing_run_stops_alone_and_is_reported():
    polar = rd.arms.polar()
    Q0 = [[0.3, 1.0], [0.3, 0.5], [0.3, 0.0]]
    QD0 = [[0.0, 0.0], [0.0, -20.0], [0.0, 0.0]]
    batch = rd.simulate_batch(polar, Q0, QD0, 0.5)
    assert set(batch.failed) == {1, 2}
    assert batch.failed[2] == (0.0, "M(q) is singular")
    with pytest.raises(rd.SimulationError) as single:
        rd.simulate(polar, Q0[1], QD0[1], 0.5)
    assert batch.failed[1][0] == pytest.approx(single.value.t)
    healthy = rd.simulate(polar, Q0[0], QD0[0], 0.5)
    np.testing.assert_allclose(batch[0].q, healthy.q, atol=1e-12)
    stopped = np.flatnonzero(batch.t > batch.failed[1][0] + 1e-9)[0]
    held = batch.q[1, stopped:]
    np.testing.assert_array_equal(held, np.broadcast_to(held[0], held.shape))  # held
    np.testing.assert_allclose(held[0], single.value.q, rtol=1e-9)


def test_a_controller_row_that_turns_nan_fails_that_run_only():
    arm = rd.arms.elbow()

    def law(t, Q, QD):
        U = np.zeros_like(Q)
        if t > 0.05:
            U[1] = np.nan
        return U

    law.takes_rows = True  # it answers stacked rows: U[1] is run 1's row
    batch = rd.simulate_batch(arm, np.zeros((3, 2)) + 0.2, np.zeros((3, 2)), 0.1, controller=law)
    assert list(batch.failed) == [1] and "controller" in batch.failed[1][1]

    def one(t, q, qd):  # written for one state: called per row
        return np.full(2, np.nan) if t > 0.05 and q[0] > 0.25 else np.zeros(2)

    Q0 = np.array([[0.2, 0.0], [0.3, 0.0], [0.2, 0.1]])
    batch = rd.simulate_batch(arm, Q0, np.zeros((3, 2)), 0.1, controller=one)
    assert list(batch.failed) == [1] and "controller returned" in batch.failed[1][1]


def _rows(law):
    """``law`` declared to take stacked rows."""
    law.takes_rows = True
    return law


def test_batches_save_and_load(tmp_path):
    batch = rd.simulate_batch(rd.arms.polar(), [[0.3, 1.0], [0.3, 0.0]], np.zeros((2, 2)), 0.05)
    back = rd.BatchTrajectory.load(batch.save(tmp_path / "batch.npz"))
    np.testing.assert_array_equal(back.q, batch.q)
    assert back.failed == batch.failed and back.joint_names == ["theta", "r"]
    (tmp_path / "junk.npz").write_text("junk")
    with pytest.raises(rd.RobodynError, match="cannot read .* as a robodyn batch"):
        rd.BatchTrajectory.load(tmp_path / "junk.npz")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(Q0=np.zeros((3, 3))), r"Q0 has shape \(3, 3\)"),
        (dict(QD0=np.zeros((2, 2))), r"QD0 has shape \(2, 2\), expected shape \(3, 2\)"),
        (dict(controller="pd"), "controller must be a callable"),
        (dict(controller=_rows(lambda t, Q, QD: np.zeros(2))), r"output has shape \(2,\)"),
        (dict(duration=0.0), "duration must be"),
    ],
)
def test_bad_batch_arguments_are_input_errors(kwargs, match):
    args = dict(Q0=np.zeros((3, 2)), QD0=np.zeros((3, 2)), duration=0.01)
    args.update(kwargs)
    with pytest.raises(rd.InputError, match=match):
        rd.simulate_batch(rd.arms.elbow(), **args)


def test_a_per_row_controller_failing_every_run_at_the_start_is_an_error():
    with pytest.raises(rd.SimulationError, match=r"controller returned shape \(3,\)"):
        rd.simulate_batch(
            rd.arms.elbow(),
            np.zeros((3, 2)),
            np.zeros((3, 2)),
            0.01,
            controller=lambda t, q, qd: np.zeros(3),
        )


def test_per_run_gains_and_task_space_controllers_run_in_a_batch():
    arm = rd.arms.elbow()
    Q0 = np.array([[0.5, -0.4], [0.6, -0.5]])
    Kp = np.array([[100.0, 100.0], [25.0, 25.0]])  # one row of gains per run
    Kv = np.array([[20.0, 20.0], [10.0, 10.0]])
    reference = rd.trajectory.quintic([0.5, -0.4], [1.0, -0.75], 0.2)
    batch = rd.simulate_batch(
        arm, Q0, np.zeros((2, 2)), 0.2, controller=rd.control.ComputedTorque(arm, reference, Kp, Kv)
    )
    for b in range(2):
        single = rd.simulate(
            arm,
            Q0[b],
            [0, 0],
            0.2,
            controller=rd.control.ComputedTorque(arm, reference, Kp[b], Kv[b]),
        )
        np.testing.assert_allclose(batch[b].q, single.q, atol=1e-12)
    Q0 = np.array([[0.5, -0.4], [0.51, -0.41]])
    y0 = arm.frame_pose(Q0[0])[[0, 2], 3]
    task = rd.control.TaskSpaceComputedTorque(
        arm, rd.trajectory.quintic(y0, y0 + 0.02, 0.2), 100, 20
    )
    batch = rd.simulate_batch(arm, Q0, np.zeros((2, 2)), 0.2, controller=task)
    single = rd.simulate(arm, Q0[1], [0, 0], 0.2, controller=task)
    np.testing.assert_allclose(batch[1].q, single.q, atol=1e-12)


def test_a_controller_that_raises_on_one_run_fails_that_run_only():
    arm = rd.arms.elbow()

    @_rows
    def law(t, Q, QD):  # stacked: a block holding a far run is refused, then each row alone
        if t > 0.02 and (Q[:, 0] > 0.45).any():
            raise rd.InputError("run too far", argument="q", expected="", got="")
        return np.zeros_like(Q)

    Q0 = [[0.1, 0.0], [0.5, 0.0]]
    batch = rd.simulate_batch(arm, Q0, np.zeros((2, 2)), 0.05, controller=law)
    assert list(batch.failed) == [1] and "run too far" in batch.failed[1][1]

    def one(t, q, qd):  # per row: refused from the start for the far run only
        if q[0] > 0.45:
            raise rd.InputError("run too far", argument="q", expected="", got="")
        return np.zeros(2)

    batch = rd.simulate_batch(arm, Q0, np.zeros((2, 2)), 0.05, controller=one)
    assert list(batch.failed) == [1] and batch.failed[1][0] == 0.0
    with pytest.raises(rd.InputError, match="run too far"):  # every run refused: an error
        rd.simulate_batch(arm, [[0.5, 0.0], [0.6, 0.0]], np.zeros((2, 2)), 0.05, controller=one)


# --- one integrator: the batch's edges (issue 16) ---------------------------------------------


def test_a_batch_without_runs_is_refused() -> None:
    arm = rd.load("elbow")
    with pytest.raises(rd.RobodynError, match=r"a batch needs at least one row"):
        rd.simulate_batch(arm, np.zeros((0, 2)), np.zeros((0, 2)), 0.1)


def test_a_batch_too_large_to_record_is_refused_up_front() -> None:
    arm = rd.load("elbow")
    Q = np.zeros((10_000, 2))
    with pytest.raises(rd.RobodynError, match=r"exceed the 5e\+08 values a batch may record"):
        rd.simulate_batch(arm, Q, Q, 10_000.0, dt=1e-3)


def _saved_batch(tmp_path, **changes):  # noqa: ANN001, ANN202
    arm = rd.load("elbow")
    batch = rd.simulate_batch(arm, np.zeros((2, 2)), np.zeros((2, 2)), 0.05)
    path = batch.save(tmp_path / "good.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(changes)
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    return bad, arrays


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda a: {"q": np.where(True, np.nan, a["q"])}, "q holds NaN or infinity"),
        (lambda a: {"qd": a["qd"].astype(str)}, "qd holds <U32 values, expected numbers"),
        (lambda a: {"tau": a["tau"][:, :-1]}, r"tau has shape \(2, 50, 2\), expected \(2, 51, 2\)"),
        (lambda a: {"energy": a["energy"][0]}, r"energy has shape \(51,\), expected \(2, 51\)"),
        (lambda a: {"t": a["t"][::-1].copy()}, "t must increase"),
        (lambda a: {"failed": np.array([[5.0, 0.01]]), "reasons": np.array(["x"])}, r"in \[0, 2\)"),
        (lambda a: {"failed": np.array([[0.0, 9.0]]), "reasons": np.array(["x"])}, "times within"),
        (lambda a: {"failed": np.array([[0.5, 0.0]]), "reasons": np.array(["x"])}, "distinct runs"),
        (lambda a: {"q": a["q"][0]}, r"q has shape \(51, 2\), expected \(B, 51, 2\)"),
        (lambda a: {"robot": np.array(3.0)}, "robot must be a name"),
    ],
)
def test_batch_load_checks_every_array_as_trajectory_load_does(tmp_path, change, match) -> None:  # noqa: ANN001
    good = rd.BatchTrajectory.load(_saved_batch(tmp_path)[0])
    assert len(good) == 2
    _, arrays = _saved_batch(tmp_path)
    bad, _ = _saved_batch(tmp_path, **change(arrays))
    with pytest.raises(rd.RobodynError, match=match):
        rd.BatchTrajectory.load(bad)


def test_batch_load_round_trips_plants_and_controller_states(tmp_path) -> None:  # noqa: ANN001
    arm = rd.load("elbow")
    plant = rd.actuated(arm, [rd.actuators.DCMotor(0.5, 0.5, 1.0, L=0.01, gear=10.0), None])
    pid = rd.control.PID(plant, [0.2, 0.1], 5.0, 1.0, 1.0)
    batch = rd.simulate_batch(plant, np.zeros((2, 2)), np.zeros((2, 2)), 0.05, controller=pid)
    back = rd.BatchTrajectory.load(batch.save(tmp_path / "b.npz"))
    for key in ("q", "u", "actuator_state", "controller_state", "energy"):
        np.testing.assert_array_equal(getattr(back, key), getattr(batch, key))
    assert back.controller_state_names == ["theta1.integral", "theta2.integral"]
    assert back[1].actuator_state_names == ["theta1.i"]


def _batch_fields() -> dict:
    arm = rd.load("elbow")
    batch = rd.simulate_batch(arm, np.zeros((2, 2)), np.zeros((2, 2)), 0.05)
    keys = ("t", "q", "qd", "qdd", "tau", "energy")
    return {k: getattr(batch, k) for k in keys} | {"robot": "elbow", "joint_names": ["a", "b"]}


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda a: {"q": np.where(True, np.nan, a["q"])}, "q holds NaN or infinity"),
        (lambda a: {"q": a["q"][0]}, r"q has shape \(51, 2\), expected \(B, 51, 2\)"),
        (lambda a: {"t": "t"}, "t must hold real numbers"),
        (lambda a: {"energy": a["energy"][0]}, r"energy has shape \(51,\), expected \(2, 51\)"),
        (lambda a: {"failed": {5: (0.01, "x")}}, r"in \[0, 2\)"),
        (lambda a: {"failed": {0: (9.0, "x")}}, "times within"),
        (lambda a: {"failed": {True: (0.0, "x")}}, "distinct runs"),
        (lambda a: {"failed": {0: (np.nan, "x")}}, "distinct runs"),
        (lambda a: {"failed": {0: 0.01}}, "one reason each"),
        (lambda a: {"failed": [(0, 0.01)]}, "failed must list"),
        (lambda a: {"joint_names": "theta1"}, "joint_names must be a list of names"),
    ],
)
def test_a_batch_built_by_hand_is_checked_as_a_loaded_one(change, match) -> None:  # noqa: ANN001
    fields = _batch_fields()
    with pytest.raises(rd.RobodynError, match=match) as info:
        rd.BatchTrajectory(**{**fields, **change(fields)})
    assert "what rd.BatchTrajectory was given" in str(info.value)


def test_a_batch_built_by_hand_keeps_its_failed_runs_and_gives_trajectories() -> None:
    fields = _batch_fields()
    batch = rd.BatchTrajectory(**fields, failed={1: (0.02, "diverged")})
    assert batch.failed == {1: (0.02, "diverged")}
    assert batch[1].u.shape == (51, 2) and len(batch) == 2
