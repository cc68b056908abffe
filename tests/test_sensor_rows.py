"""A noisy rd.Sensor in a batch: row b draws its noise as the single run through
``sensor.row(b)`` does, whatever the batch's size. Oracles: single runs against batch rows (one
arm and a list of arms, with quantization, noise, delay and stops), the same reading in batches
of other sizes, numpy's spawned streams that the docs name, and the rows' sample correlation."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import robodyn as rd
from robodyn.errors import InputError
from robodyn.sensor import Reading, Sensor

T = 2e-3  # control period [s]
FIELDS = ("q", "qd", "tau", "q_measured")


def seen(reading: Reading, Q: np.ndarray, QD: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Feed the true states Q, QD (K, ...) through ``reading``; the seen (y, yd) stacked."""
    out = [reading.seen(k, Q[k], QD[k]) for k in range(len(Q))]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


@pytest.mark.parametrize("true_velocity", [False, True])
def test_row_b_of_a_reading_is_the_single_reading_of_sensor_row_b_for_any_batch_size(
    true_velocity: bool,
) -> None:
    K, n = 40, 3
    sensor = Sensor(resolution=1e-3, noise=[1e-3, 2e-3, 0.0], delay=2, seed=5,
                    true_velocity=true_velocity)  # fmt: skip
    rng = np.random.default_rng(2)
    Q, QD = rng.normal(size=(K, 5, n)), rng.normal(size=(K, 5, n))
    for B in (1, 2, 5):
        y, yd = seen(sensor.reading(n, T, K, rows=B), Q[:, :B], QD[:, :B])
        for b in range(B):
            y1, yd1 = seen(sensor.row(b).reading(n, T, K), Q[:, b], QD[:, b])
            np.testing.assert_array_equal(y[:, b], y1)
            np.testing.assert_array_equal(yd[:, b], yd1)
    assert not np.array_equal(y[:, 0], Sensor(resolution=1e-3, delay=2).quantize(Q[:, 0]))


def test_row_b_draws_numpys_spawned_stream_b_and_row_0_the_sensors_own_seed() -> None:
    K, n, sigma, seed = 30, 2, 0.5, 7
    sensor = Sensor(noise=sigma, seed=seed)
    zeros = np.zeros((K, 4, n))
    y, _ = seen(sensor.reading(n, T, K, rows=4), zeros, zeros)
    children = np.random.SeedSequence(seed).spawn(4)
    for b in range(4):
        source = seed if b == 0 else children[b]
        expected = sigma * np.random.default_rng(source).standard_normal((K, n))
        np.testing.assert_array_equal(y[:, b], expected)
    # row 2 of a batch through sensor.row(3): spawn key (3, 2)
    nested = sensor.row(3).row(2)
    y2, _ = seen(nested.reading(n, T, K), zeros[:, 0], zeros[:, 0])
    grandchild = np.random.SeedSequence(seed).spawn(4)[3].spawn(3)[2]
    np.testing.assert_array_equal(y2, sigma * np.random.default_rng(grandchild).normal(size=(K, n)))
    rows_of_row_3, _ = seen(sensor.row(3).reading(n, T, K, rows=3), zeros[:, :3], zeros[:, :3])
    np.testing.assert_array_equal(rows_of_row_3[:, 2], y2)


def test_rows_are_independent_and_share_no_stream_with_the_neighbouring_seed() -> None:
    K, B, n = 4000, 4, 2
    zeros = np.zeros((K, B, n))
    w5 = seen(Sensor(noise=1.0, seed=5).reading(n, T, K, rows=B), zeros, zeros)[0]
    w6 = seen(Sensor(noise=1.0, seed=6).reading(n, T, K, rows=B), zeros, zeros)[0]
    w = np.concatenate([w5, w6], axis=1).reshape(K, 2 * B * n)  # 16 streams
    correlation = np.corrcoef(w.T)[np.triu_indices(2 * B * n, 1)]
    assert np.abs(correlation).max() < 5 / math.sqrt(K)  # seed s + 1 is no row of seed s
    assert np.all(np.abs(w.std(axis=0) - 1.0) < 5 / math.sqrt(2 * K))


def _pid(arm: rd.Manipulator) -> rd.control.PID:
    return rd.control.PID(arm, [0.6, -0.7], 300.0, 200.0, 40.0, integral_limit=0.05, period=T)


SENSORS = {
    "resolution+noise+delay": Sensor(resolution=1e-3, noise=1e-3, delay=3, seed=5),
    "noise": Sensor(noise=[2e-3, 5e-4], seed=0),
    "true velocity": Sensor(resolution=1e-3, noise=1e-3, delay=1, seed=9, true_velocity=True),
}


@pytest.mark.parametrize("sensor", list(SENSORS.values()), ids=list(SENSORS))
@pytest.mark.parametrize("variants", [False, True], ids=["one arm", "list of arms"])
def test_batch_row_b_equals_the_single_run_through_sensor_row_b(sensor: Sensor, variants: bool):
    elbow = rd.load("elbow")
    arms = [elbow.with_payload(m) for m in (0.0, 0.7, 2.0)] if variants else [elbow] * 3
    model = arms if variants else elbow
    Q0 = np.array([[0.2, -0.3], [0.1, 0.0], [0.25, -0.1]])
    QD0 = np.zeros((3, 2))
    limits = rd.Limits(lower=[-0.1, -0.5], upper=[0.4, 0.1], effort=[40, 15], restitution=0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)  # the gains' sampled-loop check
        kw = dict(controller=_pid(elbow), limits=limits, sensor=sensor)
        batch = rd.simulate_batch(model, Q0, QD0, 0.3, **kw)
        smaller = rd.simulate_batch(arms[:2] if variants else elbow, Q0[:2], QD0[:2], 0.3, **kw)
        assert batch.failed == {} and smaller.failed == {}
        for b in range(3):
            kw["sensor"] = sensor.row(b)
            single = rd.simulate(arms[b], Q0[b], QD0[b], 0.3, **kw)
            for key in FIELDS:  # tau (up to 40 N m, gains of 300) to 1e-12 relative
                rtol = 1e-12 if key == "tau" else 0.0
                expected = getattr(single, key)
                for rows in (batch, smaller) if b < 2 else (batch,):  # any batch size
                    np.testing.assert_allclose(
                        getattr(rows[b], key), expected, rtol=rtol, atol=1e-12, err_msg=key
                    )
    assert batch.limit_torque.any()  # the stops act (the target is beyond them)
    assert not np.array_equal(batch[0].q_measured - batch[0].q, batch[1].q_measured - batch[1].q)


def test_the_same_seed_gives_the_same_batch_bit_for_bit_and_identical_starts_differ():
    elbow = rd.load("elbow")
    Q0, QD0 = np.tile([0.2, -0.3], (3, 1)), np.zeros((3, 2))

    def run(seed: int) -> rd.BatchTrajectory:
        sensor = Sensor(resolution=1e-3, noise=1e-3, delay=2, seed=seed)
        return rd.simulate_batch(elbow, Q0, QD0, 0.2, controller=_pid(elbow), sensor=sensor)

    first, again, other = run(4), run(4), run(5)
    for key in FIELDS:
        np.testing.assert_array_equal(getattr(first, key), getattr(again, key))
    assert not np.array_equal(first.q_measured, other.q_measured)
    for b in range(3):  # the same start, each row its own noise
        for c in range(b):
            assert not np.array_equal(first[b].q_measured, first[c].q_measured)
            assert not np.array_equal(first[b].q, first[c].q)


def test_row_keeps_the_settings_and_says_which_row_it_is() -> None:
    sensor = Sensor(resolution=[1e-3, 2e-3], noise=0.5, delay=2, seed=3, true_velocity=True)
    assert sensor.row(0) is sensor
    row = sensor.row(4)
    assert row is not sensor and row.seed == 3 and row.delay == 2 and row.true_velocity
    np.testing.assert_array_equal(row.resolution, [1e-3, 2e-3])
    assert row.noise == 0.5
    assert repr(row) == repr(sensor) + ".row(4)"
    assert repr(row.row(0).row(2)) == repr(sensor) + ".row(4).row(2)"
    assert (
        repr(Sensor().row(np.int64(1)))
        == "Sensor(resolution=None, noise=None, delay=0, seed=0).row(1)"
    )
    assert sensor.row(2.0).seed == 3  # an integral float passes, as for delay


@pytest.mark.parametrize("b", [-1, 1.5, True, "1", None, [1]])
def test_row_refuses_what_is_no_row_index(b: object) -> None:
    with pytest.raises(InputError, match=r"b.*integer in \[0, "):
        Sensor(noise=0.1).row(b)


def test_the_docs_example_reproduces_row_2_alone() -> None:
    page = (Path(__file__).parents[1] / "docs" / "realistic.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", page, re.S)
    (block,) = [b for b in blocks if "sensor.row(2)" in b]
    names: dict[str, object] = {"np": np, "rd": rd}
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)  # the example's gains raise none
        exec(block.replace("print(", "(lambda *a: None)("), names)  # noqa: S102
    batch, row_2, sensor = names["batch"], names["row_2"], names["sensor"]
    assert isinstance(batch, rd.BatchTrajectory) and isinstance(row_2, rd.Trajectory)
    assert f"print(sensor.row(2))  # {sensor.row(2)!r}" in block  # type: ignore[attr-defined]
    for key in FIELDS:
        scale = 1.0 + np.abs(getattr(row_2, key)).max()
        diff = np.abs(getattr(batch[2], key) - getattr(row_2, key)).max()
        assert diff <= 1e-12 * scale, key
    assert not np.array_equal(batch[2].q_measured, batch[1].q_measured)
