"""Figures: traj.plot and batch.plot return matplotlib Figures drawn from the records' own
arrays (written when a path is given); a sweep's figure is lines for one varied axis and heat
maps for two."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd

pytest.importorskip("matplotlib")
from matplotlib.figure import Figure  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def traj():
    arm = rd.arms.elbow()
    return rd.simulate(arm, [0.1, 0.2], [0, 0], 0.05, controller=rd.control.PD(5, 1, [0, 0]))


def batch_of(B: int, n: int = 2, N: int = 31) -> rd.BatchTrajectory:
    """B runs of n joints made by hand: q[b, k, j] = (b + 1) sin((j + 1) t_k)."""
    t = np.linspace(0.0, 0.3, N)
    q = np.arange(1, B + 1)[:, None, None] * np.sin(np.outer(t, np.arange(1, n + 1)))[None]
    zeros = np.zeros_like(q)
    return rd.BatchTrajectory(
        t, q, zeros, zeros, zeros, np.zeros((B, N)), robot="hand", joint_names=["a", "b"][:n]
    )


def pixels(figure) -> tuple[float, float]:  # noqa: ANN001
    return tuple(figure.get_size_inches() * 100)  # as written, at 100 dpi


def test_traj_plot_returns_a_figure_of_the_trajectorys_arrays(traj, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    figure = traj.plot()
    assert isinstance(figure, Figure) and list(tmp_path.iterdir()) == []
    ax_q, ax_tau, ax_e = figure.axes[:3]
    for ax, values in ((ax_q, traj.q), (ax_tau, traj.tau), (ax_e, traj.energy[:, None])):
        lines = ax.get_lines()[: values.shape[1]]
        for line, column in zip(lines, values.T):
            np.testing.assert_array_equal(line.get_xdata(), traj.t)
            np.testing.assert_array_equal(line.get_ydata(), column)
    assert [line.get_label() for line in ax_q.get_lines()[:2]] == traj.joint_names


def test_traj_plot_with_a_path_writes_it_and_keeps_its_keywords(traj, tmp_path):
    reference = rd.trajectory.hold([0, 0])
    currents = (["theta1.i"], np.linspace(0, 1, len(traj)).reshape(-1, 1))
    figure = traj.plot(tmp_path / "run.png", reference=reference, currents=currents)
    assert (tmp_path / "run.png").read_bytes()[:8] == PNG
    assert len(figure.axes) == 4  # q, tau, energy, currents
    dashed = [line for line in figure.axes[0].get_lines() if line.get_linestyle() == "--"]
    for line, column in zip(dashed, np.array([reference(t)[0] for t in traj.t]).T):
        np.testing.assert_array_equal(line.get_ydata(), column)
    np.testing.assert_array_equal(figure.axes[3].get_lines()[0].get_ydata(), currents[1][:, 0])


def test_batch_plot_of_3_rows_draws_each_row(tmp_path):
    batch = batch_of(3)
    figure = batch.plot(tmp_path / "batch.png")
    assert isinstance(figure, Figure) and (tmp_path / "batch.png").read_bytes()[:8] == PNG
    panels = [ax for ax in figure.axes if ax.get_visible()]
    assert [ax.get_title() for ax in panels] == ["a", "b"]
    for j, ax in enumerate(panels):
        lines = ax.get_lines()
        assert len(lines) == 3 and not ax.collections
        for b, line in enumerate(lines):
            np.testing.assert_array_equal(line.get_xdata(), batch.t)
            np.testing.assert_array_equal(line.get_ydata(), batch.q[b, :, j])


def test_batch_plot_of_200_rows_draws_their_median_and_band():
    batch = batch_of(200)
    figure = batch.plot()
    panels = [ax for ax in figure.axes if ax.get_visible()]
    for j, ax in enumerate(panels):
        (median,) = ax.get_lines()  # one line, not 200
        np.testing.assert_allclose(median.get_ydata(), np.median(batch.q[:, :, j], axis=0))
        band = ax.collections[0].get_paths()[0].vertices
        np.testing.assert_allclose(band[:, 1].min(), batch.q[:, :, j].min())
        np.testing.assert_allclose(band[:, 1].max(), batch.q[:, :, j].max())
    assert pixels(figure)[0] <= 1400 and pixels(figure)[1] <= 1000


def test_batch_plot_spread_is_a_choice_and_checked():
    assert len(batch_of(3).plot(spread=True).axes[0].get_lines()) == 1
    assert len(batch_of(30).plot(spread=False).axes[0].get_lines()) == 30
    with pytest.raises(rd.InputError, match="spread must be True or False"):
        batch_of(3).plot(spread="yes")
    with pytest.raises(rd.RobodynError, match="is not an image format"):
        batch_of(3).plot("batch.txt")


def sweep_table(**axes):  # noqa: ANN003, ANN201
    """A sweep's table over the given axes (the others held), with an RMS error per point."""
    import itertools

    import pandas

    values = {"Kp": [100.0], "Kv": [20.0], "payload": [0.0], **axes}
    rows = [dict(zip(values, point)) for point in itertools.product(*values.values())]
    table = pandas.DataFrame(rows)
    table["controller"] = "pd"
    table["rms_error"] = 1e-3 * (1 + table["payload"]) / table["Kp"] * 100
    return table


def test_a_sweep_of_one_axis_draws_a_line_of_its_error():
    from robodyn.cli.sweep import sweep_figure

    table = sweep_table(payload=list(np.linspace(0, 5, 100)))
    figure = sweep_figure(table)
    (ax,) = figure.axes
    assert not ax.images and ax.get_yscale() == "log" and ax.get_xlabel() == "payload [kg]"
    (line,) = ax.get_lines()
    np.testing.assert_array_equal(line.get_xdata(), table["payload"])
    np.testing.assert_array_equal(line.get_ydata(), table["rms_error"])
    width, height = pixels(figure)
    assert width <= 1000 and height <= 600  # not a 40000 px strip of one-cell maps


def test_a_sweep_of_two_axes_draws_one_heat_map_over_them():
    from robodyn.cli.sweep import sweep_figure

    table = sweep_table(Kp=[100.0, 200.0, 400.0], payload=[0.0, 1.0, 2.0, 3.0])
    figure = sweep_figure(table)
    (ax,) = [ax for ax in figure.axes if ax.images]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("Kp", "payload [kg]")
    cells = ax.images[0].get_array()
    grid = table.pivot_table(index="payload", columns="Kp", values="rms_error")
    np.testing.assert_allclose(cells, np.log10(grid.to_numpy()), rtol=1e-12)
    width, height = pixels(figure)
    assert width <= 1000 and height <= 600


def test_a_sweep_of_three_axes_draws_a_heat_map_per_payload():
    from robodyn.cli.sweep import sweep_figure

    table = sweep_table(Kp=[100.0, 200.0], Kv=[10.0, 20.0], payload=[0.0, 1.0])
    figure = sweep_figure(table)
    titles = [ax.get_title() for ax in figure.axes if ax.images]
    assert titles == ["payload 0 kg", "payload 1 kg"]


def test_a_sweep_of_3_x_3_x_100_draws_maps_over_the_two_longest_axes():
    """The default Kp and Kv with 100 payloads drew a 40000 px strip of 100 maps."""
    from robodyn.cli.sweep import sweep_figure

    payloads = list(np.linspace(0, 2, 100))
    table = sweep_table(Kp=[25.0, 100.0, 400.0], Kv=[10.0, 20.0, 40.0], payload=payloads)
    figure = sweep_figure(table)
    maps = [ax for ax in figure.axes if ax.images]
    assert [ax.get_title() for ax in maps] == ["Kv 10", "Kv 20", "Kv 40"]
    assert maps[0].images[0].get_array().shape == (100, 3)  # payload down, Kp across
    assert len(maps[0].get_yticks()) <= 10
    width, height = pixels(figure)
    assert width <= 2400 and height <= 2400


@pytest.fixture(scope="module")
def failing_batch() -> rd.BatchTrajectory:
    """Three elbow runs; row 1's controller gives NaN from t = 0.02 s on: it fails there."""
    arm = rd.arms.elbow()
    pd = rd.control.PD(5.0, 1.0, [0.0, 0.0])

    def controller(t, Q, QD):  # noqa: ANN001, ANN202
        tau = np.array(pd(t, Q, QD))
        if t >= 0.02:
            tau[1] = np.nan
        return tau

    controller.takes_rows = True  # type: ignore[attr-defined]
    Q0 = np.array([[0.1, 0.2], [0.2, 0.1], [0.3, 0.0]])
    batch = rd.simulate_batch(arm, Q0, np.zeros((3, 2)), 0.05, controller=controller)
    assert list(batch.failed) == [1]
    return batch


def test_batch_plot_marks_a_failed_row_dashed_up_to_its_failure(failing_batch, tmp_path):
    batch = failing_batch
    when = batch.failed[1][0]
    end = int(np.searchsorted(batch.t, when, "right"))
    assert 0 < end < len(batch.t)  # the row stopped inside the run
    figure = batch.plot(tmp_path / "failed.png")
    assert (tmp_path / "failed.png").read_bytes()[:8] == PNG
    assert "1 failed" in figure.get_suptitle()
    for j, ax in enumerate(ax for ax in figure.axes if ax.get_visible()):
        lines = ax.get_lines()
        assert len(lines) == 3
        dashed = [line for line in lines if line.get_linestyle() == "--"]
        assert len(dashed) == 1  # the failed row alone, up to its failure
        np.testing.assert_array_equal(dashed[0].get_xdata(), batch.t[:end])
        np.testing.assert_array_equal(dashed[0].get_ydata(), batch.q[1, :end, j])
        assert dashed[0].get_label() == f"row 1 failed at t = {when:.4g} s"
        for b, line in zip((0, 2), [line for line in lines if line not in dashed]):
            np.testing.assert_array_equal(line.get_ydata(), batch.q[b, :, j])
    legend = figure.axes[0].get_legend()
    assert [text.get_text() for text in legend.get_texts()] == [f"row 1 failed at t = {when:.4g} s"]


def test_batch_plot_spread_leaves_a_failed_rows_held_samples_out_of_the_band(failing_batch):
    batch = failing_batch
    end = int(np.searchsorted(batch.t, batch.failed[1][0], "right"))
    figure = batch.plot(spread=True)
    ax = figure.axes[0]
    median, failed = ax.get_lines()
    assert failed.get_linestyle() == "--" and failed.get_label().startswith("row 1 failed")
    q = batch.q[:, :, 0].copy()
    q[1, end:] = np.nan
    np.testing.assert_allclose(median.get_ydata(), np.nanmedian(q, axis=0))
    assert not np.allclose(median.get_ydata(), np.median(batch.q[:, :, 0], axis=0))


def test_batch_plot_of_a_batch_without_failures_marks_none():
    figure = batch_of(3).plot()
    assert "failed" not in figure.get_suptitle()
    assert all(line.get_linestyle() == "-" for line in figure.axes[0].get_lines())
    assert figure.axes[0].get_legend() is None


def test_a_diverged_row_does_not_set_the_y_axis_and_the_title_fits():
    """Attack of issue 24: a row under Kp = 1e9 diverges in one step (|q| ~ 1e15); its values
    flattened the healthy rows to a line at 0. The axes keep the healthy rows' range (plus a
    margin), the failed row clipped there; the wrapped title lies inside the figure."""
    arm = rd.load("elbow")
    Kp = np.array([[100.0, 100.0], [1e9, 1e9], [100.0, 100.0]])
    law = rd.control.PD(Kp, Kp / 10, [0.5, 0.5])
    batch = rd.simulate_batch(arm, np.zeros((3, 2)), np.zeros((3, 2)), 0.5, controller=law)
    assert list(batch.failed) == [1]
    figure = batch.plot()
    for j, ax in enumerate(ax for ax in figure.axes if ax.get_visible()):
        healthy = batch.q[[0, 2], :, j]
        low, high = healthy.min(), healthy.max()
        span = high - low
        assert span > 0.1
        bottom, top = ax.get_ylim()
        assert low - span <= bottom <= low and high <= top <= high + span
        end = int(np.searchsorted(batch.t, batch.failed[1][0], "right"))
        assert np.abs(batch.q[1, :end, j]).max() > 1e3 * span  # the premise: it diverged
    figure.canvas.draw()
    box = figure.get_suptitle() and figure._suptitle.get_window_extent()
    width, height = pixels(figure)
    assert 0 <= box.x0 and box.x1 <= width and box.y1 <= height
