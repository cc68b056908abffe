"""Locked joints (arm.locked, rd.load(..., locked=)): the locked arm's M, G, V and inverse
dynamics are the full arm's rows and columns of the joints left, with the locked joints at
their values, zero velocity and zero acceleration (the full arm as the oracle)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import robodyn as rd
from robodyn.actuators.plant import Plant
from robodyn.description import ArmDescription
from robodyn.errors import InputError

FINGERS = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}


def _panda() -> rd.Manipulator:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)  # panda's <mimic> fingers
        return rd.load("panda")


def _cases() -> list[tuple[rd.Manipulator, dict[str, float]]]:
    return [(_panda(), FINGERS), (rd.load("ur5"), {"elbow_joint": 0.7})]


def _full_state(
    full: rd.Manipulator, locked: dict[str, float], rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """A random in-limits full q with the locked joints at their values and qd, qdd zero
    there; the indices of the joints left."""
    low, high = full.position_limits
    q = rng.uniform(np.maximum(low, -3.0), np.minimum(high, 3.0))
    qd, qdd = rng.normal(size=full.n), rng.normal(size=full.n)
    keep = [i for i, name in enumerate(full.joint_names) if name not in locked]
    for name, value in locked.items():
        i = full.joint_names.index(name)
        q[i], qd[i], qdd[i] = value, 0.0, 0.0
    return q, qd, qdd, keep


@pytest.mark.parametrize("case", [0, 1], ids=["panda-fingers", "ur5-elbow"])
def test_locked_dynamics_are_the_full_arms_rows_and_columns(case: int) -> None:
    full, lock = _cases()[case]
    arm = full.locked(lock)
    assert arm.n == full.n - len(lock)
    rng = np.random.default_rng(case)
    for _ in range(5):
        q, qd, qdd, keep = _full_state(full, lock, rng)
        k = np.ix_(keep, keep)
        np.testing.assert_allclose(arm.M(q[keep]), full.M(q)[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(arm.G(q[keep]), full.G(q)[keep], rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            arm.V(q[keep], qd[keep]), full.V(q, qd)[keep], rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            arm.inverse_dynamics(q[keep], qd[keep], qdd[keep]),
            full.inverse_dynamics(q, qd, qdd)[keep],
            rtol=0,
            atol=1e-12,
        )


def test_frames_and_jacobians_are_the_full_arms_with_the_locked_joints_there() -> None:
    full = _panda()
    arm = full.locked(FINGERS)
    q = np.linspace(-0.6, 0.6, 7)
    q_full = np.concatenate([q, [0.02, 0.02]])
    for frame in (None, "panda_hand_tcp", "panda_leftfinger", "panda_link4"):
        np.testing.assert_allclose(
            arm.frame_pose(q, frame), full.frame_pose(q_full, frame), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(
            arm.jacobian(q, frame), full.jacobian(q_full, frame)[:, :7], rtol=0, atol=1e-12
        )


def test_the_joints_left_keep_their_names_limits_and_dynamics() -> None:
    full = rd.load("ur5").with_joint_dynamics(
        armature=np.arange(6) * 0.1, damping=np.arange(6) + 1.0, friction=np.arange(6) * 0.5
    )
    arm = full.locked({"elbow_joint": 0.7})
    keep = [0, 1, 3, 4, 5]
    assert arm.joint_names == [full.joint_names[i] for i in keep]
    assert arm.joint_types == [full.joint_types[i] for i in keep]
    assert arm.body_names == [full.body_names[i] for i in keep]
    for mine, theirs in zip(arm.position_limits, full.position_limits, strict=True):
        np.testing.assert_array_equal(mine, theirs[keep])
    np.testing.assert_array_equal(arm.model.effortLimit, full.model.effortLimit[keep])
    for key in ("armature", "damping", "friction"):
        np.testing.assert_array_equal(getattr(arm, key), getattr(full, key)[keep])
    assert arm.locked_joints == {"elbow_joint": 0.7}
    assert arm.model.existFrame("tool0")
    # rebuilt from its description, and the same through rd.load
    again = rd.Manipulator.from_description(arm.description)
    q = np.linspace(-0.5, 0.5, 5)
    np.testing.assert_array_equal(again.M(q), arm.M(q))
    loaded = rd.load("ur5", locked={"elbow_joint": 0.7})
    np.testing.assert_allclose(loaded.G(q), full.G(np.insert(q, 2, 0.7))[keep], atol=1e-12)


def test_locking_composes_with_payloads_and_joint_dynamics() -> None:
    full = _panda()
    arm = full.locked(FINGERS)
    q = np.linspace(-0.6, 0.6, 7)
    q_full = np.concatenate([q, [0.02, 0.02]])
    # on the tool, and on a body whose parent joint got locked
    for frame in (None, "panda_leftfinger"):
        heavy = arm.with_payload(2.0, (0.01, 0.02, 0.03), frame)
        assert heavy.locked_joints == FINGERS  # still locked
        reference = full.with_payload(2.0, (0.01, 0.02, 0.03), frame)
        np.testing.assert_allclose(heavy.M(q), reference.M(q_full)[:7, :7], atol=1e-12)
        np.testing.assert_allclose(heavy.G(q), reference.G(q_full)[:7], atol=1e-12)
        np.testing.assert_allclose(heavy.M(q), reference.locked(FINGERS).M(q), rtol=0, atol=1e-14)
    damped = arm.with_joint_dynamics(damping=np.ones(7))
    assert damped.n == 7 and damped.locked_joints == FINGERS
    # locking again adds to the joints held
    fewer = arm.locked({"panda_joint7": 0.3})
    assert fewer.locked_joints == {**FINGERS, "panda_joint7": 0.3}
    np.testing.assert_allclose(
        fewer.M(q[:6]), full.M(np.concatenate([q[:6], [0.3, 0.02, 0.02]]))[:6, :6], atol=1e-12
    )


def test_a_locked_arm_simulates_and_drives_a_plant() -> None:
    arm = _panda().locked(FINGERS)
    traj = rd.simulate(arm, np.zeros(7), np.zeros(7), 0.05, dt=1e-3)
    assert np.isfinite(traj.q).all() and traj.q.shape[1] == 7
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, Jm=1e-4, gear=50)
    plant = rd.actuated(arm, [motor] * 7)
    out = rd.simulate(plant, np.zeros(7), np.zeros(7), 0.02, dt=1e-3)
    assert np.isfinite(out.q).all()
    # a plant locked: the same actuators on the joints left, its arm locked
    full_plant = rd.actuated(_panda(), [motor] * 7 + [None, None])
    locked_plant = full_plant.locked(FINGERS)
    assert isinstance(locked_plant, Plant) and locked_plant.n == 7
    assert locked_plant.actuators == plant.actuators
    q = np.linspace(-0.5, 0.5, 7)
    np.testing.assert_allclose(locked_plant.M(q), plant.M(q), rtol=0, atol=1e-14)


def test_a_locked_continuous_joint_takes_an_angle() -> None:
    full = rd.load("ur5")
    text = full.urdf.replace(
        'name="wrist_3_joint" type="revolute"', 'name="wrist_3_joint" type="continuous"'
    )
    assert text != full.urdf
    cont = rd.from_urdf_string(text)
    assert cont.joint_types[-1] == "continuous"
    arm = cont.locked({"wrist_3_joint": 10.0})  # any angle: no limits
    q = np.linspace(-0.5, 0.5, 5)
    np.testing.assert_allclose(arm.M(q), cont.M(np.append(q, 10.0))[:5, :5], rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("lock", "match"),
    [
        ({"no_such_joint": 0.0}, "has no joint 'no_such_joint'; valid: shoulder_pan_joint"),
        ({"elbow_joint": 100.0}, r"elbow_joint = 100 is outside its limits \[-3.14159, 3.14159\]"),
        ({"elbow_joint": float("nan")}, "locked value of 'elbow_joint' must be"),
        ({"elbow_joint": "0.1"}, "locked value of 'elbow_joint' must be"),
        ([("elbow_joint", 0.1)], "joints has list, expected a dict"),
    ],
)
def test_bad_locks_are_refused(lock: object, match: str) -> None:
    with pytest.raises(InputError, match=match):
        rd.load("ur5").locked(lock)  # type: ignore[arg-type]


def test_locking_every_joint_is_refused() -> None:
    arm = rd.load("ur5")
    with pytest.raises(InputError, match="leaves no arm; expected at least one joint left free"):
        arm.locked(dict.fromkeys(arm.joint_names, 0.0))
    with pytest.raises(InputError, match="has no joint 'elbow_joint'"):
        arm.locked({"elbow_joint": 0.1}).locked({"elbow_joint": 0.2})  # already locked
    with pytest.raises(InputError, match="has no moving joint 'nope'"):
        ArmDescription(
            urdf=arm.parsed_urdf,
            name="ur5",
            gravity=9.81,
            armature=(0.0,) * 5,
            damping=(0.0,) * 5,
            friction=(0.0,) * 5,
            locked=(("nope", 0.0),),
        )


def test_the_mimic_warning_names_the_users_line_and_the_way_to_fix_it() -> None:
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rd.load("panda")
    mimic = [w for w in caught if "<mimic>" in str(w.message)]
    assert mimic and all(w.filename == __file__ for w in mimic)
    assert "arm.locked" in str(mimic[0].message)


def test_the_sweeps_point_function_imports_from_its_module() -> None:
    from robodyn.sweep import robustness

    assert callable(robustness) and callable(rd.sweep)


def test_locking_the_mimic_joints_at_load_says_nothing_of_mimic():
    """rd.load(..., locked=) of panda's fingers: the <mimic> warning told to do just that, so
    it is not given; locking one other joint leaves it."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.MimicWarning)
        hand = rd.load("panda", locked={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02})
    assert hand.n == 7
    with pytest.warns(rd.MimicWarning, match="panda_finger_joint2") as record:
        rd.load("panda", locked={"panda_joint1": 0.0})
    assert record[0].message.joints == ("panda_finger_joint2",)
    assert record[0].filename == __file__
