"""Meshcat in the browser: the arm and its motion, live and as a self-contained HTML page.

``rd.Viewer(arm)`` starts a Meshcat server bound to 127.0.0.1 only (robodyn's own launcher,
:mod:`robodyn.meshcat_server`; meshcat-python's binds every interface) or attaches to a running
one given its ZeroMQ URL, and draws the URDF's visual geometry through Pinocchio's
MeshcatVisualizer (primitive shapes for the textbook arms, meshes for example-robot-data
robots). Every drawing command is also kept in a local scene tree, so ``save_html`` writes a
page that needs no server and works offline; with a trajectory it holds a Meshcat animation at
the trajectory's real timing, playing on open. ``live=False`` skips the server altogether.

Needs the ``viz`` extra (meshcat; ``pip install robodyn[viz]``).
"""

from __future__ import annotations

import atexit
import math
import os
import select
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from robodyn.checks import check_writable
from robodyn.errors import RobodynError
from robodyn.urdf import captured_stderr, parser_reason

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator
    from robodyn.simulate import Trajectory

#: Frames per second of exported animations and of ``play``.
FPS = 30
SERVER_START_TIMEOUT = 30.0  # [s]
TRAIL_COLOR = 0xE07020


def _meshcat() -> Any:
    try:
        import meshcat
        import meshcat.geometry  # noqa: F401
    except ImportError as err:  # pragma: no cover - meshcat is a dependency
        raise RobodynError(
            "the viewer needs meshcat; you can install it by `pip install robodyn[viz]`"
        ) from err
    return meshcat


class SceneWindow:
    """A meshcat-python "window" that keeps the scene as meshcat's server does (latest object,
    transform, properties and animation per path) and forwards each command to a live server
    when it has one. :meth:`html` renders the kept scene as a self-contained page."""

    def __init__(self, zmq_url: str | None = None, web_url: str | None = None) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.zmq_url, self.web_url = zmq_url, web_url
        self._socket: Any = None
        if zmq_url is not None:
            import zmq

            self._socket = zmq.Context.instance().socket(zmq.REQ)
            self._socket.setsockopt(zmq.RCVTIMEO, int(SERVER_START_TIMEOUT * 1000))
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.connect(zmq_url)
            if web_url is None:
                self.web_url = self._request(b"url").decode("utf-8")
                # meshcat's own client reconnects after asking for the URL; so do we
                self._socket.close()
                self._socket = zmq.Context.instance().socket(zmq.REQ)
                self._socket.setsockopt(zmq.RCVTIMEO, int(SERVER_START_TIMEOUT * 1000))
                self._socket.setsockopt(zmq.LINGER, 0)
                self._socket.connect(zmq_url)

    def _request(self, *frames: bytes) -> bytes:
        import zmq

        assert self._socket is not None  # only called with a live server
        try:
            self._socket.send_multipart(list(frames))
            return bytes(self._socket.recv())
        except zmq.error.Again as err:
            raise RobodynError(
                f"the Meshcat server at {self.zmq_url} does not answer "
                f"(waited {SERVER_START_TIMEOUT:g} s)"
            ) from err

    def send(self, command: Any) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [part for part in data.get("path", "").split("/") if part]
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
        if self._socket is not None:
            self._request(kind.encode("utf-8"), data.get("path", "").encode("utf-8"), packed)

    def html(self) -> str:
        """The kept scene as a self-contained HTML page (Meshcat's viewer inlined)."""
        from meshcat.servers.tree import walk
        from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

        commands = []
        for node in walk(self.tree):
            blobs = [node.object, *node.properties, node.transform, node.animation]
            commands += [create_command(blob) for blob in blobs if blob is not None]
        script = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
        return _PAGE.format(script=script, commands="".join(commands))

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()
            self._socket = None


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>robodyn - MeshCat</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<script>
{script}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script>
</body>
</html>
"""


class Viewer:
    """The arm in Meshcat.

    Args:
        arm: the arm to show.
        open: open the live page in the default browser.
        url: attach to a running Meshcat server at this ZeroMQ URL (``tcp://127.0.0.1:6000``)
            instead of starting one.
        port: web port of the server robodyn starts (default: the first free one from 7000).
        live: False draws into the local scene only (for ``save_html``), with no server.

    Attributes:
        url: the page to open in a browser (None without a server).

    Raises:
        RobodynError: meshcat missing, a busy port, a server that does not start or answer,
            or meshes that cannot be loaded.
    """

    def __init__(
        self,
        arm: Manipulator,
        open: bool = False,
        url: str | None = None,
        port: int | None = None,
        *,
        live: bool = True,
    ) -> None:
        meshcat = _meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        self.arm = arm
        self._server: subprocess.Popen[bytes] | None = None
        zmq_url = web_url = None
        if live and url is None:
            self._server, zmq_url, web_url = _start_server(port)
        elif live:
            zmq_url = url
        try:
            self.window = SceneWindow(zmq_url, web_url)
            self.url: str | None = self.window.web_url
            self.meshcat = meshcat.Visualizer(window=self.window)
            self.visual_model = _visual_model(arm)
            self._viz = MeshcatVisualizer(arm.model, None, self.visual_model)
            self._viz.initViewer(viewer=self.meshcat)
            self._viz.loadViewerModel(rootNodeName=arm.name)
            self._tool = _end_effector_frame(arm)
            self._frame_nodes: list[str] = []
            self._place_camera()
            self.show(np.clip(np.zeros(arm.n), *arm.position_limits))
        except BaseException:
            if self._server is not None:  # no orphan server when the scene cannot be built
                _stop_server(self._server)
            raise
        if open and self.url:
            import webbrowser

            webbrowser.open(self.url, new=2)

    # --- drawing -------------------------------------------------------------------------

    def show(self, q: ArrayLike) -> None:
        """Draw the arm at joint positions q, shape (n,)."""
        config = self.arm.to_pinocchio(q)
        self._viz.display(config)
        self._config = config
        self._update_frames(config)

    def play(self, traj: Trajectory, speed: float = 1.0) -> None:
        """Play a trajectory in real time (``speed`` times faster) in the live viewer."""
        times, positions = self._frames(traj, speed)
        start = time.perf_counter()
        for t, q in zip(times, positions):
            delay = t / speed - (time.perf_counter() - start)
            if delay > 0:
                time.sleep(delay)
            self.show(q)

    def show_frames(self, frames: list[str] | None = None, scale: float = 0.15) -> None:
        """Draw coordinate triads (x red, y green, z blue) at the named frames (default: every
        joint's frame and the end effector), following the arm."""
        import meshcat.geometry as g

        model = self.arm.model
        names = frames if frames is not None else [*self.arm.joint_names, self._tool_name()]
        for name in names:
            if not model.existFrame(name):
                known = ", ".join(f.name for f in model.frames)
                raise RobodynError(f"{self.arm.name} has no frame {name!r}; frames: {known}")
        self._frame_nodes = names
        for name in names:
            self.meshcat[f"{self.arm.name}/frames/{name}"].set_object(g.triad(scale))
        self._update_frames(self._config)

    def draw_trail(self, traj: Trajectory) -> None:
        """Draw the end effector's path over the trajectory as a line."""
        import meshcat.geometry as g

        _check_width(self.arm, traj)
        points = np.array([self._tool_position(q) for q in traj.q]).T
        self.meshcat[f"{self.arm.name}/trail"].set_object(
            g.Line(g.PointsGeometry(points), g.LineBasicMaterial(color=TRAIL_COLOR, linewidth=2))
        )

    def save_html(
        self,
        path: str | os.PathLike[str],
        traj: Trajectory | None = None,
        *,
        trail: bool = False,
        frames: bool = False,
        speed: float = 1.0,
    ) -> Path:
        """Write a self-contained HTML page (no server, works offline) of the scene; with a
        trajectory, a Meshcat animation of it at its real timing (``speed`` times faster),
        playing in a loop on open. ``trail`` draws the end effector's path, ``frames`` the
        joint frames. Returns the path written.

        Raises:
            RobodynError: a trajectory of another arm, or a path that cannot be written.
        """
        path = Path(path)
        check_writable(path)
        if frames:
            self.show_frames()
        if traj is not None:
            if trail:
                self.draw_trail(traj)
            self._animate(traj, speed)
        try:
            path.write_text(self.window.html(), encoding="utf-8")
        except OSError as err:
            raise RobodynError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
        return path

    def close(self) -> None:
        """Stop the server robodyn started (if any)."""
        self.window.close()
        if self._server is not None:
            _stop_server(self._server)
            self._server = None

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer({self.arm.name!r}, url={self.url!r})"

    # --- internals -----------------------------------------------------------------------

    def _frames(self, traj: Trajectory, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Times (from 0) and joint positions at FPS frames per second of playback."""
        _check_width(self.arm, traj)
        if not (math.isfinite(speed) and speed > 0):
            raise RobodynError(f"speed must be a finite number > 0, got {speed!r}")
        t = np.asarray(traj.t, dtype=float) - traj.t[0]
        count = max(2, int(math.floor(t[-1] / speed * FPS)) + 1) if len(t) > 1 else 1
        times = np.linspace(0.0, count / FPS * speed, count) if len(t) > 1 else t
        times = np.minimum(times, t[-1])
        q = np.column_stack([np.interp(times, t, traj.q[:, j]) for j in range(self.arm.n)])
        return times, q

    def _animate(self, traj: Trajectory, speed: float) -> None:
        from meshcat.animation import Animation

        times, positions = self._frames(traj, speed)
        animation = Animation(default_framerate=FPS)
        model, data = self.arm.model, self._viz.data
        geometry_data = self._viz.visual_data
        for frame, q in enumerate(positions):
            config = self.arm.to_pinocchio(q)
            pin.forwardKinematics(model, data, config)
            pin.updateGeometryPlacements(model, data, self.visual_model, geometry_data)
            pin.updateFramePlacements(model, data)
            with animation.at_frame(self.meshcat, frame) as at:
                for k, visual in enumerate(self.visual_model.geometryObjects):
                    node = self._viz.getViewerNodeName(visual, pin.GeometryType.VISUAL)
                    T = geometry_data.oMg[k].homogeneous @ np.diag([*visual.meshScale, 1.0])
                    at[node.removeprefix("/")].set_transform(T)
                for name in self._frame_nodes:
                    placement = data.oMf[model.getFrameId(name)].homogeneous
                    at[f"{self.arm.name}/frames/{name}"].set_transform(placement)
        self.meshcat.set_animation(animation, play=True, repetitions=10**6)

    def _update_frames(self, config: np.ndarray) -> None:
        if not self._frame_nodes:
            return
        model, data = self.arm.model, self._viz.data
        pin.framesForwardKinematics(model, data, config)
        for name in self._frame_nodes:
            placement = data.oMf[model.getFrameId(name)].homogeneous
            self.meshcat[f"{self.arm.name}/frames/{name}"].set_transform(placement)

    def _tool_name(self) -> str:
        return str(self.arm.model.frames[self._tool].name)

    def _tool_position(self, q: np.ndarray) -> np.ndarray:
        model, data = self.arm.model, self._viz.data
        pin.framesForwardKinematics(model, data, self.arm.to_pinocchio(q))
        return np.array(data.oMf[self._tool].translation)

    def _place_camera(self) -> None:
        """Look at the arm's workspace from the front (-y), a little above, far enough to see
        its reach."""
        reach = _reach(self.arm)
        distance = max(1.0, 1.7 * reach)
        # Meshcat's camera sits in a y-up frame: (x, y, z)_camera = (x, z, -y)_world
        position = [0.3 * distance, 0.3 * distance, distance]
        self.meshcat["/Cameras/default/rotated/<object>"].set_property("position", position)
        self.meshcat["/Cameras/default"].set_transform(
            pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3 * reach])).homogeneous
        )


# --- geometry ----------------------------------------------------------------------------------


def _visual_model(arm: Manipulator) -> pin.GeometryModel:
    dirs = [str(d) for d in arm.package_dirs]
    # the validated XML (comments and DTD dropped), as the dynamics model was built from
    xml = arm._parsed.xml
    with captured_stderr() as stderr:
        try:
            model = pin.buildGeomFromUrdfString(arm.model, xml, pin.GeometryType.VISUAL, None, dirs)
        except (RuntimeError, ValueError) as err:
            reason = str(err).splitlines()[0] if str(err) else "a mesh could not be loaded"
            raise RobodynError(
                f"cannot load the visual geometry of {arm.name}: {reason}; package folders "
                f"searched: {', '.join(dirs) or 'none'}"
            ) from err
    complaint = parser_reason(stderr.getvalue())
    if complaint:  # urdfdom skips a visual it cannot parse, and says so
        raise RobodynError(f"the visual geometry of {arm.name} is malformed: {complaint}")
    return model


def _end_effector_frame(arm: Manipulator) -> int:
    """The frame named ``tool`` if any, else the last body frame of the model."""
    model = arm.model
    if model.existFrame("tool"):
        return int(model.getFrameId("tool"))
    bodies = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    return bodies[-1] if bodies else len(model.frames) - 1


def _reach(arm: Manipulator) -> float:
    """Distance [m] from the base to the farthest frame at the middle and upper limits."""
    model = arm.model
    data = model.createData()
    lower, upper = arm.position_limits
    far = 0.0
    for q in (np.clip(np.zeros(arm.n), lower, upper), np.where(np.isfinite(upper), upper, 0.0)):
        pin.framesForwardKinematics(model, data, arm.to_pinocchio(q))
        far = max([far, *(float(np.linalg.norm(f.translation)) for f in data.oMf)])
    return max(far, 0.3)


def _check_width(arm: Manipulator, traj: Trajectory) -> None:
    width = traj.q.shape[1] if traj.q.ndim == 2 else None
    if width != arm.n or len(traj.t) == 0:
        raise RobodynError(
            f"the trajectory has {width} joint columns ({traj.robot or 'unnamed robot'}), "
            f"expected {arm.n} for {arm.name} (joints: {', '.join(arm.joint_names)})"
        )


# --- the server --------------------------------------------------------------------------------


def _start_server(port: int | None) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start robodyn's loopback Meshcat server; returns (process, zmq_url, web_url)."""
    args = [sys.executable, "-u", "-m", "robodyn.meshcat_server"]
    if port is not None:
        if not (isinstance(port, int) and 0 < port < 65536):
            raise RobodynError(f"port must be an integer in 1..65535, got {port!r}")
        args += ["--port", str(port)]
    # unbuffered pipes: select() must see every line the server writes
    process = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, bufsize=0
    )
    lines: list[str] = []
    deadline = time.monotonic() + SERVER_START_TIMEOUT
    assert process.stdout is not None and process.stderr is not None
    while len(lines) < 2:
        remaining = deadline - time.monotonic()
        ready, _, _ = select.select([process.stdout], [], [], max(remaining, 0))
        line = process.stdout.readline().decode("utf-8").strip() if ready else ""
        if line:
            lines.append(line)
        elif process.poll() is not None or remaining <= 0:
            if process.poll() is None:
                process.kill()
            process.wait()
            error = process.stderr.read().decode("utf-8", errors="replace").strip()
            _stop_server(process)
            message = error.splitlines()[-1] if error else "it did not start in time"
            raise RobodynError(
                f"the Meshcat server did not start: {message.removeprefix('error: ')}"
            )
    zmq_url, web_url = (line.split("=", 1)[1] for line in lines)
    atexit.register(_stop_server, process)
    return process, zmq_url, web_url


def _stop_server(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.kill()
    process.wait()
    for stream in (process.stdout, process.stderr):
        if stream is not None:
            stream.close()
