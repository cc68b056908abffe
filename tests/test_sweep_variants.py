"""The robustness study as batches of payload variants (robustness.rows): each point's metrics
equal its own single run (robustness), points sharing all but the payload run as one
simulate_batch, and rd.sweep / robodyn sweep run such a function here without a cluster."""

from __future__ import annotations

import importlib
import warnings

import numpy as np
import pytest

import robodyn as rd
import robodyn.robustness
from robodyn.cli import main
from robodyn.sweep import robustness, robustness_rows, run_chunk, run_rows

SWEEP = importlib.import_module("robodyn.sweep")
#: Short runs keep each grid's single runs (the oracle) quick.
DURATION = 0.3


def assert_equal_to_single_runs(todo, rows):
    """Each row: what run_chunk records of robustness(**point) (metrics to 1e-10 relative, an
    error word for word)."""
    singles = run_chunk(robustness, todo)
    assert len(rows) == len(singles)
    for point, row, single in zip(todo, rows, singles):
        assert row.keys() == single.keys(), point
        if "error" in single:
            assert row["error"] == single["error"], point
            continue
        for name, value in single.items():
            assert row[name] == pytest.approx(value, rel=1e-10, abs=1e-300), (point, name)


@pytest.fixture
def batches(monkeypatch):
    """The sizes of the simulate_batch calls, and the count of rd.simulate calls, made."""
    made = {"batches": [], "singles": 0}
    batch, single = rd.simulate_batch, rd.simulate

    def counted_batch(arms, *args, **kwargs):
        made["batches"].append(len(arms))
        return batch(arms, *args, **kwargs)

    def counted_single(*args, **kwargs):
        made["singles"] += 1
        return single(*args, **kwargs)

    monkeypatch.setattr(rd, "simulate_batch", counted_batch)
    monkeypatch.setattr(rd, "simulate", counted_single)
    return made


@pytest.mark.parametrize(
    ("seed", "gains", "masses"), [(0, 1, 2), pytest.param(1, 2, 4, marks=pytest.mark.slow)]
)
def test_every_controllers_batched_points_equal_their_single_runs(seed, gains, masses, batches):
    rng = np.random.default_rng(seed)
    payloads = np.round(rng.uniform(0.0, 2.0, masses), 3).tolist()
    laws = ["computed-torque", "pd-gravity", "pd", "passivity", "slotine-li", "robust"]
    todo = [
        {"robot": "elbow", "controller": law, "Kp": Kp, "Kv": 20.0, "payload": m}
        | {"duration": DURATION}
        for Kp in rng.choice([25.0, 100.0, 400.0], gains, replace=False).tolist()
        for m in payloads
        for law in laws
    ]
    rows = robustness_rows(todo)
    # one batch per (controller, Kp), of its payloads; no point ran alone
    assert batches == {"batches": [masses] * (6 * gains), "singles": 0}
    assert_equal_to_single_runs(todo, rows)
    slotine = [row for point, row in zip(todo, rows) if point["controller"] == "slotine-li"]
    assert all("estimated_payload" in row for row in slotine)


@pytest.mark.filterwarnings("ignore::robodyn.errors.RobodynWarning")  # ur5 beyond qd limits
def test_batched_points_with_encoders_delays_limits_and_a_motion_equal_their_single_runs(
    batches,
):
    rng = np.random.default_rng(2)
    q1 = tuple(np.round(rng.uniform(-0.5, 0.5, 6), 3).tolist())
    todo = [
        {
            "robot": "ur5",
            "controller": law,
            "Kp": 100.0,
            "Kv": 20.0,
            "payload": m,
            "duration": DURATION,
            "encoder_bits": bits,
            "delay": delay,
            "limits": True,
            "q1": q1,
        }
        for law in ("computed-torque", "pd-gravity")
        for bits, delay in ((10, 0), (14, 3))
        for m in np.round(rng.uniform(0.0, 3.0, 3), 3).tolist()
    ]
    rows = robustness_rows(todo)
    assert batches == {"batches": [3] * 4, "singles": 0}
    assert_equal_to_single_runs(todo, rows)
    assert all("saturated" in row for row in rows)
    # the sensor acts: the coarser, later encoder errs more on the nominal payload too
    assert rows[0]["rms_error"] != rows[3]["rms_error"]


def test_points_that_differ_beyond_the_payload_are_not_batched_together(batches):
    base = {"robot": "elbow", "controller": "pd", "Kp": 100.0, "Kv": 20.0, "duration": DURATION}
    todo = [
        {**base, "payload": 0.5},
        {**base, "payload": 1.0, "Kv": 10.0},  # other gains: a study of its own, alone
        {**base, "payload": 1.5},
        {**base, "payload": 1.0, "limits": 1},  # 1 is no bool for limits: refused alone
        {**base, "payload": 2.0, "limits": False},  # the default, given: the first study's
    ]
    rows = robustness_rows(todo)
    assert batches == {"batches": [3], "singles": 1}
    assert rows[3] == {"error": "InputError: limits must be True or False, got 1"}
    assert_equal_to_single_runs(todo, rows)


def test_points_a_batch_cannot_take_record_the_error_of_their_single_run(batches):
    base = {"robot": "elbow", "controller": "pd", "Kv": 20.0, "duration": 0.05}
    todo = [
        {**base, "Kp": 100.0, "payload": 0.0},
        {**base, "Kp": 100.0, "payload": -1.0},  # with_payload refuses it
        {**base, "Kp": 100.0, "payload": 1.0},
        {**base, "Kp": 100.0, "payload": 1.0, "bogus": 2},  # not robustness's arguments
        {**base, "Kp": 1e40, "payload": 0.0},  # the runs diverge: each alone, each its error
        {**base, "Kp": 1e40, "payload": 1.0},
        {**base, "Kp": 100.0, "controller": "bogus", "payload": 1.0},  # no study
        {**base, "Kp": 100.0, "controller": "bogus", "payload": 2.0},
        {**base, "Kp": 100.0, "robot": "no-such-arm", "payload": 1.0},
        {**base, "Kp": 100.0, "robot": "no-such-arm", "payload": 2.0},
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)  # 1e40 is an unstable gain
        rows = robustness_rows(todo)
    assert_equal_to_single_runs(todo, rows)
    errors = [row.get("error", "").split(":")[0] for row in rows]
    assert errors[:6] == ["", "InputError", "", "TypeError", *["SimulationError"] * 2]
    assert errors[6:] == ["InputError", "InputError", "UnknownRobotError", "UnknownRobotError"]
    assert batches["batches"] == [2, 2]  # Kp 100 (0 and 1 kg), Kp 1e40 (its rows then alone)


def test_a_study_longer_than_a_batch_may_record_runs_as_several_batches(batches, monkeypatch):
    monkeypatch.setattr(robodyn.robustness, "BATCH_VALUES", 1)  # two rows per batch still
    base = {"robot": "elbow", "controller": "computed-torque", "Kp": 100.0, "Kv": 20.0}
    todo = [{**base, "payload": m, "duration": 0.1} for m in (0.0, 0.5, 1.0, 1.5, 2.0)]
    rows = robustness_rows(todo)
    assert batches == {"batches": [2, 2, 1], "singles": 0}
    assert_equal_to_single_runs(todo, rows)


def _plain(x: float, y: float) -> dict[str, float]:
    if x < 0:
        raise ValueError("x must be >= 0")
    return {"sum": x + y}


def _rows_of(calls):
    def rows(todo):
        calls.append(len(todo))
        return [_plain(**point) for point in todo]  # a bad point makes the whole call raise

    return rows


def test_a_function_carrying_rows_runs_here_in_chunks_without_a_cluster(monkeypatch):
    import dask.distributed as distributed

    monkeypatch.setattr(distributed, "LocalCluster", None)  # starting one would fail loudly
    calls: list[int] = []

    def function(x: float, y: float) -> dict[str, float]:
        return _plain(x, y)

    function.rows = _rows_of(calls)
    grid = {"x": [0.0, 1.0, 2.0, 3.0, 4.0], "y": [1.0, 2.0]}
    table = rd.sweep(function, grid, chunk=4, progress=False)
    assert calls == [4, 4, 2]
    assert table.to_dict("records") == [{**p, **_plain(**p)} for p in SWEEP.points(grid)]


def test_a_rows_call_that_raises_is_retried_point_by_point():
    calls: list[int] = []

    def function(x: float, y: float) -> dict[str, float]:
        return _plain(x, y)

    function.rows = _rows_of(calls)
    todo = [{"x": 1.0, "y": 1.0}, {"x": -1.0, "y": 1.0}, {"x": 2.0, "y": 1.0}]
    assert run_rows(function, todo) == run_chunk(_plain, todo)
    assert run_rows(function, todo)[1] == {"error": "ValueError: x must be >= 0"}
    assert run_rows(_plain, todo) == run_chunk(_plain, todo)  # no rows: point by point


@pytest.mark.parametrize(
    ("returned", "got"),
    [([{"sum": 1.0}], "1 items"), ({"sum": 1.0}, "a dict"), ([1.0, 2.0], "2 items")],
)
def test_rows_that_return_other_than_a_dict_per_point_record_the_fault(returned, got):
    def function(x: float) -> dict[str, float]:
        return {"sum": x}

    function.rows = lambda todo: returned
    rows = run_rows(function, [{"x": 1.0}, {"x": 2.0}])
    message = f"TypeError: function.rows returned {got} for 2 points, expected a list of one"
    assert [row["error"].startswith(message) for row in rows] == [True, True]


def test_rows_that_are_no_callable_are_refused():
    def function(x: float) -> dict[str, float]:
        return {"sum": x}

    function.rows = 3
    with pytest.raises(rd.InputError, match="function.rows must be a callable .*got int"):
        rd.sweep(function, {"x": [1.0]}, progress=False)


def test_the_cli_runs_payloads_as_one_batch_here_with_a_progress_bar_on_a_terminal(
    capsys, monkeypatch, tmp_path, batches
):
    import sys

    import dask.distributed as distributed
    import pandas

    monkeypatch.setattr(distributed, "LocalCluster", None)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    path = tmp_path / "s.csv"
    argv = ["sweep", "elbow", "--controller", "computed-torque", "slotine-li", "--Kp", "100"]
    argv += ["--Kv", "20", "--payload", "0", "0.5", "1", "2", "--duration", str(DURATION)]
    assert main([*argv, "--out", str(path)]) == 0
    captured = capsys.readouterr()
    assert "sweep" in captured.err and "point" in captured.err  # tqdm's bar
    assert batches == {"batches": [4, 4], "singles": 0}  # a batch per controller
    table = pandas.read_csv(path)
    for point in table.to_dict("records"):
        direct = robustness("elbow", point["controller"], 100.0, 20.0, point["payload"], DURATION)
        assert point["rms_error"] == pytest.approx(direct["rms_error"], rel=1e-10)


def _batch_size(x: float) -> dict[str, float]:
    return {"batch": 1.0}


def _batch_sizes(todo):
    return [{"batch": float(len(todo))} for _ in todo]


_batch_size.rows = _batch_sizes


@pytest.mark.slow
def test_on_a_client_each_chunk_of_a_function_carrying_rows_is_one_rows_call():
    import dask.distributed as distributed

    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    with distributed.Client(cluster) as client:
        table = rd.sweep(_batch_size, {"x": range(11)}, client=client, progress=False)
        given = rd.sweep(_batch_size, {"x": range(11)}, client=client, chunk=3, progress=False)
    cluster.close()
    # a batch per worker (no point timed alone: a batch's cost is not a point's), or as given
    assert table["batch"].tolist() == [6.0] * 6 + [5.0] * 5
    assert given["batch"].tolist() == [3.0] * 9 + [2.0] * 2


@pytest.mark.slow
def test_the_cli_on_a_scheduler_equals_the_single_runs(capsys, tmp_path):
    import dask.distributed as distributed
    import pandas

    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    path = tmp_path / "s.csv"
    argv = ["sweep", "elbow", "--Kp", "100", "--Kv", "20", "--payload", "0", "0.5", "1", "1.5"]
    argv += ["0.25", "--duration", str(DURATION), "--scheduler", cluster.scheduler_address]
    try:
        assert main([*argv, "--out", str(path)]) == 0
    finally:
        cluster.close()
    assert capsys.readouterr().out.split()[:4] == ["Kp", "Kv", "payload", "rms_error"]
    table = pandas.read_csv(path)
    todo = [
        {"robot": "elbow", "controller": "computed-torque", "Kp": 100.0, "Kv": 20.0}
        | {"payload": m, "duration": DURATION}
        for m in table["payload"]
    ]
    metrics = table[["rms_error", "peak_error", "peak_torque"]].to_dict("records")
    assert_equal_to_single_runs(todo, metrics)


def test_rd_sweep_is_the_module_callable_as_its_sweep():
    import inspect
    import sys

    import robodyn.sweep as s
    from robodyn.sweep import sweep

    assert s is rd.sweep is sys.modules["robodyn.sweep"]
    assert s.robustness is robustness and s.robustness.rows is robustness_rows
    assert inspect.isfunction(sweep) and sweep.__module__ == "robodyn.sweep"
    assert inspect.signature(rd.sweep) == inspect.signature(sweep)
    table = rd.sweep(_batch_size, {"x": [1.0, 2.0]}, progress=False)  # here: it carries rows
    assert table["batch"].tolist() == [2.0, 2.0]
