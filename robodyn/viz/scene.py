"""The Meshcat scene robodyn draws into: meshcat-python's window protocol, with every command
also kept in a local scene tree (so that a page can be written without a server).

Needs the ``viz`` extra (meshcat; ``pip install robodyn[viz]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robodyn.errors import RobodynError
from robodyn.optional import require

#: Seconds to wait for the Meshcat server to answer.
SERVER_TIMEOUT = 30.0


def import_meshcat() -> Any:
    """The meshcat module (with meshcat.geometry).

    Raises:
        MissingDependencyError: meshcat is missing (the ``viz`` extra).
    """
    require("meshcat.geometry", "the Meshcat viewer")
    return require("meshcat", "the Meshcat viewer")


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
            self._socket.setsockopt(zmq.RCVTIMEO, int(SERVER_TIMEOUT * 1000))
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.connect(zmq_url)
            if web_url is None:
                self.web_url = self._request(b"url").decode("utf-8")
                # meshcat's own client reconnects after asking for the URL; so do we
                self._socket.close()
                self._socket = zmq.Context.instance().socket(zmq.REQ)
                self._socket.setsockopt(zmq.RCVTIMEO, int(SERVER_TIMEOUT * 1000))
                self._socket.setsockopt(zmq.LINGER, 0)
                self._socket.connect(zmq_url)

    def _request(self, *frames: bytes) -> bytes:
        import zmq

        if self._socket is None:
            raise RobodynError("this scene has no Meshcat server (live=False)")
        try:
            self._socket.send_multipart(list(frames))
            return bytes(self._socket.recv())
        except zmq.error.Again as err:
            raise RobodynError(
                f"the Meshcat server at {self.zmq_url} does not answer "
                f"(waited {SERVER_TIMEOUT:g} s)"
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

    def transforms(self) -> dict[str, np.ndarray]:
        """The transform kept for each node: its path (``"/meshcat/..."``) -> (4, 4) matrix
        relative to the node's parent."""
        import umsgpack

        found: dict[str, np.ndarray] = {}
        pending = [("", self.tree)]
        while pending:
            path, node = pending.pop()
            if node.transform is not None:
                matrix = umsgpack.unpackb(node.transform)["matrix"]  # column-major
                found[path] = np.array(matrix, dtype=float).reshape(4, 4).T
            pending += [(f"{path}/{name}", child) for name, child in node.items()]
        return found

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()
            self._socket = None
