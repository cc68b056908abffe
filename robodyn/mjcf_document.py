"""The MJCF document robodyn reads and the one it gives Pinocchio's MJCF parser.

Read: the file with its ``<include>`` files in place (an included file's root, ``<mujoco>`` or
``<mujocoinclude>``, dropped). Rewritten for Pinocchio (after :mod:`robodyn.mjcf_frames`): the
unnamed bodies and joints named, the root bodies gathered in one body at the world's origin
(:data:`ROOT_BODY`), the compiler first and its asset folders absolute.
"""

from __future__ import annotations

import copy
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from lxml import etree

from robodyn.errors import URDFError

PARSER = etree.XMLParser(
    resolve_entities=False, no_network=True, load_dtd=False, remove_comments=True, remove_pis=True
)
#: The compiler's asset folders (relative to the model's file).
ASSET_FOLDERS = ("meshdir", "texturedir", "assetdir")
#: Most nested ``<include>`` files followed.
MAX_INCLUDES = 16


def bodies(
    parent: etree._Element, childclass: str | None
) -> Iterator[tuple[etree._Element, str | None]]:
    """Bodies below ``parent``, depth first, each with the childclass in force inside it."""
    for body in parent.findall("body"):
        inner = body.get("childclass") or childclass
        yield body, inner
        yield from bodies(body, inner)


def document(data: bytes, path: Path, depth: int) -> etree._Element:
    """The MJCF document with its ``<include file=...>`` elements replaced by the included
    files' contents.

    Raises:
        URDFError: unreadable XML, an include missing or nested too deep.
    """
    try:
        root = etree.fromstring(data, PARSER)
    except etree.XMLSyntaxError as err:
        raise URDFError(f"{path}: not readable as XML: {err}", element="mujoco") from None
    if depth == 0 and root.tag != "mujoco":
        raise URDFError(f"{path}: the root element is <{root.tag}>, not <mujoco>", element="mujoco")
    for include in list(root.iter("include")):
        name = include.get("file")
        if depth >= MAX_INCLUDES or not name:
            raise URDFError(
                f"{path}: an <include> without a file or nested too deep", element="include"
            )
        target = path.parent / name
        if not target.is_file():
            raise URDFError(
                f"{path}: <include file={name!r}>: no file at {target}", element="include"
            )
        included = document(target.read_bytes(), target, depth + 1)
        parent = include.getparent()
        assert parent is not None  # the root is <mujoco>, never an <include>
        index = parent.index(include)
        parent.remove(include)
        whole = included.tag in ("mujoco", "mujocoinclude")
        for offset, child in enumerate(included if whole else [included]):
            parent.insert(index + offset, child)
    return root


#: The body robodyn wraps a world's several root bodies in (Pinocchio's parser reads one).
ROOT_BODY = "robodyn_root"


def one_root_body(root: etree._Element) -> None:
    """Put the bodies of ``<worldbody>`` into one body at the world's origin (Pinocchio's MJCF
    parser reads the first tree only, and drops the pose of a root body without a joint)."""
    worldbody = root.find("worldbody")
    bodies = [] if worldbody is None else worldbody.findall("body")
    if worldbody is None or not bodies:
        return
    taken = {e.get("name") for e in worldbody.iter("body")}
    name, k = ROOT_BODY, 1
    while name in taken:
        k += 1
        name = f"{ROOT_BODY}_{k}"
    wrapper = etree.Element("body", name=name)
    worldbody.insert(worldbody.index(bodies[0]), wrapper)
    for body in bodies:
        wrapper.append(body)


def name_bodies_and_joints(root: etree._Element) -> None:
    """Name the unnamed bodies (``body_<k>``, k their MuJoCo id: depth first from 1) and
    joints (``<body>_joint<k>``, k their place in the body), each name new in the file."""
    taken = {str(e.get("name")) for e in root.iter() if e.get("name") is not None}
    taken.add(ROOT_BODY)

    def fresh(name: str) -> str:
        k, candidate = 1, name
        while candidate in taken:
            k += 1
            candidate = f"{name}_{k}"
        taken.add(candidate)
        return candidate

    worldbody = root.find("worldbody")
    found = [] if worldbody is None else [body for body, _ in bodies(worldbody, None)]
    for k, body in enumerate(found, start=1):
        if body.get("name") is None:
            body.set("name", fresh(f"body_{k}"))
    for body in found:
        joints = [e for e in body if e.tag in ("joint", "freejoint")]
        for k, joint in enumerate(joints):
            if joint.get("name") is None:
                joint.set("name", fresh(f"{body.get('name')}_joint{k}"))


@contextmanager
def for_pinocchio(path: Path, root: etree._Element) -> Iterator[Path]:
    """The rewritten document (includes followed, frames flattened, poses explicit, one root
    body) as a file Pinocchio can read, in a temporary folder, its asset folders made absolute
    (MuJoCo reads them relative to ``path``)."""
    merged = copy.deepcopy(root)
    compilers = merged.findall("compiler") or [etree.Element("compiler")]
    for compiler in reversed(compilers):  # first: Pinocchio's parser reads in document order
        merged.insert(0, compiler)
    given = {k: str(c.get(k)) for c in compilers for k in ASSET_FOLDERS if c.get(k) is not None}
    base = given.get("assetdir", "")  # meshdir and texturedir, where given, override it
    for compiler in compilers:
        for attr in ASSET_FOLDERS:
            folder = base if attr == "assetdir" else given.get(attr, base)
            compiler.set(attr, str((path.parent / folder).resolve()))
    with tempfile.TemporaryDirectory(prefix="robodyn-mjcf-") as folder:
        target = Path(folder) / path.name
        target.write_bytes(etree.tostring(merged))
        yield target
