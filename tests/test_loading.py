"""rd.load, rd.from_urdf_string and rd.available."""

from __future__ import annotations

import os
import threading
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


def test_unknown_robot_name_gives_the_count_and_where_to_list_them_not_every_name():
    count = len(rd.available())
    with pytest.raises(rd.UnknownRobotError, match=f"one of the {count} robots") as e:
        rd.load("qqqqqqqq")
    message = str(e.value)
    assert "rd.available()" in message and "robodyn list" in message
    assert "talos" not in message and len(message) < 400
    assert e.value.close_matches == [] and len(e.value.known) == count


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    outcome: list[BaseException] = []
    worker = threading.Thread(target=lambda: _capture(outcome, lambda: rd.load(fifo)), daemon=True)
    worker.start()
    worker.join(10)
    assert not worker.is_alive(), "rd.load blocked on a FIFO"
    assert isinstance(outcome[0], rd.URDFError) and "not a regular file" in str(outcome[0])


def _capture(outcome: list[BaseException], call) -> None:
    try:
        call()
    except BaseException as err:  # noqa: BLE001 - the test inspects it
        outcome.append(err)


@pytest.mark.parametrize("robot", ["ur5\x00", "models/\x00elbow.urdf", Path("a\x00b.urdf")])
def test_a_name_or_path_with_a_nul_byte_is_a_urdf_error(robot):
    with pytest.raises(rd.URDFError, match="NUL byte"):
        rd.load(robot)


@pytest.mark.parametrize("name", [5, b"arm", ["x"]])
def test_from_urdf_string_refuses_a_name_that_is_not_a_str(name):
    with pytest.raises(rd.URDFError, match="name must be a str"):
        rd.from_urdf_string(rd.arms.elbow_urdf(), name=name)


def test_loading_from_eight_threads_at_once_leaves_stderr_in_place():
    """The URDF parser's stderr capture swaps file descriptor 2; threads take turns."""
    before = os.fstat(2)
    errors: list[BaseException] = []

    def work() -> None:
        try:
            for _ in range(5):
                rd.load("elbow")
                rd.load("ur5")
        except BaseException as err:  # noqa: BLE001
            errors.append(err)

    _in_threads(work, 8)
    after = os.fstat(2)
    assert not errors
    assert (after.st_dev, after.st_ino) == (before.st_dev, before.st_ino)


def test_one_arm_per_thread_computes_the_same_as_one_thread():
    q = np.array([0.3, -0.4, 0.5, 0.1, -0.2, 0.6])
    expected = rd.load("ur5").M(q)
    results: list[np.ndarray] = []

    def work() -> None:
        arm = rd.load("ur5")
        for _ in range(200):
            M = arm.M(q)
        results.append(M)

    _in_threads(work, 4)
    assert len(results) == 4
    for M in results:
        np.testing.assert_array_equal(M, expected)


def test_missing_file_raises_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="no URDF or MJCF file at"):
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


def _in_threads(work, count: int) -> None:
    threads = [threading.Thread(target=work) for _ in range(count)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)


NO_MOVING_JOINT = {
    "urdf": (
        '<robot name="statue"><link name="base"/><link name="head"/><joint name="neck" '
        'type="fixed"><parent link="base"/><child link="head"/></joint></robot>'
    ),
    "xml": (
        '<mujoco model="statue"><worldbody><body name="head" pos="0 0 0.5">'
        '<geom type="sphere" size="0.05"/></body></worldbody></mujoco>'
    ),
}


@pytest.mark.parametrize("suffix", sorted(NO_MOVING_JOINT))
def test_load_refuses_a_model_without_a_moving_joint(tmp_path, suffix):
    """A URDF whose joints are all fixed, or an MJCF without joints: n = 0 is no manipulator
    (simulate, Limits and the rest would fail on it later, unclearly)."""
    path = tmp_path / f"statue.{suffix}"
    path.write_text(NO_MOVING_JOINT[suffix])
    expected = (
        r"statue has no moving joint: robodyn models manipulators; expected at least one "
        r"revolute, continuous or prismatic joint"
    )
    with pytest.raises(rd.URDFError, match=expected) as caught:
        rd.load(path)
    assert str(path) in str(caught.value)
    with pytest.raises(rd.URDFError, match=expected):
        rd.load(path, locked={})


def test_load_takes_a_model_with_one_moving_joint_among_fixed_ones(tmp_path):
    """The refusal counts moving joints, not joints: one revolute among fixed ones loads."""
    path = tmp_path / "one.xml"
    path.write_text(
        '<mujoco><worldbody><body name="base"><geom type="sphere" size="0.05"/><body '
        'name="link" pos="0 0 0.5"><joint name="hinge" axis="0 1 0"/><geom type="sphere" '
        'size="0.05"/></body></body></worldbody></mujoco>'
    )
    assert rd.load(path).joint_names == ["hinge"]
