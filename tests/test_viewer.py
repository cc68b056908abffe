"""The Meshcat viewer: loopback only, the exported page and the live page in a real browser."""

from __future__ import annotations

import dataclasses
import os
import re
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import robodyn as rd
from robodyn.viz.browser import find_chromium, screenshot
from robodyn.viz.viewer import SceneWindow, Viewer

CHROMIUM = find_chromium()
# Under CI the browser tests must run (.ci/run installs Chromium); elsewhere they need it.
needs_browser = pytest.mark.skipif(
    CHROMIUM is None and not os.environ.get("CI"), reason="Chromium is not installed"
)


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"), dtype=int)


def _changed(a: Path, b: Path) -> int:
    """Pixels that differ clearly between two screenshots."""
    return int((np.abs(_pixels(a) - _pixels(b)).max(axis=2) > 40).sum())


@pytest.fixture(scope="module")
def elbow_motion():
    arm = rd.arms.elbow()
    reference = rd.trajectory.quintic([0.0, 0.0], [1.2, -1.0], 1.5)
    controller = rd.control.ComputedTorque(arm, reference, 100.0, 20.0)
    return arm, rd.simulate(arm, [0.0, 0.0], [0.0, 0.0], 2.0, controller=controller)


@pytest.fixture(scope="module")
def empty_page(tmp_path_factory):
    """The elbow arm's page with the arm deleted: Meshcat's grid, axes and background seen
    from the same camera, and nothing else."""
    viewer = Viewer(rd.arms.elbow(), live=False)
    viewer.meshcat["elbow"].delete()
    return viewer.save_html(tmp_path_factory.mktemp("empty") / "empty.html")


def test_an_empty_scene_window_renders_a_page():
    from robodyn.viz.page import scene_html

    assert "MeshCat.Viewer" in scene_html(SceneWindow())


# --- the page --------------------------------------------------------------------------------


def test_exported_page_is_self_contained(elbow_motion, tmp_path):
    arm, traj = elbow_motion
    path = Viewer(arm, live=False).save_html(tmp_path / "elbow.html", traj, trail=True)
    html = path.read_text()
    assert "MeshCat.Viewer" in html and "<script src" not in html and "http" not in html[-20000:]
    assert len(html) > 500_000  # the viewer's JavaScript is inlined


def test_offline_viewer_starts_no_server(elbow_motion):
    viewer = Viewer(elbow_motion[0], live=False)
    assert viewer.url is None and viewer.server_pid is None


def _mass_of_polar(theta: float, r: float) -> np.ndarray:
    """The polar arm's point mass: radius r at theta from the horizontal, in the x-z plane."""
    return np.array([r * np.cos(theta), 0.0, r * np.sin(theta)])


def test_show_sends_the_transforms_of_q(tmp_path):
    viewer = Viewer(rd.arms.polar(), live=False)
    viewer.show([0.7, 1.3])
    scene = viewer.transforms()
    mass = scene["/meshcat/polar/visuals/slider_1"]  # the sphere at the point mass
    np.testing.assert_allclose(mass[:3, 3], _mass_of_polar(0.7, 1.3), atol=1e-6)
    np.testing.assert_allclose(mass[:3, :3] @ mass[:3, :3].T, np.eye(3), atol=1e-6)
    viewer.show([-0.4, 0.5])
    moved = viewer.transforms()["/meshcat/polar/visuals/slider_1"]
    np.testing.assert_allclose(moved[:3, 3], _mass_of_polar(-0.4, 0.5), atol=1e-6)


def test_trail_and_frames_are_drawn(elbow_motion, tmp_path):
    arm, traj = elbow_motion
    viewer = Viewer(arm, live=False)
    viewer.save_html(tmp_path / "x.html", traj, trail=True, frames=True)
    scene = viewer.window.tree["meshcat"][arm.name]
    assert scene["trail"].object is not None
    assert {"theta1", "theta2", "tool"} <= set(scene["frames"])
    assert viewer.window.tree.animation is not None


@needs_browser
@pytest.mark.slow
def test_browser_shows_the_exported_robot_and_its_motion(elbow_motion, empty_page, tmp_path):
    arm, traj = elbow_motion
    page = Viewer(arm, live=False).save_html(tmp_path / "elbow.html", traj, trail=True)
    early = screenshot(page, tmp_path / "early.png", virtual_time_ms=300)
    late = screenshot(page, tmp_path / "late.png", virtual_time_ms=1600)
    empty = screenshot(empty_page, tmp_path / "empty.png", virtual_time_ms=300)
    assert _changed(early, empty) > 400, "the robot is not drawn"
    assert _changed(early, late) > 200, "the robot does not move"


@needs_browser
@pytest.mark.slow
def test_browser_shows_the_live_viewer(empty_page, tmp_path):
    arm = rd.arms.elbow()
    with Viewer(arm) as viewer:
        viewer.show([0.6, 0.8])
        live = screenshot(viewer.url, tmp_path / "live.png", virtual_time_ms=3000)
    empty = screenshot(empty_page, tmp_path / "empty.png", virtual_time_ms=300)
    assert _changed(live, empty) > 400


# --- the live server -------------------------------------------------------------------------


def _listening(port: int) -> list[str]:
    """Local addresses listening on ``port`` (from /proc/net/tcp and tcp6)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            address, hex_port = fields[1].rsplit(":", 1)
            if fields[3] == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                if len(address) == 8:
                    found.append(socket.inet_ntoa(bytes.fromhex(address)[::-1]))
                else:
                    found.append(f"ipv6:{address}")
    return found


def test_live_viewer_listens_on_loopback_only():
    with Viewer(rd.arms.polar()) as viewer:
        web_port = int(viewer.url.rsplit(":", 1)[1].split("/")[0])
        zmq_port = int(viewer.window.zmq_url.rsplit(":", 1)[1])
        assert viewer.url.startswith("http://127.0.0.1:")
        for port in (web_port, zmq_port):
            assert _listening(port) == ["127.0.0.1"], port


def test_viewer_attaches_to_a_running_server(elbow_motion):
    arm = elbow_motion[0]
    with Viewer(arm) as first:
        second = Viewer(rd.arms.polar(), url=first.window.zmq_url)
        assert second.url == first.url and second.server_pid is None
        assert first.server_pid is not None
        second.show([0.2, 1.0])  # each command waits for the server's answer
        mass = second.transforms()["/meshcat/polar/visuals/slider_1"]
        np.testing.assert_allclose(mass[:3, 3], _mass_of_polar(0.2, 1.0), atol=1e-6)
        second.close()


class _FakeClock:
    """perf_counter and sleep of a clock that only moves when slept on."""

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        assert seconds > 0
        self.now += seconds


def test_play_shows_frames_at_fps_on_the_trajectorys_clock(elbow_motion, monkeypatch):
    import robodyn.viz.viewer as viewer_module

    arm, traj = elbow_motion
    clock = _FakeClock()
    monkeypatch.setattr(viewer_module, "time", clock)
    viewer = Viewer(arm, live=False)
    shown = []
    monkeypatch.setattr(viewer, "show", lambda q: shown.append((clock.now, np.array(q))))
    speed = 4.0
    viewer.play(traj, speed=speed)  # 2 s of motion at 4x: 0.5 s at 30 frames per second
    times = np.array([t for t, _ in shown])
    assert len(shown) == 16  # frames at 0, 1/30, ..., 15/30 s: the last shows the end
    np.testing.assert_allclose(times, np.arange(16) / viewer_module.FPS, atol=1e-12)
    for k, (_, q) in enumerate(shown):
        t = min(k / viewer_module.FPS * speed, traj.t[-1])
        expected = [np.interp(t, traj.t, traj.q[:, j]) for j in range(arm.n)]
        np.testing.assert_allclose(q, expected, atol=1e-12)
    np.testing.assert_allclose(shown[-1][1], traj.q[-1], atol=1e-12)


def test_a_busy_port_is_a_clear_error():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(rd.RobodynError, match=f"web port {port} is busy"):
            Viewer(rd.arms.elbow(), port=port)


def test_a_bad_port_is_a_clear_error():
    with pytest.raises(rd.RobodynError, match="port must be an integer in 1..65535"):
        Viewer(rd.arms.elbow(), port=70000)


# --- bad input -------------------------------------------------------------------------------


def test_a_trajectory_of_another_arm_is_refused(elbow_motion, tmp_path):
    _, traj = elbow_motion
    viewer = Viewer(rd.arms.cylindrical(), live=False)
    with pytest.raises(rd.RobodynError, match="trajectory has 2 joint columns .elbow., expected 3"):
        viewer.save_html(tmp_path / "x.html", traj)
    with pytest.raises(rd.RobodynError, match="expected 3"):
        viewer.play(traj)


def test_a_trajectory_of_another_arm_of_the_same_width_is_refused(elbow_motion, tmp_path):
    _, traj = elbow_motion
    viewer = Viewer(rd.arms.polar(), live=False)
    message = (
        r"the trajectory is of elbow \(joints theta1, theta2\), not of polar \(joints theta, r\)"
    )
    with pytest.raises(rd.RobodynError, match=message):
        viewer.save_html(tmp_path / "x.html", traj)
    with pytest.raises(rd.RobodynError, match=message):
        viewer.animate(traj)
    with pytest.raises(rd.RobodynError, match=message):
        viewer.draw_trail(traj)
    renamed = dataclasses.replace(traj, joint_names=["a", "b"])
    with pytest.raises(rd.RobodynError, match=r"is of elbow \(joints a, b\), not of elbow"):
        Viewer(rd.arms.elbow(), live=False).animate(renamed)


def test_an_unnamed_trajectory_of_the_right_width_is_shown(elbow_motion):
    arm, traj = elbow_motion
    unnamed = dataclasses.replace(traj, robot="", joint_names=[])
    viewer = Viewer(arm, live=False).animate(unnamed)
    assert viewer.window.tree.animation is not None


def test_a_trajectory_without_samples_is_refused(elbow_motion, tmp_path):
    arm, traj = elbow_motion
    empty = dataclasses.replace(traj)  # rd.Trajectory refuses to be made empty: empty it after
    for key in ("t", "q", "qd", "qdd", "tau", "energy"):
        setattr(empty, key, getattr(traj, key)[:0])
    viewer = Viewer(arm, live=False)
    with pytest.raises(rd.RobodynError, match="the trajectory has no samples"):
        viewer.save_html(tmp_path / "x.html", empty)
    with pytest.raises(rd.RobodynError, match="the trajectory has no samples"):
        viewer.play(empty)


def test_a_viewer_of_a_plant_shows_its_arm(tmp_path):
    arm = rd.arms.elbow()
    plant = rd.actuated(arm, [rd.actuators.DCMotor(0.05, 0.05, 1.0, gear=50.0), None])
    traj = rd.simulate(plant, [0.0, 0.0], [0.0, 0.0], 0.1)
    viewer = Viewer(plant, live=False)
    assert viewer.arm is plant.arm
    page = viewer.save_html(tmp_path / "plant.html", traj, trail=True)
    assert "MeshCat.Viewer" in page.read_text()


@pytest.mark.parametrize("arm", ["elbow", None, 3])
def test_a_viewer_of_something_else_is_an_input_error(arm):
    with pytest.raises(rd.InputError, match="rd.Viewer needs an arm"):
        Viewer(arm, live=False)


def test_an_unwritable_path_is_refused(elbow_motion, tmp_path):
    viewer = Viewer(elbow_motion[0], live=False)
    with pytest.raises(rd.RobodynError, match="does not exist"):
        viewer.save_html(tmp_path / "missing" / "x.html")
    with pytest.raises(rd.RobodynError, match="it is a folder"):
        viewer.save_html(tmp_path)


def test_show_checks_q(elbow_motion):
    viewer = Viewer(elbow_motion[0], live=False)
    with pytest.raises(rd.InputError, match=r"q has shape \(3,\), expected shape \(2,\)"):
        viewer.show([0.0, 0.0, 0.0])


def test_unknown_frames_are_named(elbow_motion):
    viewer = Viewer(elbow_motion[0], live=False)
    with pytest.raises(rd.RobodynError, match="elbow has no frame 'hand'; frames: universe"):
        viewer.show_frames(["hand"])


def test_example_robot_meshes_resolve_to_the_installed_data():
    viewer = Viewer(rd.load("ur5"), live=False)
    meshes = [g.meshPath for g in viewer.visual_model.geometryObjects if g.meshPath]
    assert meshes and all(Path(m).is_file() for m in meshes)


def test_missing_meshes_are_a_clear_error(tmp_path):
    text = rd.arms.elbow_urdf().replace(
        '<sphere radius="0.08"/>', '<mesh filename="package://nowhere/ball.stl"/>', 1
    )
    arm = rd.from_urdf_string(text)
    with pytest.raises(rd.RobodynError, match="cannot load the visual geometry of elbow") as info:
        Viewer(arm, live=False)
    message = str(info.value)
    assert not re.search(r"\.(cpp|hpp|hxx|h)\b", message), message


def test_a_corrupt_mesh_is_named_without_cpp_context(tmp_path):
    mesh = tmp_path / "ball.stl"
    mesh.write_text("not an STL file")
    text = rd.arms.elbow_urdf().replace('<sphere radius="0.08"/>', f'<mesh filename="{mesh}"/>', 1)
    with pytest.raises(rd.RobodynError, match="Could not load resource .*ball.stl") as info:
        Viewer(rd.from_urdf_string(text), live=False)
    message = str(info.value)
    assert "From file" not in message and "in function" not in message
    assert not re.search(r"\.(cpp|hpp|hxx)\b", message), message


def test_play_speed_must_be_positive(elbow_motion, tmp_path):
    arm, traj = elbow_motion
    with pytest.raises(rd.RobodynError, match="speed must be a finite number >= 0.001"):
        Viewer(arm, live=False).save_html(tmp_path / "x.html", traj, speed=0.0)


def test_a_server_that_stops_answering_is_a_clear_error(monkeypatch):
    import robodyn.viz.scene as scene_module

    monkeypatch.setattr(scene_module, "SERVER_TIMEOUT", 1.0)
    viewer = Viewer(rd.arms.elbow())
    os.kill(viewer.server_pid, signal.SIGKILL)
    with pytest.raises(rd.RobodynError, match="does not answer"):
        viewer.show([0.1, 0.2])
    viewer.close()


def test_screenshots_need_chromium(monkeypatch, tmp_path):
    import robodyn.viz.browser as browser

    monkeypatch.setattr(browser, "find_chromium", lambda: None)
    with pytest.raises(rd.RobodynError, match="screenshots need Chromium"):
        browser.screenshot(tmp_path / "x.html", tmp_path / "x.png")


def test_malformed_visual_geometry_is_named_without_cpp_paths(capfd):
    text = rd.arms.elbow_urdf().replace('<sphere radius="0.08"/>', '<box size="a b"/>', 1)
    arm = rd.from_urdf_string(text)  # dynamics need no visuals: it loads
    with pytest.raises(
        rd.RobodynError,
        match=r"visual geometry of elbow is malformed: Unable to "
        r"parse component \[a\]",
    ) as info:
        Viewer(arm, live=False)
    assert ".cpp" not in str(info.value) and capfd.readouterr().err == ""


@pytest.mark.slow
def test_the_live_server_dies_with_its_parent_on_sigterm(tmp_path):
    """The server watches its parent's pid: a viewer's process killed by SIGTERM (no atexit
    runs) leaves no server behind to take the next viewer's port."""
    script = (
        "import sys, time, robodyn as rd\n"
        "viewer = rd.Viewer(rd.arms.elbow())\n"
        "print(viewer.server_pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        server = int(parent.stdout.readline())
        assert _alive(server)
        parent.send_signal(signal.SIGTERM)
        parent.wait(10)
        deadline = time.monotonic() + 5
        while _alive(server) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(server), "the server outlived its parent"
    finally:
        parent.kill()


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split()[2] != "Z"  # a zombie has exited
    except FileNotFoundError:
        return False


@pytest.mark.parametrize("url", ["not a url", "http://127.0.0.1:7000", "tcp://host", 6000, ""])
def test_a_bad_server_url_is_a_robodyn_error(url):
    with pytest.raises(rd.RobodynError, match="ZeroMQ URL such as tcp://127.0.0.1:6000"):
        Viewer(rd.arms.elbow(), url=url)


@pytest.mark.parametrize("speed", ["1", 1e-300, float("inf"), -1.0, None, True])
def test_play_and_pages_refuse_a_bad_speed(elbow_motion, tmp_path, speed):
    arm, traj = elbow_motion
    viewer = Viewer(arm, live=False)
    with pytest.raises(rd.InputError, match="speed must be a finite number >= 0.001"):
        viewer.save_html(tmp_path / "page.html", traj, speed=speed)
    with pytest.raises(rd.InputError, match="speed must be"):
        viewer.play(traj, speed=speed)


@pytest.mark.parametrize("scale", ["x", float("nan"), 0.0, -1.0])
def test_frames_refuse_a_bad_scale(elbow_motion, scale):
    viewer = Viewer(elbow_motion[0], live=False)
    with pytest.raises(rd.InputError, match="scale must be a finite number > 0"):
        viewer.show_frames(scale=scale)


def test_a_viewer_without_meshcat_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "meshcat", None)
    with pytest.raises(rd.MissingDependencyError, match=r"needs meshcat.*robodyn\[viz\]"):
        Viewer(rd.arms.elbow(), live=False)


def test_a_plot_without_matplotlib_names_the_extra(elbow_motion, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(rd.MissingDependencyError, match=r"needs matplotlib.*robodyn\[viz\]"):
        elbow_motion[1].plot(tmp_path / "run.png")


@pytest.mark.parametrize("q", [np.array([[1.0, 2.0]]), np.zeros((2, 2)), [[0.1, 0.2], [0.3, 0.4]]])
def test_show_refuses_stacked_rows(elbow_motion, q):
    viewer = Viewer(elbow_motion[0], live=False)
    with pytest.raises(
        rd.InputError,
        match=r"q has shape \(\d, 2\): stacked states .* pass one state of shape \(2,\)",
    ):
        viewer.show(q)


@pytest.mark.parametrize("option", ["trail", "frames"])
@pytest.mark.parametrize("value", [float("nan"), 1, "yes", None])
def test_save_html_takes_only_bools_as_trail_and_frames(elbow_motion, tmp_path, option, value):
    arm, traj = elbow_motion
    viewer = Viewer(arm, live=False)
    with pytest.raises(rd.InputError, match=f"{option} must be True or False"):
        viewer.save_html(tmp_path / "page.html", traj, **{option: value})
    assert not (tmp_path / "page.html").exists()


@pytest.mark.parametrize("end", [float("inf"), float("nan"), 1e300])
def test_a_trajectory_that_cannot_be_played_is_an_input_error(elbow_motion, tmp_path, end):
    arm, traj = elbow_motion
    endless = dataclasses.replace(traj)  # rd.Trajectory refuses such times: set them after
    endless.t = traj.t.copy()
    endless.t[-1] = end
    viewer = Viewer(arm, live=False)
    for show in (
        lambda: viewer.save_html(tmp_path / "x.html", endless),
        lambda: viewer.play(endless),
    ):
        with pytest.raises(rd.InputError) as info:
            show()
        assert info.value.argument == "traj.t"
        assert "at most" in str(info.value) or "finite" in str(info.value)
    assert not (tmp_path / "x.html").exists()


@pytest.mark.slow
def test_a_long_trajectory_names_a_speed_that_plays_it(elbow_motion):
    arm, traj = elbow_motion
    long = dataclasses.replace(traj, t=traj.t * 3000.0)  # 6000 s: 180,000 frames at speed 1
    viewer = Viewer(arm, live=False)
    with pytest.raises(rd.InputError, match=r"pass a larger speed \(e.g. speed=(\d+)\)") as info:
        viewer.animate(long)
    speed = int(re.search(r"speed=(\d+)", str(info.value)).group(1))
    viewer.animate(long, speed=speed)  # the speed it names plays it
    assert viewer.window.tree.animation is not None


@pytest.mark.parametrize(
    "points",
    [
        [[0.0, 0.0, 0.0], [1e300, 0.0, 0.0]],
        [[0.0, 0.0, 0.0], [float("nan"), 0.0, 0.0]],
        [[0.0, 0.0, 0.0]],
        np.zeros((3, 2)),
        [[0.0, 0.0, 0.0], ["x", 0.0, 0.0]],
    ],
)
def test_draw_path_refuses_points_beyond_the_input_bound(elbow_motion, points):
    viewer = Viewer(elbow_motion[0], live=False)
    with pytest.raises(rd.InputError) as info:
        viewer.draw_path(points)
    assert info.value.argument == "points"
    # the bound itself: MAX_INPUT, or less where the page's float32 holds less
    bound = min(rd.checks.MAX_INPUT, float(np.finfo(np.float32).max))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow to infinity in the page
        viewer.draw_path([[0.0, 0.0, 0.0], [bound, 0.0, 0.0]])
    with pytest.raises(rd.InputError, match="beyond"):
        viewer.draw_path([[0.0, 0.0, 0.0], [2 * bound, 0.0, 0.0]])
