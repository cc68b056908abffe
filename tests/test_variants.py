"""Arm variants (with_payload, with_joint_dynamics, rd.actuated) derive a new description and
compose in any order and any number of times; the oracle is the textbook elbow, whose tool
carries m2: a 1 kg payload there is rd.arms.elbow(m2=2)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import random_state

import robodyn as rd
from robodyn.description import Payload

SAMPLES = 10
DYNAMICS = {"armature": [0.3, 0.1], "damping": [0.5, 0.2], "friction": [0.4, 0.1]}


def _assert_same_dynamics(arm, other, rng, samples=SAMPLES):
    for _ in range(samples):
        q, qd, qdd = random_state(arm, rng)
        for name, a, b in (
            ("M", arm.M(q), other.M(q)),
            ("V", arm.V(q, qd), other.V(q, qd)),
            ("G", arm.G(q), other.G(q)),
            ("F", arm.F(qd), other.F(qd)),
            ("ID", arm.inverse_dynamics(q, qd, qdd), other.inverse_dynamics(q, qd, qdd)),
        ):
            np.testing.assert_allclose(a, b, atol=1e-10, rtol=1e-12, err_msg=name)


def test_a_payload_at_the_elbows_tool_is_the_elbow_with_a_heavier_m2(rng):
    heavy = rd.arms.elbow(m2=2.0)
    _assert_same_dynamics(rd.load("elbow").with_payload(1.0), heavy, rng)
    _assert_same_dynamics(rd.arms.elbow().with_payload(1), heavy, rng)


def test_payloads_add(rng):
    halves = rd.arms.elbow().with_payload(0.5).with_payload(0.5)
    _assert_same_dynamics(halves, rd.arms.elbow(m2=2.0), rng)
    assert len(halves.description.payloads) == 2


def test_a_payload_survives_new_joint_dynamics_and_the_order_does_not_matter(rng):
    first = rd.arms.elbow().with_payload(1.0).with_joint_dynamics(**DYNAMICS)
    second = rd.arms.elbow().with_joint_dynamics(**DYNAMICS).with_payload(1.0)
    oracle = rd.arms.elbow(m2=2.0).with_joint_dynamics(**DYNAMICS)
    _assert_same_dynamics(first, oracle, rng)
    _assert_same_dynamics(second, oracle, rng)
    np.testing.assert_array_equal(first.armature, DYNAMICS["armature"])
    np.testing.assert_array_equal(second.damping, DYNAMICS["damping"])


def test_joint_dynamics_keep_what_is_not_given():
    arm = rd.arms.elbow(damping=[0.5, 0.2], friction=[0.4, 0.1])
    variant = arm.with_joint_dynamics(armature=[0.3, 0.1]).with_joint_dynamics(damping=[1, 2])
    np.testing.assert_array_equal(variant.armature, [0.3, 0.1])
    np.testing.assert_array_equal(variant.damping, [1.0, 2.0])
    np.testing.assert_array_equal(variant.friction, [0.4, 0.1])


def test_a_plant_of_a_loaded_arm_carries_the_payload(rng):
    motor = rd.actuators.DCMotor(Km=0.05, Kb=0.05, R=1.0, Jm=2e-4, gear=50.0)
    plant = rd.actuated(rd.arms.elbow().with_payload(1.0), [motor, motor])
    heavy = rd.arms.elbow(m2=2.0)
    rotor = np.diag([motor.gear**2 * motor.Jm] * 2)
    for _ in range(SAMPLES):
        q, _, _ = random_state(heavy, rng)
        np.testing.assert_allclose(plant.M(q), heavy.M(q) + rotor, atol=1e-10)
        np.testing.assert_allclose(plant.G(q), heavy.G(q), atol=1e-10)


def test_a_payload_elsewhere_adds_its_point_mass_inertia(rng):
    """m at an offset c of link1's frame: M gains m Jc^T Jc, G gains Jc^T m g, with Jc the
    Jacobian of that point, from the bare arm's own frame Jacobian (v_c = v + w x R c)."""
    arm = rd.load("ur5")
    com = np.array([0.05, -0.02, 0.1])
    frame = arm.frames[-3]
    loaded = arm.with_payload(2.0, com=com, frame=frame)
    for _ in range(3):
        q, _, _ = random_state(arm, rng)
        J = arm.jacobian(q, frame)
        r = arm.frame_pose(q, frame)[:3, :3] @ com
        skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        Jc = J[:3] - skew @ J[3:]
        np.testing.assert_allclose(loaded.M(q) - arm.M(q), 2.0 * Jc.T @ Jc, atol=1e-9)
        np.testing.assert_allclose(loaded.G(q) - arm.G(q), Jc.T @ [0, 0, 2.0 * 9.81], atol=1e-9)


def test_every_property_survives_every_variant():
    for arm in (rd.load("polar"), rd.load("ur5"), rd.arms.cylindrical(g=3.0)):
        for variant in (
            arm.with_payload(1.0),
            arm.with_joint_dynamics(damping=np.ones(arm.n)),
            arm.with_payload(0.2).with_joint_dynamics(armature=np.ones(arm.n)).with_payload(1),
        ):
            assert variant.name == arm.name and variant.n == arm.n
            assert variant.package_dirs == arm.package_dirs
            assert variant.radius_joints == arm.radius_joints
            assert variant.joint_names == arm.joint_names
            assert variant.frames == arm.frames
            assert variant.urdf == arm.urdf
            np.testing.assert_array_equal(variant.gravity, arm.gravity)
            np.testing.assert_array_equal(variant.position_limits, arm.position_limits)
            assert variant.description.urdf is arm.description.urdf


def test_a_variant_leaves_its_source_arm_unchanged(rng):
    arm = rd.arms.elbow()
    q, qd, qdd = random_state(arm, rng)
    before = arm.inverse_dynamics(q, qd, qdd)
    arm.with_payload(3.0).with_joint_dynamics(**DYNAMICS)
    np.testing.assert_array_equal(arm.inverse_dynamics(q, qd, qdd), before)
    assert arm.description.payloads == ()


def test_the_description_is_immutable():
    arm = rd.arms.elbow()
    with pytest.raises(dataclasses.FrozenInstanceError):
        arm.description.gravity = 1.0  # type: ignore[misc]
    with pytest.raises(AttributeError):
        arm.description = arm.description  # type: ignore[misc]


def test_an_arm_rebuilt_from_its_description_is_the_same_arm(rng):
    arm = rd.arms.elbow().with_payload(0.7, com=(0.1, 0.0, 0.0)).with_joint_dynamics(**DYNAMICS)
    _assert_same_dynamics(rd.Manipulator.from_description(arm.description), arm, rng)


def test_the_regressor_identity_holds_on_variants_and_parameters_see_the_payload(rng):
    bare = rd.arms.elbow()
    for arm in (bare.with_payload(1.0), bare.with_payload(0.5).with_joint_dynamics(**DYNAMICS)):
        for _ in range(SAMPLES):
            q, qd, qdd = random_state(arm, rng)
            np.testing.assert_allclose(
                arm.regressor(q, qd, qdd) @ arm.parameters(),
                arm.inverse_dynamics(q, qd, qdd),
                atol=1e-9,
            )
    np.testing.assert_allclose(
        bare.with_payload(1.0).parameters()[:20], rd.arms.elbow(m2=2).parameters()[:20]
    )


def test_payloads_of_no_mass_change_nothing(rng):
    _assert_same_dynamics(rd.load("ur5").with_payload(0.0), rd.load("ur5"), rng, samples=3)


def test_a_payload_on_a_frame_welded_to_the_world_is_refused():
    arm = rd.arms.elbow()
    with pytest.raises(rd.InputError, match="frame has .*welded to the world"):
        arm.with_payload(1.0, frame=arm.frames[1])


def test_bad_joint_dynamics_are_refused():
    arm = rd.arms.elbow()
    with pytest.raises(rd.InputError, match="armature has .*expected values >= 0"):
        arm.with_joint_dynamics(armature=[-1.0, 0.0])
    with pytest.raises(rd.InputError, match="damping has shape \\(3,\\)"):
        arm.with_joint_dynamics(damping=[1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"gravity": float("nan")}, "gravity must be a finite number >= 0"),
        ({"gravity": -1.0}, "gravity must be a finite number >= 0"),
        ({"armature": (0.1, float("nan"))}, "armature must be 2 finite values >= 0"),
        ({"damping": (0.1,)}, "damping must be 2 finite values >= 0"),
        ({"friction": (-1.0, 0.0)}, "friction must be 2 finite values >= 0"),
        ({"friction": "ab"}, "friction must be 2 finite values >= 0"),
        ({"urdf": "<robot/>"}, "urdf must be a validated URDF"),
        ({"name": None}, "name must be a str"),
        ({"source": 3}, "source must be a str"),
        ({"payloads": (3.0,)}, r"payloads must be a tuple of description.Payload"),
        ({"package_dirs": "models"}, "package_dirs must be a tuple of folders"),
    ],
)
def test_a_description_with_bad_fields_is_refused(fields, match):
    with pytest.raises(rd.InputError, match=match):
        dataclasses.replace(rd.arms.elbow().description, **fields)


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"mass": float("nan")}, "mass must be a finite number >= 0"),
        ({"mass": -0.5}, "mass must be a finite number >= 0"),
        ({"com": (0.0, float("inf"), 0.0)}, r"com must be a finite position of shape \(3,\)"),
        ({"com": (0.0, 0.0)}, r"com must be a finite position of shape \(3,\)"),
        ({"frame": 3}, "frame must be a frame's name or None"),
    ],
)
def test_a_payload_with_bad_fields_is_refused(fields, match):
    with pytest.raises(rd.InputError, match=match):
        Payload(**{"mass": 1.0, **fields})


def test_description_fields_are_kept_as_tuples_of_floats():
    description = dataclasses.replace(rd.arms.elbow().description, armature=np.array([1, 2]))
    assert description.armature == (1.0, 2.0) and type(description.armature[0]) is float
    assert Payload(1, [0, 0, 1]).com == (0.0, 0.0, 1.0)


def test_from_description_refuses_what_is_no_description():
    with pytest.raises(rd.InputError, match="needs an ArmDescription .* got str"):
        rd.Manipulator.from_description("elbow")


@pytest.mark.parametrize(
    ("frame", "match"), [("nowhere", "has no frame 'nowhere'"), ("universe", "welded to the world")]
)
def test_from_description_refuses_a_payload_on_a_missing_or_fixed_frame(frame, match):
    arm = rd.arms.elbow()
    description = dataclasses.replace(arm.description, payloads=(Payload(1.0, frame=frame),))
    with pytest.raises(rd.InputError, match=match):
        rd.Manipulator.from_description(description)
