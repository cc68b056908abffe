"""rd.load, rd.from_urdf_string and rd.available."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robodyn as rd
from robodyn.urdf import example_robot_names

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"


def test_available_is_sorted_and_holds_the_arms_and_example_robots():
    names = rd.available()
    assert names == sorted(names)
    assert {"polar", "elbow", "cylindrical", "ur5", "panda"} <= set(names)
    assert set(example_robot_names()) <= set(names)


def test_available_comes_from_the_installed_example_robot_data():
    from example_robot_data.robots_loader import ROBOTS

    urdf_robots = {k for k, v in ROBOTS.items() if v.urdf_filename and not v.sdf_filename}
    assert set(example_robot_names()) == urdf_robots


@pytest.mark.parametrize("path_type", [str, Path])
def test_load_takes_a_path_as_str_or_pathlib(path_type):
    arm = rd.load(path_type(MODELS_DIR / "polar.urdf"))
    assert arm.name == "polar" and arm.n == 2


def test_load_takes_a_relative_path(monkeypatch):
    monkeypatch.chdir(MODELS_DIR.parent)
    assert rd.load("models/elbow.urdf").joint_names == ["theta1", "theta2"]


def test_panda_has_nine_joints_with_its_fingers():
    arm = rd.load("panda")
    assert arm.n == 9 and arm.joint_names[-2:] == ["panda_finger_joint1", "panda_finger_joint2"]


def test_every_urdf_loads_as_a_fixed_base_arm():
    arm = rd.load("go2")  # a free-flyer in example-robot-data: here welded to the world
    assert arm.model.joints[1].shortname() != "JointModelFreeFlyer"
    assert arm.n == arm.model.nv == 12


def test_from_urdf_string_names_the_robot():
    text = (MODELS_DIR / "elbow.urdf").read_text()
    assert rd.from_urdf_string(text).name == "elbow"
    assert rd.from_urdf_string(text, name="my_arm").name == "my_arm"


def test_urdf_property_returns_the_text_it_was_built_from():
    text = (MODELS_DIR / "cylindrical.urdf").read_text()
    assert rd.from_urdf_string(text).urdf == text


def test_load_gravity_argument_sets_g():
    np.testing.assert_allclose(rd.load("elbow", gravity=1.62).gravity, [0, 0, -1.62])


def test_unknown_robot_name_lists_close_matches():
    with pytest.raises(rd.UnknownRobotError, match=r"unknown robot 'ur6': did you mean 'ur5'") as e:
        rd.load("ur6")
    assert "ur5" in e.value.close_matches and "elbow" in e.value.known


def test_unknown_robot_name_without_close_match_lists_the_known_names():
    with pytest.raises(rd.UnknownRobotError, match="known names: a1, .*elbow"):
        rd.load("qqqqqqqq")


def test_missing_file_raises_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="no URDF file at"):
        rd.load(tmp_path / "nope.urdf")


def test_folder_is_not_a_urdf(tmp_path):
    folder = tmp_path / "x.urdf"
    folder.mkdir()
    with pytest.raises(rd.URDFError, match="is a folder"):
        rd.load(folder)


def test_unreadable_file_raises_urdf_error(tmp_path, monkeypatch):
    path = tmp_path / "locked.urdf"
    path.write_text("<robot/>")

    def refuse(self):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", refuse)  # root may read any file, whatever its mode
    with pytest.raises(rd.URDFError, match="permission denied"):
        rd.load(path)


def test_load_rejects_a_non_path():
    with pytest.raises(rd.URDFError, match="expected a robot name or a path"):
        rd.load(3.5)


def test_malformed_file_names_its_path(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link")
    with pytest.raises(rd.URDFError, match=f"{path}.*not well-formed"):
        rd.load(path)
