"""A self-contained HTML page of a Meshcat scene: Meshcat's viewer inlined, the scene's
commands replayed on load; it needs no server and no network."""

from __future__ import annotations

from pathlib import Path

from robodyn.checks import check_writable
from robodyn.errors import RobodynError
from robodyn.viz.scene import SceneWindow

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


def scene_html(scene: SceneWindow) -> str:
    """The kept scene as a self-contained HTML page (Meshcat's viewer inlined)."""
    from meshcat.servers.tree import walk
    from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

    commands = []
    for node in walk(scene.tree):
        blobs = [node.object, *node.properties, node.transform, node.animation]
        commands += [create_command(blob) for blob in blobs if blob is not None]
    script = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    return _PAGE.format(script=script, commands="".join(commands))


def write_page(scene: SceneWindow, path: Path) -> Path:
    """Write :func:`scene_html` of ``scene`` to ``path``; returns the path.

    Raises:
        RobodynError: the path cannot be written.
    """
    check_writable(path)
    try:
        path.write_text(scene_html(scene), encoding="utf-8")
    except OSError as err:
        raise RobodynError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
    return path
