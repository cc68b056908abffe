"""Find a ROS package's folder, for ``package://NAME/...`` mesh URIs.

The folders searched, in order (:func:`search_folders`): the folders given
(``rd.load(..., package_dirs=)``), ``ROS_PACKAGE_PATH``, ROS 2's ``AMENT_PREFIX_PATH`` (their
``share`` folders), the URDF's own ancestors and the installed example-robot-data. In each
folder F, package NAME is F itself (named NAME, or holding a ``package.xml`` whose ``<name>``
is NAME), F/NAME, or a child of F whose ``package.xml`` names NAME.
"""

from __future__ import annotations

import importlib.util
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from robodyn.errors import PackageNotFoundError

#: children of a folder looked at for a package.xml naming the package (a bigger folder is
#: searched only by its own name and F/NAME)
MAX_CHILDREN = 500

#: ancestors of a URDF searched (Pinocchio looks at eight)
MAX_ANCESTORS = 8

_URI = re.compile(r"package://([^/\s\"'<>]+)/([^\"'<>]*)")


def search_folders(
    package_dirs: Iterable[str | os.PathLike[str]] = (), urdf: str | os.PathLike[str] | None = None
) -> list[Path]:
    """The folders searched for packages, in order, without repeats: ``package_dirs``,
    ``ROS_PACKAGE_PATH``, ``<prefix>/share`` of each ``AMENT_PREFIX_PATH`` prefix, the
    nearest ancestors of the file ``urdf`` (when it is one; :data:`MAX_ANCESTORS`, not /)
    and example-robot-data's folder."""
    folders = [Path(d).expanduser() for d in package_dirs]
    folders += [Path(d).expanduser() for d in _env_list("ROS_PACKAGE_PATH")]
    folders += [Path(d) / "share" for d in _env_list("AMENT_PREFIX_PATH")]
    if urdf is not None and Path(urdf).is_file():
        folders += _ancestors(Path(urdf))
    erd = example_robot_data_folder()
    if erd is not None:
        folders.append(erd)
    seen: set[Path] = set()
    unique = []
    for folder in folders:
        key = folder.absolute()
        if key not in seen:
            seen.add(key)
            unique.append(folder)
    return unique


def find_package(name: str, folders: Sequence[Path]) -> list[Path]:
    """Every folder of package ``name`` in ``folders``, in the order searched (see the
    module)."""
    found: list[Path] = []
    for candidate in _packages(name, folders):
        if candidate not in found:
            found.append(candidate)
    return found


def resolve(uri: str, folders: Sequence[Path], what: str = "a mesh") -> Path:
    """The file that ``package://NAME/REST`` names: REST in the first folder of package NAME
    that holds it.

    Raises:
        PackageNotFoundError: no folder of NAME in ``folders``, or none that holds REST.
    """
    match = _URI.fullmatch(uri)
    if match is None:
        raise PackageNotFoundError(
            f"{what}: {uri!r} is no package://NAME/PATH URI", "", tuple(folders)
        )
    name, rest = match.groups()
    for package in _packages(name, folders):  # lazily: the first one holding it wins
        if (package / rest).is_file():
            return package / rest
    packages = find_package(name, folders)
    searched = ", ".join(str(f) for f in folders) or "none"
    hint = (
        "give the folder holding it to rd.load(path, package_dirs=[...]) or list it in "
        "ROS_PACKAGE_PATH"
    )
    if packages:
        where = ", ".join(str(p) for p in packages)
        reason = f"package {name!r} (at {where}) has no file {rest!r}"
    else:
        reason = f"no package {name!r} in the folders searched ({searched}); {hint}"
    raise PackageNotFoundError(f"{what} {uri} is found nowhere: {reason}", name, tuple(folders))


def with_visual_meshes_resolved(xml: str, folders: Sequence[Path], what: str) -> str:
    """``xml`` (a URDF) with the ``package://`` filename of each ``<visual>`` mesh replaced by
    the file's absolute path (collision meshes are left as they are).

    Raises:
        PackageNotFoundError: a visual mesh found nowhere (named with ``what``).
    """
    root = ET.fromstring(xml.encode("utf-8"))  # bytes: an encoding declaration is fine
    uris = {
        mesh.get("filename", "")
        for mesh in root.iterfind(".//visual/geometry/mesh")
        if mesh.get("filename", "").startswith("package://")
    }
    if not uris:
        return xml
    paths = {uri: resolve(uri, folders, what) for uri in sorted(uris)}

    def replaced(match: re.Match[str]) -> str:
        uri = match.group(3)
        path = paths.get(uri)
        if path is None:
            return match.group(0)
        return f"{match.group(1)}{match.group(2)}{path.resolve()}{match.group(2)}"

    return re.sub(r"(filename\s*=\s*)([\"'])(package://[^\"']*)\2", replaced, xml)


def example_robot_data_folder() -> Path | None:
    """The installed example-robot-data's package folder (``<prefix>/share/
    example-robot-data``, holding ``robots/``), or None. Found without importing it."""
    candidates = []
    try:
        spec = importlib.util.find_spec("example_robot_data")
    except (ImportError, ValueError):  # pragma: no cover - a broken install
        spec = None
    if spec is not None and spec.origin:
        # <prefix>/lib/pythonX.Y/site-packages/example_robot_data/__init__.py
        candidates.append(Path(spec.origin).resolve().parents[4] / "share")
    candidates += [Path(p, "..", "..", "..", "share") for p in sys.path if p]
    for share in candidates:
        folder = share / "example-robot-data"
        if (folder / "robots").is_dir():
            return folder.resolve()
    return None


def _env_list(variable: str) -> list[str]:
    return [part for part in os.environ.get(variable, "").split(os.pathsep) if part]


def _ancestors(urdf: Path) -> list[Path]:
    """The URDF's nearest :data:`MAX_ANCESTORS` folders, the filesystem's root left out (a
    package lives in a workspace, not at /)."""
    return [p for p in urdf.resolve().parents if p.parent != p][:MAX_ANCESTORS]


def _packages(name: str, folders: Sequence[Path]) -> Iterator[Path]:
    for folder in folders:
        yield from _candidates(name, folder)


def _candidates(name: str, folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    found = []
    if folder.name == name or _package_name(folder) == name:
        found.append(folder)
    if (folder / name).is_dir():
        found.append(folder / name)
    try:
        children = sorted(folder.iterdir())
    except OSError:
        children = []
    if len(children) <= MAX_CHILDREN:
        found += [c for c in children if c.name != name and _package_name(c) == name]
    return found


def _package_name(folder: Path) -> str | None:
    """The ``<name>`` of ``folder``'s package.xml, or None."""
    manifest = folder / "package.xml"
    try:
        if not manifest.is_file():
            return None
        element = ET.parse(manifest).getroot().find("name")
    except (OSError, ET.ParseError):
        return None
    return None if element is None or element.text is None else element.text.strip()
