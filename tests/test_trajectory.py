"""References (robodyn.trajectory): what they refuse, and that they never return inf or NaN."""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd
from robodyn import trajectory


def _pose(x: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3] = x
    return T


@pytest.mark.parametrize(
    "T0, T1, message",
    [
        (_pose(-1e300), _pose(1e300), "T0's position .* beyond 1e\\+50"),
        (_pose(0.0), _pose(np.inf), "T1 holds NaN or infinity"),
        (np.diag([-1.0, 1.0, 1.0, 1.0]), _pose(0.0), "T0's rotation .* det -1: a reflection"),
        (_pose(0.0), np.zeros((4, 4)), "T1's bottom row"),
        (np.eye(3), _pose(0.0), "T0 has shape \\(3, 3\\), expected \\(4, 4\\)"),
    ],
)
def test_pose_quintic_refuses_what_is_no_rigid_transform_of_bounded_position(T0, T1, message):
    with pytest.raises(rd.InputError, match=message):
        trajectory.pose_quintic(T0, T1, 1.0)


def test_pose_quintic_stays_finite_at_the_largest_positions_and_shortest_duration():
    reference = trajectory.pose_quintic(_pose(-1e50), _pose(1e50), 1e-9)
    for t in np.linspace(0.0, 1e-9, 7):
        T, twist, acceleration = reference(t)
        assert np.isfinite(T).all() and np.isfinite(twist).all() and np.isfinite(acceleration).all()


def test_quintic_stays_finite_at_the_largest_points_and_refuses_larger_ones():
    reference = trajectory.quintic([-1e50], [1e50], 1e-9)
    assert all(np.isfinite(np.concatenate(reference(t))).all() for t in (1e-10, 5e-10))
    with pytest.raises(rd.InputError, match="q1 holds NaN, infinity or values beyond 1e\\+50"):
        trajectory.quintic([0.0], [1e308], 1.0)


@pytest.mark.parametrize(
    "reference",
    [
        trajectory.quintic([0.0], [1.0], 1.0),
        trajectory.pose_quintic(_pose(0.0), _pose(1.0), 1.0),
        trajectory.sinusoid([0.0], [1.0], [2.0]),
        trajectory.via_points([0.0, 1.0], [[0.0], [1.0]]),
    ],
    ids=["quintic", "pose_quintic", "sinusoid", "via_points"],
)
@pytest.mark.parametrize("t", [np.nan, "soon", None, 1e300])
def test_a_reference_refuses_a_time_that_is_no_finite_number(reference, t):
    with pytest.raises(rd.InputError, match="t must be a finite time"):
        reference(t)


def test_sinusoid_refuses_amplitudes_and_frequencies_beyond_the_bound():
    with pytest.raises(rd.InputError, match="amplitude holds NaN, infinity or values beyond"):
        trajectory.sinusoid([0.0], [1e308], [1.0])
    with pytest.raises(rd.InputError, match="frequency holds NaN, infinity or values beyond"):
        trajectory.sinusoid([0.0], [1.0], [1e308])


def test_via_points_refuse_huge_points_and_times_too_close():
    with pytest.raises(rd.InputError, match="points hold NaN, infinity or values beyond"):
        trajectory.via_points([0.0, 1.0], [[-1e308], [1e308]])
    with pytest.raises(rd.InputError, match="times must be at least 1e-09 s apart"):
        trajectory.via_points([0.0, 1e-300], [[0.0], [1.0]])
    with pytest.raises(rd.InputError, match="times must be finite times within"):
        trajectory.via_points([0.0, np.nan], [[0.0], [1.0]])


@pytest.mark.parametrize("arm", ["elbow", None, 3.0])
def test_default_goal_refuses_what_is_no_arm(arm):
    with pytest.raises(rd.InputError, match="default_goal needs an arm .* or a plant"):
        rd.trajectory.default_goal(arm)


def test_default_goal_of_a_plant_is_its_arms():
    arm = rd.arms.elbow()
    plant = rd.actuated(arm, [rd.actuators.DCMotor(0.05, 0.05, 1.0, gear=50), None])
    for a, b in zip(rd.trajectory.default_goal(plant), rd.trajectory.default_goal(arm)):
        np.testing.assert_array_equal(a, b)
