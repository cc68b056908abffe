"""rd.sweep on a Dask LocalCluster: equal to the serial loop, errors recorded, a given client;
a function carrying rows (the robustness study) here; rd.sweep as the module robodyn.sweep."""

from __future__ import annotations

import math

import dask.distributed as distributed  # noqa: E402 - the distributed extra is in "test"
import pytest

import robodyn as rd
from robodyn.sweep import points, robustness, run_chunk


def _square(x: float, y: float) -> dict[str, float]:
    if x < 0:
        raise ValueError("x must be >= 0")
    return {"sum": x + y, "root": math.sqrt(x) * y}


CLUSTER = distributed.LocalCluster


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


@pytest.mark.slow
def test_a_sweep_equals_the_serial_loop_in_grid_order(client):
    grid = {"x": [0.0, 1.0, 4.0, 9.0], "y": [1.0, 2.0, 3.0]}
    table = rd.sweep(_square, grid, client=client, chunk=2, progress=False)
    expected = [dict(point, **_square(**point)) for point in points(grid)]
    assert table.to_dict("records") == expected
    assert list(table.columns) == ["x", "y", "sum", "root"]


@pytest.mark.slow
def test_a_failing_point_records_its_error_and_the_others_complete(client):
    table = rd.sweep(
        _square,
        [{"x": 1.0, "y": 1.0}, {"x": -1.0, "y": 2.0}, {"x": 4.0, "y": 1.0}],
        client=client,
        progress=False,
    )
    assert table["error"].isna().tolist() == [True, False, True]
    assert table.loc[1, "error"] == "ValueError: x must be >= 0"
    assert table.loc[2, "root"] == 2.0


def _one_run(**point: float) -> dict[str, float]:
    """robustness as a plain function (no rows): rd.sweep runs it on Dask."""
    return robustness(**point)


#: Two points of the robustness study (the nominal arm and 1 kg on it).
STUDY = {
    "robot": ["elbow"],
    "controller": ["computed-torque"],
    "Kp": [100.0],
    "Kv": [20.0],
    "payload": [0.0, 1.0],
    "duration": [0.5],
}


@pytest.mark.slow
def test_a_sweep_of_a_plain_function_starts_its_own_local_cluster_and_runs_simulations(
    monkeypatch,
):
    started = []
    monkeypatch.setattr(
        distributed, "LocalCluster", lambda *a, **k: started.append(1) or CLUSTER(*a, **k)
    )
    table = rd.sweep(_one_run, STUDY, progress=False)
    assert started == [1]
    assert table.loc[0, "rms_error"] < 1e-9 < table.loc[1, "rms_error"]  # nominal tracks exactly
    direct = robustness("elbow", "computed-torque", 100.0, 20.0, 1.0, 0.5)
    assert table.loc[1, "rms_error"] == pytest.approx(direct["rms_error"], rel=1e-12)


def test_a_sweep_of_the_robustness_study_runs_here_without_a_cluster(monkeypatch):
    monkeypatch.setattr(distributed, "LocalCluster", None)  # starting one would fail loudly
    table = rd.sweep(robustness, STUDY, progress=False)  # robustness carries rows: a batch
    for k, payload in enumerate(STUDY["payload"]):
        direct = robustness("elbow", "computed-torque", 100.0, 20.0, payload, 0.5)
        assert table.loc[k, "rms_error"] == pytest.approx(direct["rms_error"], rel=1e-10)


def test_import_robodyn_sweep_as_a_name_gives_the_module_and_rd_sweep_still_sweeps():
    import robodyn.sweep as s
    from robodyn.sweep import sweep

    assert s.robustness is robustness and s.points is points  # docs/scale.md's names
    assert callable(rd.sweep) and rd.sweep is s and sweep is not s
    point = {name: values[0] for name, values in STUDY.items()} | {"payload": 0.5}
    table = rd.sweep(robustness, [point], progress=False)
    assert table.loc[0, "payload"] == 0.5 and table.loc[0, "rms_error"] > 0


def test_chunks_run_points_in_order_and_keep_errors():
    rows = run_chunk(
        _square, [{"x": 4.0, "y": 1.0}, {"x": -1.0, "y": 0.0}, {"x": 1.0, "y": 1.0, "z": 2}]
    )
    assert rows[0] == {"sum": 5.0, "root": 2.0}
    assert rows[1]["error"].startswith("ValueError") and rows[2]["error"].startswith("TypeError")


@pytest.mark.parametrize("grid", [{}, [], "x", [1, 2], {"x": []}])
def test_a_bad_grid_is_an_input_error(grid):
    with pytest.raises(rd.InputError, match="grid must be"):
        points(grid)


def test_a_bad_client_is_refused():
    with pytest.raises(rd.InputError, match="client must be None"):
        rd.sweep(_square, {"x": [1.0], "y": [1.0]}, client=5)
    with pytest.raises(rd.InputError, match="function must be a callable"):
        rd.sweep("f", {"x": [1.0]})


def test_the_cli_sweeps_and_plots(tmp_path, capsys):
    from robodyn.cli import main

    code = main(
        [
            "sweep",
            "elbow",
            "--Kp",
            "25",
            "100",
            "--Kv",
            "10",
            "--payload",
            "0",
            "1",
            "--duration",
            "0.5",
            "--out",
            str(tmp_path / "s.csv"),
            "--plot",
            str(tmp_path / "s.png"),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0 and "rms_error" in out and (tmp_path / "s.png").stat().st_size > 5000
    assert len((tmp_path / "s.csv").read_text().splitlines()) == 5


@pytest.mark.parametrize(
    "address", ["garbage", "", "tcp://", "tcp://127.0.0.1:99999", "foo://x:1", " tcp://h:1"]
)
def test_a_bad_scheduler_address_is_an_input_error_before_any_connection(address):
    with pytest.raises(rd.InputError, match="client must be None, a dask.distributed.Client or"):
        rd.sweep(_square, {"x": [1.0], "y": [1.0]}, client=address, progress=False)


def test_an_unpicklable_function_is_refused_before_the_cluster_starts(monkeypatch):
    import threading

    lock = threading.Lock()

    def locked(x: float, y: float) -> dict[str, float]:
        with lock:
            return {"sum": x + y}

    monkeypatch.setattr(distributed, "LocalCluster", None)  # starting one would fail loudly
    with pytest.raises(rd.InputError, match="function must be picklable .*cannot pickle"):
        rd.sweep(locked, {"x": [1.0, 2.0], "y": [1.0]}, progress=False)
    with pytest.raises(rd.InputError, match="grid values must be picklable"):
        rd.sweep(_square, {"x": [1.0, 2.0], "y": [lock]}, progress=False)


def test_a_grid_of_more_points_than_a_sweep_takes_is_refused_up_front(monkeypatch):
    from robodyn.sweep import MAX_POINTS

    monkeypatch.setattr(distributed, "LocalCluster", None)
    huge = {"x": range(10**5), "y": range(10**5)}  # 10^10 points: never built
    with pytest.raises(
        rd.InputError, match=r"grid has 10,000,000,000 points; a sweep takes at most 1,000,000"
    ):
        points(huge)
    with pytest.raises(rd.InputError, match=r"grid has 10,000,000,000 points"):
        rd.sweep(_square, huge, progress=False)
    assert len(points({"x": range(MAX_POINTS)})) == MAX_POINTS
    with pytest.raises(rd.InputError, match="grid has 1,000,001 points"):
        points([{"x": 1.0}] * (MAX_POINTS + 1))


@pytest.mark.parametrize("progress", ["no", 1, None])
def test_progress_must_be_a_bool(progress):
    with pytest.raises(rd.InputError, match="progress must be True or False"):
        rd.sweep(_square, {"x": [1.0], "y": [1.0]}, progress=progress)


def test_a_sweep_without_dask_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(rd.MissingDependencyError, match=r"robodyn\[distributed\]"):
        rd.sweep(_square, {"x": [1.0], "y": [1.0]})
