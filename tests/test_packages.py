"""package:// URIs: a user's copy of panda in their own package folder, found through
package_dirs, ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and the URDF's own ancestors; found nowhere,
a clear error before anything runs."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import robodyn as rd
from robodyn.cli import main
from robodyn.errors import PackageNotFoundError
from robodyn.example_robots import example_robot_path
from robodyn.packages import MAX_ANCESTORS, example_robot_data_folder, search_folders
from robodyn.viz.browser import find_chromium, screenshot
from robodyn.viz.viewer import Viewer, visual_urdf

pytestmark = pytest.mark.filterwarnings("ignore:.*<mimic>")

PANDA = example_robot_path("panda")  # .../panda_description/urdf/panda.urdf
ERD_PREFIX = "package://example-robot-data/robots/panda_description/"
PACKAGE = "my_panda"
CHROMIUM = find_chromium()
needs_browser = pytest.mark.skipif(
    CHROMIUM is None and not os.environ.get("CI"), reason="Chromium is not installed"
)


@pytest.fixture(autouse=True)
def no_ros_environment(monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


def packaged(folder: Path, manifest: bool = True) -> Path:
    """panda copied into the package folder ``folder`` as package my_panda (its URIs
    package://my_panda/meshes/...; a package.xml naming it when ``manifest``); its URDF."""
    shutil.copytree(PANDA.parent.parent / "meshes", folder / "meshes")
    if manifest:
        (folder / "package.xml").write_text(
            f'<?xml version="1.0"?>\n<package format="3"><name>{PACKAGE}</name>'
            "<version>0.1.0</version></package>\n"
        )
    return copied_urdf(folder / "urdf" / "panda.urdf")


def copied_urdf(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(PANDA.read_text().replace(ERD_PREFIX, f"package://{PACKAGE}/"))
    return path


def mesh_paths(arm: rd.Manipulator) -> list[Path]:
    """The files of arm's visual meshes, as the viewer reads them."""
    return [Path(p) for p in re.findall(r'<mesh filename="([^"]+)"', visual_urdf(arm))]


def assert_meshes_in(arm: rd.Manipulator, folder: Path) -> None:
    meshes = [m for m in mesh_paths(arm) if "visual" in m.parts]
    assert len(meshes) >= 10
    assert all(m.is_file() and m.is_relative_to(folder.resolve()) for m in meshes), meshes


@pytest.mark.parametrize("folder_name", ["panda_pkg", PACKAGE])
def test_package_dirs_holding_the_package(tmp_path, folder_name):
    """A folder named after the package, or any folder whose package.xml names it."""
    package = tmp_path / "ws" / "src" / folder_name
    urdf = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    packaged(package, manifest=folder_name != PACKAGE)
    arm = rd.load(urdf, package_dirs=[tmp_path / "ws" / "src"])
    assert arm.package_dirs == [tmp_path / "ws" / "src"]
    assert_meshes_in(arm, package)


def test_package_dirs_naming_the_package_itself(tmp_path):
    package = tmp_path / "panda_pkg"
    packaged(package)
    urdf = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    assert_meshes_in(rd.load(str(urdf), package_dirs=[str(package)]), package)


def test_ros_package_path(tmp_path, monkeypatch):
    package = tmp_path / "ws" / "src" / "panda_pkg"
    packaged(package)
    urdf = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    ros_path = os.pathsep.join([str(tmp_path / "missing"), str(tmp_path / "ws" / "src")])
    monkeypatch.setenv("ROS_PACKAGE_PATH", ros_path)
    assert_meshes_in(rd.load(urdf), package)


def test_ament_prefix_path_share_folders(tmp_path, monkeypatch):
    package = tmp_path / "install" / PACKAGE / "share" / PACKAGE
    packaged(package)
    urdf = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "install" / PACKAGE))
    assert_meshes_in(rd.load(urdf), package)


@pytest.mark.parametrize("folder_name", ["panda_pkg", PACKAGE])
def test_the_urdfs_own_package(tmp_path, folder_name):
    """No folders given: the URDF inside its package (named after it, or its package.xml)."""
    package = tmp_path / "robots" / folder_name
    urdf = packaged(package, manifest=folder_name != PACKAGE)
    assert_meshes_in(rd.load(urdf), package)


def test_given_folders_come_before_ros_package_path(tmp_path, monkeypatch):
    first, second = tmp_path / "a" / PACKAGE, tmp_path / "b" / PACKAGE
    packaged(first, manifest=False)
    packaged(second, manifest=False)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "b"))
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "prefix"))
    urdf = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    assert_meshes_in(rd.load(urdf, package_dirs=[tmp_path / "a"]), first)
    folders = search_folders([tmp_path / "a"], urdf)
    expected = [tmp_path / "a", tmp_path / "b", tmp_path / "prefix" / "share"]
    assert folders[:3] == expected
    nearest = [p for p in urdf.resolve().parents if p != Path(p.anchor)][:MAX_ANCESTORS]
    assert folders[3:-1] == nearest and Path("/") not in folders  # never the whole disk
    assert folders[-1] == example_robot_data_folder()


def test_a_urdf_outside_any_package_is_a_clear_error(tmp_path):
    urdf = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    (tmp_path / "ws").mkdir()  # a folder given must exist; the package is nowhere
    arm = rd.load(urdf, package_dirs=[tmp_path / "ws"])  # loading needs no meshes
    with pytest.raises(PackageNotFoundError) as info:
        Viewer(arm, live=False)
    error = info.value
    assert isinstance(error, rd.RobodynError)
    assert error.package == PACKAGE
    assert error.folders[0] == tmp_path / "ws"
    assert urdf.parent in error.folders and example_robot_data_folder() in error.folders
    message = str(error)
    assert f"package://{PACKAGE}/meshes/" in message and f"no package {PACKAGE!r}" in message
    assert str(tmp_path / "ws") in message and "package_dirs" in message
    assert "ROS_PACKAGE_PATH" in message


def test_a_package_without_the_mesh_names_the_file(tmp_path):
    package = tmp_path / "src" / PACKAGE
    urdf = packaged(package)
    (package / "meshes" / "visual" / "link3.dae").unlink()
    with pytest.raises(PackageNotFoundError, match=r"has no file 'meshes/visual/link3\.dae'"):
        visual_urdf(rd.load(urdf))


def test_one_folder_given_alone_is_a_list_of_one(tmp_path):
    package = tmp_path / "ws" / "src" / PACKAGE
    packaged(package)
    outside = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    for given in (str(package.parent), package.parent):
        arm = rd.load(outside, package_dirs=given)  # type: ignore[arg-type]
        assert arm.package_dirs == [package.parent]
        assert_meshes_in(arm, package)
    with pytest.raises(rd.InputError, match="package_dirs"):
        rd.load("elbow", package_dirs=5)  # type: ignore[arg-type]


def test_the_viewer_reads_a_mesh_from_a_users_package(tmp_path):
    """A small case of the same: one of panda's meshes on the elbow arm."""
    package = tmp_path / "src" / PACKAGE
    packaged(package)
    text = rd.arms.elbow_urdf().replace(
        '<sphere radius="0.08"/>', f'<mesh filename="package://{PACKAGE}/meshes/visual/hand.dae"/>'
    )
    arm = rd.Manipulator(text, package_dirs=[tmp_path / "src"])
    meshes = [g.meshPath for g in Viewer(arm, live=False).visual_model.geometryObjects]
    assert str(package.resolve() / "meshes" / "visual" / "hand.dae") in meshes


def test_the_cli_checks_the_meshes_before_the_run(capsys, tmp_path):
    urdf = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    plot, page = tmp_path / "run.png", tmp_path / "run.html"
    argv = ["simulate", str(urdf), "--duration", "1", "--plot", str(plot), "--html", str(page)]
    code = main([*argv, "--no-progress"])
    err = capsys.readouterr().err
    assert code != 0 and f"no package {PACKAGE!r}" in err, err
    assert not plot.exists() and not page.exists()


def test_loading_does_not_import_yourdfpy(tmp_path):
    urdf = packaged(tmp_path / "robots" / PACKAGE)
    code = (
        "import sys, robodyn as rd\n"
        f"rd.load({str(urdf)!r})\n"
        "assert 'yourdfpy' not in sys.modules, 'yourdfpy imported'\n"
    )
    done = subprocess.run([sys.executable, "-W", "ignore", "-c", code], capture_output=True)
    assert done.returncode == 0, done.stderr.decode()


@pytest.mark.slow
def test_save_html_of_the_packaged_copy(tmp_path):
    urdf = packaged(tmp_path / "src" / "panda_pkg")
    page = Viewer(rd.load(urdf), live=False).save_html(tmp_path / "panda.html")
    assert page.stat().st_size > 1_000_000  # the meshes are in the page


@needs_browser
@pytest.mark.slow
def test_browser_shows_the_packaged_meshes(tmp_path):
    """Panda's light collision STLs as its visuals (its 11 MB of visual DAEs take Chromium's
    software WebGL minutes)."""
    packaged(tmp_path / "src" / "panda_pkg")
    urdf = copied_urdf(tmp_path / "elsewhere" / "panda.urdf")
    text = urdf.read_text().replace("meshes/visual/", "meshes/collision/")
    urdf.write_text(text.replace(".dae", ".stl"))
    arm = rd.load(urdf, package_dirs=[tmp_path / "src"])
    page = Viewer(arm, live=False).save_html(tmp_path / "panda.html")
    empty = Viewer(arm, live=False)
    empty.meshcat[arm.name].delete()
    empty_page = empty.save_html(tmp_path / "empty.html")
    shown = screenshot(page, tmp_path / "panda.png", virtual_time_ms=500)
    nothing = screenshot(empty_page, tmp_path / "empty.png", virtual_time_ms=500)
    from PIL import Image

    a, b = (np.asarray(Image.open(p).convert("RGB"), dtype=int) for p in (shown, nothing))
    assert int((np.abs(a - b).max(axis=2) > 40).sum()) > 400, "panda's meshes are not drawn"


def test_a_relative_path_inside_its_package(tmp_path, monkeypatch):
    package = tmp_path / "robots" / "panda_pkg"
    packaged(package)
    monkeypatch.chdir(package)
    assert_meshes_in(rd.load("urdf/panda.urdf"), package)


@pytest.mark.parametrize("given", ["missing", ["missing"], ["ws", "missing"], ["ws", "file"]])
def test_package_dirs_that_are_no_folder_are_refused(tmp_path, monkeypatch, given):
    """As the CLI's --package-dir: a typo says so at load, not when the viewer needs a mesh."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ws").mkdir()
    (tmp_path / "file").write_text("")
    bad = given if isinstance(given, str) else given[-1]
    there = "a file" if bad == "file" else "nothing"
    message = rf"package_dirs: '{bad}' is no folder \({there} there, resolved: {tmp_path / bad}\)"
    with pytest.raises(rd.InputError, match=message):
        rd.load("elbow", package_dirs=given)  # type: ignore[arg-type]
    with pytest.raises(rd.InputError, match=message):
        rd.Manipulator(rd.arms.elbow_urdf(), package_dirs=given)  # type: ignore[arg-type]


def test_package_dirs_expand_the_home_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    (tmp_path / "ws").mkdir()
    assert rd.load("elbow", package_dirs=["~/ws"]).package_dirs == [Path("~/ws")]
    with pytest.raises(rd.InputError, match=rf"'~/nope' is no folder .*{tmp_path / 'nope'}"):
        rd.load("elbow", package_dirs=["~/nope"])
