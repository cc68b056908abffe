"""The Slotine-Li reference regressor Y(q, qd, qd_r, qdd_r) (arm.reference_regressor).

The oracle for C(q, qd) qd_r is the Christoffel form built from finite differences of M(q)
alone, C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i: independent of Pinocchio's
Coriolis terms and of the polarization the library uses.
"""

from __future__ import annotations

import numpy as np
import pytest

import robodyn as rd

ARMS = ["elbow", "polar", "cylindrical", "ur5", "panda"]


def _arm(name: str) -> rd.Manipulator:
    if name == "elbow":
        return rd.arms.elbow(damping=[0.2, 0.1], friction=[0.3, 0.05])
    return rd.load(name)


def _state(arm: rd.Manipulator, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    q, qd, qd_r, qdd_r = (rng.uniform(-1, 1, arm.n) for _ in range(4))
    for j in arm.radius_joints:  # radii stay > 0
        i = arm.joint_names.index(j)
        q[i] = 0.3 + abs(q[i])
    return q, qd, qd_r, qdd_r


def _christoffel(arm: rd.Manipulator, q: np.ndarray, qd: np.ndarray, h: float = 1e-5) -> np.ndarray:
    n = arm.n
    dM = np.array([(arm.M(q + h * e) - arm.M(q - h * e)) / (2 * h) for e in np.eye(n)])  # dM[i]
    return 0.5 * (
        np.einsum("ikj,i->kj", dM, qd)
        + np.einsum("jki,i->kj", dM, qd)
        - np.einsum("kij,i->kj", dM, qd)
    )


@pytest.mark.parametrize("name", ARMS)
def test_y_phi_is_m_qdd_r_plus_christoffel_c_qd_r_plus_g_plus_f(name: str) -> None:
    arm = _arm(name)
    for seed in range(3):
        q, qd, qd_r, qdd_r = _state(arm, seed)
        Y = arm.reference_regressor(q, qd, qd_r, qdd_r)
        assert Y.shape == (arm.n, len(arm.parameters()))
        C = _christoffel(arm, q, qd)
        expected = arm.M(q) @ qdd_r + C @ qd_r + arm.G(q) + arm.F(qd)
        np.testing.assert_allclose(
            Y @ arm.parameters(), expected, atol=1e-6 * (1 + np.abs(expected).max())
        )
        np.testing.assert_allclose(C @ qd_r, arm.C(q, qd) @ qd_r, atol=1e-6)


@pytest.mark.parametrize("name", ARMS)
def test_y_is_the_regressor_when_the_reference_velocity_is_the_velocity(name: str) -> None:
    arm = _arm(name)
    q, qd, _, qdd_r = _state(arm, 7)
    np.testing.assert_allclose(
        arm.reference_regressor(q, qd, qd, qdd_r), arm.regressor(q, qd, qdd_r), atol=1e-12
    )


def test_y_is_linear_in_the_reference_and_the_friction_stays_at_qd() -> None:
    arm = _arm("elbow")
    q, qd, a, b = _state(arm, 3)
    Y = arm.reference_regressor
    # affine in (qd_r, qdd_r): Y(a + b) - Y(0) = (Y(a) - Y(0)) + (Y(b) - Y(0))
    zero = np.zeros(2)
    lhs = Y(q, qd, a + b, zero) - Y(q, qd, zero, zero)
    rhs = Y(q, qd, a, zero) + Y(q, qd, b, zero) - 2 * Y(q, qd, zero, zero)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    phi = arm.parameters()
    np.testing.assert_allclose(Y(q, qd, zero, zero) @ phi, arm.G(q) + arm.F(qd), atol=1e-12)


def test_a_plant_counts_its_reflected_inertia_and_damping() -> None:
    arm = rd.load("elbow")
    motor = rd.actuators.DCMotor(Km=0.5, Kb=0.5, R=1.0, Jm=1e-3, Bm=1e-3, gear=10.0)
    plant = rd.actuated(arm.with_payload(1.0), [motor, motor])
    q, qd, qd_r, qdd_r = _state(plant.mechanics, 4)
    Y = plant.reference_regressor(q, qd, qd_r, qdd_r)
    expected = plant.M(q) @ qdd_r + plant.C(q, qd) @ qd_r + plant.G(q) + plant.F(qd)
    np.testing.assert_allclose(Y @ plant.parameters(), expected, atol=1e-10)


def test_stacked_rows_give_one_y_per_row() -> None:
    arm = _arm("ur5")
    rng = np.random.default_rng(5)
    Q, QD, A, B = (rng.uniform(-1, 1, (4, 6)) for _ in range(4))
    Y = arm.reference_regressor(Q, QD, A, B)
    assert Y.shape == (4, 6, len(arm.parameters()))
    for k in range(4):
        np.testing.assert_array_equal(Y[k], arm.reference_regressor(Q[k], QD[k], A[k], B[k]))


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([0, 0], [0, 0], [0, 0, 0], [0, 0]), r"qd_r has shape \(3,\)"),
        (([0, 0], [0, 0], [0, 0], [np.nan, 0]), "qdd_r"),
        (([0, 0], [0, 0], "fast", [0, 0]), "qd_r"),
        ((np.zeros((2, 2)), np.zeros((3, 2)), np.zeros((2, 2)), np.zeros((2, 2))), "QD|qd"),
    ],
)
def test_bad_arguments_are_input_errors(args: tuple, match: str) -> None:
    with pytest.raises(rd.InputError, match=match):
        rd.load("elbow").reference_regressor(*args)
