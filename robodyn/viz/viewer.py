"""Meshcat in the browser: the arm and its motion, live and as a self-contained HTML page.

``rd.Viewer(arm)`` starts a Meshcat server bound to 127.0.0.1 only (robodyn's own launcher,
:mod:`robodyn.viz.server`; meshcat-python's binds every interface) or attaches to a running
one given its ZeroMQ URL, and draws the URDF's visual geometry through Pinocchio's
MeshcatVisualizer (primitive shapes for the textbook arms, meshes for example-robot-data
robots). Every drawing command is also kept in a local scene tree, so ``save_html`` writes a
page that needs no server and works offline; with a trajectory it holds a Meshcat animation at
the trajectory's real timing, playing on open. ``live=False`` skips the server altogether.

Needs the ``viz`` extra (meshcat; ``pip install robodyn[viz]``).
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from robodyn.checks import (
    MAX_INPUT,
    check_arm,
    check_block,
    check_bool,
    check_path,
    check_scalar,
    refused,
    shape_refused,
)
from robodyn.cpp_messages import captured_stderr, parser_reason, without_source_paths
from robodyn.errors import RobodynError
from robodyn.packages import search_folders, with_visual_meshes_resolved
from robodyn.viz.page import write_page
from robodyn.viz.scene import SceneWindow, import_meshcat
from robodyn.viz.server import start_server, stop_server

if TYPE_CHECKING:
    from robodyn.actuators.plant import Plant
    from robodyn.manipulator import Manipulator
    from robodyn.simulation import Trajectory

#: Frames per second of exported animations and of ``play``.
FPS = 30
#: Most frames of one animation or playback (an hour at 30 fps).
MAX_FRAMES = 108_000
#: The playback speeds ``play`` and ``save_html`` take (times faster than real time).
MIN_SPEED, MAX_SPEED = 1e-3, 1e3
#: Largest coordinate [m] of a drawn path: MAX_INPUT, or the page's float32 range if less.
MAX_POSITION = min(MAX_INPUT, float(np.finfo(np.float32).max))
TRAIL_COLOR = 0xE07020
TARGET_COLOR = 0x2080E0


class Viewer:
    """The arm in Meshcat.

    Args:
        arm: the arm to show (a plant from ``rd.actuated`` shows its arm, ``plant.arm``).
        open: open the live page in the default browser.
        url: attach to a running Meshcat server at this ZeroMQ URL (``tcp://127.0.0.1:6000``)
            instead of starting one.
        port: web port of the server robodyn starts (default: the first free one from 7000).
        live: False draws into the local scene only (for ``save_html``), with no server.

    Attributes:
        url: the page to open in a browser (None without a server).

    Raises:
        InputError: ``arm`` is neither an arm nor a plant.
        MissingDependencyError: meshcat missing.
        RobodynError: a busy port, a server that does not start or answer, or meshes that
            cannot be loaded.
    """

    def __init__(
        self,
        arm: Manipulator | Plant,
        open: bool = False,
        url: str | None = None,
        port: int | None = None,
        *,
        live: bool = True,
    ) -> None:
        from robodyn.actuators.plant import Plant

        check_arm(arm, "rd.Viewer", plants=True)
        meshcat = import_meshcat()
        from pinocchio.visualize import MeshcatVisualizer

        if isinstance(arm, Plant):
            arm = arm.arm
        self.arm: Manipulator = arm
        self._server: subprocess.Popen[bytes] | None = None
        zmq_url = web_url = None
        if live and url is None:
            self._server, zmq_url, web_url = start_server(port)
        elif live:
            zmq_url = _checked_url(url)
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
                stop_server(self._server)
            raise
        if open and self.url:
            import webbrowser

            webbrowser.open(self.url, new=2)

    @property
    def server_pid(self) -> int | None:
        """The process id of the Meshcat server this viewer started; None when it started none
        (``live=False``, or attached to a running server by ``url``)."""
        return None if self._server is None else self._server.pid

    def transforms(self) -> dict[str, np.ndarray]:
        """The transform last sent for each node of the scene: its Meshcat path (e.g.
        ``"/meshcat/elbow/visuals/link2_0"``, ``"/meshcat/elbow/frames/tool"``) -> (4, 4)
        homogeneous matrix, [m], relative to the node's parent (the arm's nodes hang from the
        world, so world <- node)."""
        return self.window.transforms()

    # --- drawing -------------------------------------------------------------------------

    def show(self, q: ArrayLike) -> None:
        """Draw the arm at joint positions q, shape (n,) (one state: no stacked rows).

        Raises:
            InputError: q is no finite vector of shape (n,).
        """
        config = self.arm.to_pinocchio(self.arm.joints.vector(q, "q"))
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
        joint's frame and the end effector), following the arm; ``scale``: their length [m].

        Raises:
            RobodynError: an unknown frame name, or a scale that is not a number > 0.
        """
        import meshcat.geometry as g

        scale = check_scalar(scale, "scale", minimum=0.0, strict=True, maximum=1e3)
        model = self.arm.model
        names = frames if frames is not None else [*self.arm.joint_names, self._tool_name()]
        if isinstance(names, str) or not isinstance(names, (list, tuple)):
            raise RobodynError(f"frames must be a list of frame names, got {names!r:.60}")
        for name in names:
            if not isinstance(name, str) or not model.existFrame(name):
                known = ", ".join(f.name for f in model.frames)
                raise RobodynError(f"{self.arm.name} has no frame {name!r}; frames: {known}")
        self._frame_nodes = names
        for name in names:
            self.meshcat[f"{self.arm.name}/frames/{name}"].set_object(g.triad(scale))
        self._update_frames(self._config)

    def draw_trail(self, traj: Trajectory) -> None:
        """Draw the end effector's path over the trajectory as a line."""

        check_trajectory(self.arm, traj)
        self.draw_path(np.array([self._tool_position(q) for q in traj.q]), "trail", TRAIL_COLOR)

    def draw_path(self, points: ArrayLike, name: str = "target", color: int = TARGET_COLOR) -> None:
        """Draw a polyline through ``points``, shape (N, 3), world coordinates [m] (e.g. the
        target path of a task-space controller), as scene node ``<arm>/<name>``.

        Raises:
            InputError: points not of shape (N, 3) with N >= 2, or not finite and within
                MAX_POSITION.
        """
        import meshcat.geometry as g

        path = check_block(points, "points", 3, bound=MAX_POSITION)
        if len(path) < 2:
            raise shape_refused("points", "shape (N, 3), N >= 2", path.shape)
        if not isinstance(name, str) or not name or "/" in name:
            raise RobodynError(f"name must be a non-empty str without '/', got {name!r:.40}")
        if isinstance(color, bool) or not isinstance(color, int) or not 0 <= color <= 0xFFFFFF:
            raise RobodynError(f"color must be an int 0x000000..0xFFFFFF, got {color!r:.40}")
        line = g.Line(g.PointsGeometry(path.T), g.LineBasicMaterial(color=color, linewidth=2))
        self.meshcat[f"{self.arm.name}/{name}"].set_object(line)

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
            InputError: trail or frames not a bool.
            RobodynError: a trajectory of another arm or without samples, or a path that
                cannot be written.
        """
        path = check_path(path, "path")
        trail, frames = check_bool(trail, "trail"), check_bool(frames, "frames")
        if frames:
            self.show_frames()
        if traj is not None:
            if trail:
                self.draw_trail(traj)
            self._animate(traj, speed)
        return write_page(self.window, path)

    def close(self) -> None:
        """Stop the server robodyn started (if any)."""
        self.window.close()
        if self._server is not None:
            stop_server(self._server)
            self._server = None

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer({self.arm.name!r}, url={self.url!r})"

    def _repr_html_(self) -> str:
        """The scene inline in Jupyter: the self-contained page (animation included) in an
        iframe, so it shows without a server and stays in the saved notebook."""
        import html

        from robodyn.viz.page import scene_html

        page = html.escape(scene_html(self.window), quote=True)
        return (
            f'<iframe srcdoc="{page}" style="width: 100%; height: 420px; border: none" '
            'title="robodyn Meshcat scene"></iframe>'
        )

    def animate(self, traj: Trajectory, speed: float = 1.0) -> Viewer:
        """Add traj's motion to the scene as a Meshcat animation (what :meth:`save_html`
        writes); returns the viewer, so that a notebook cell ending in it shows the motion."""
        self._animate(traj, speed)
        return self

    # --- internals -----------------------------------------------------------------------

    def _frames(self, traj: Trajectory, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Times (from 0) and joint positions at FPS frames per second of playback."""
        check_trajectory(self.arm, traj)
        speed = check_scalar(speed, "speed", minimum=MIN_SPEED, maximum=MAX_SPEED)
        t = np.asarray(traj.t, dtype=float) - traj.t[0]
        if not np.isfinite(t).all():
            bad = repr(traj.t[~np.isfinite(t)][0])
            raise refused("traj.t", "finite times [s] to play", bad)
        frames = t[-1] / speed * FPS
        if not frames <= MAX_FRAMES:
            needed = t[-1] * FPS / MAX_FRAMES  # finite: t[-1] is, and FPS / MAX_FRAMES < 1
            advice = (
                f"pass a larger speed (e.g. speed={math.ceil(needed)})"
                if needed <= MAX_SPEED
                else f"even at speed {MAX_SPEED:g} it takes more: play a part of it"
            )
            raise refused(
                "traj.t",
                f"at most {MAX_FRAMES} frames: duration / speed <= {MAX_FRAMES / FPS:g} s",
                f"{t[-1]:.6g} s at speed {speed:g}",
                f"playing {t[-1]:.6g} s at speed {speed:g} takes {frames:.3g} frames at {FPS} "
                f"fps; at most {MAX_FRAMES}: {advice}",
            )
        # frames every 1/FPS s of playback; the last one shows the end
        count = int(math.ceil(frames - 1e-9)) + 1 if len(t) > 1 else 1
        times = np.minimum(np.arange(count) / FPS * speed, t[-1])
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
    folders = search_folders(arm.package_dirs, arm.description.source)
    dirs = [str(d) for d in folders]
    # the validated XML (comments and DTD dropped), as the dynamics model was built from, with
    # its visual meshes' package:// URIs resolved (robodyn.packages; PackageNotFoundError)
    xml = visual_urdf(arm, folders)
    with captured_stderr() as stderr:
        try:
            model = pin.buildGeomFromUrdfString(arm.model, xml, pin.GeometryType.VISUAL, None, dirs)
        except (RuntimeError, ValueError) as err:
            reason = without_source_paths(str(err)) or "a mesh could not be loaded"
            raise RobodynError(
                f"cannot load the visual geometry of {arm.name}: {reason}; package folders "
                f"searched: {', '.join(dirs) or 'none'}"
            ) from err
    complaint = parser_reason(stderr.getvalue())
    if complaint:  # urdfdom skips a visual it cannot parse, and says so
        raise RobodynError(f"the visual geometry of {arm.name} is malformed: {complaint}")
    return model


def visual_urdf(arm: Manipulator, folders: list[Path] | None = None) -> str:
    """``arm``'s URDF with each visual mesh's ``package://`` URI replaced by its file's path.

    Raises:
        PackageNotFoundError: a visual mesh found in none of the folders searched
            (:func:`robodyn.packages.search_folders`).
    """
    if folders is None:
        folders = search_folders(arm.package_dirs, arm.description.source)
    what = f"cannot load the visual geometry of {arm.name}: mesh"
    return with_visual_meshes_resolved(arm.parsed_urdf.xml, folders, what)


def _end_effector_frame(arm: Manipulator) -> int:
    """The arm's declared tool (``<robodyn:tool>``, as MJCF arms have), else the frame named
    ``tool`` if any, else the last body frame of the model."""
    model = arm.model
    if arm.description.urdf.tool is not None:
        return int(model.getFrameId(arm.tool))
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


def _checked_url(url: object) -> str:
    """A ZeroMQ URL ``tcp://HOST:PORT`` of a Meshcat server.

    Raises:
        RobodynError: anything else.
    """
    match = re.fullmatch(r"tcp://([A-Za-z0-9.\-]+|\[[0-9a-fA-F:]+\]):(\d{1,5})", str(url))
    if not isinstance(url, str) or match is None or not 0 < int(match.group(2)) < 65536:
        raise RobodynError(
            f"url must be a Meshcat server's ZeroMQ URL such as tcp://127.0.0.1:6000, got {url!r}"
        )
    return url


def check_trajectory(arm: Manipulator, traj: Trajectory) -> None:
    """Refuse anything but a trajectory of ``arm``: its joint columns, and its robot and joint
    names when it has them (a hand-built trajectory may have none).

    Raises:
        RobodynError: not an rd.Trajectory, no samples, or another arm's.
    """
    from robodyn.simulation import Trajectory

    if not isinstance(traj, Trajectory):
        raise RobodynError(
            f"expected an rd.Trajectory (from rd.simulate or rd.Trajectory.load), got "
            f"{type(traj).__name__}"
        )
    if len(traj.t) == 0:
        raise RobodynError(
            f"the trajectory has no samples; expected at least one (a trajectory of "
            f"{arm.name} from rd.simulate or rd.Trajectory.load)"
        )
    width = traj.q.shape[1] if traj.q.ndim == 2 else None
    if width != arm.n:
        raise RobodynError(
            f"the trajectory has {width} joint columns ({traj.robot or 'unnamed robot'}), "
            f"expected {arm.n} for {arm.name} (joints: {', '.join(arm.joint_names)})"
        )
    names = traj.joint_names or arm.joint_names
    if (traj.robot or arm.name) != arm.name or list(names) != list(arm.joint_names):
        raise RobodynError(
            f"the trajectory is of {traj.robot or 'an unnamed robot'} (joints "
            f"{', '.join(names)}), not of {arm.name} (joints {', '.join(arm.joint_names)}): "
            "show it in a viewer of its own arm"
        )
