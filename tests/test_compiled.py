"""rd.compile (issue 25, first part): the arm's dynamics as CasADi functions against the arm's
own (Pinocchio) on the textbook arms and example-robot-data's fixed-base arms, with payloads,
locked joints and joint dynamics; stacked rows against single states; the linearization
against central differences of the forward dynamics and Pinocchio's ABA derivatives."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from example_arms import FIXED_BASE, load

import robodyn as rd

casadi = pytest.importorskip("casadi")
QUICK = ["elbow", "polar", "cylindrical", "ur5", "panda", "double_pendulum_continuous"]
REL = 1e-10


def states(arm: rd.Manipulator, seed: int, count: int = 10):
    """Seeded (q, qd, qdd, tau), q inside the limits (unlimited joints in [-pi, pi]; the
    radii of the polar and cylindrical arms kept > 0)."""
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    bounded = lower < upper
    lower = np.where(bounded & np.isfinite(lower), lower, -np.pi)
    upper = np.where(bounded & np.isfinite(upper), upper, np.pi)
    radii = [arm.joint_names.index(j) for j in arm.radius_joints]
    for _ in range(count):
        q = rng.uniform(lower, upper)
        q[radii] = rng.uniform(0.3, 1.0, len(radii))
        yield q, rng.normal(size=arm.n), rng.normal(size=arm.n), rng.normal(size=arm.n)


def close(got: np.ndarray, expected: np.ndarray, what: str) -> None:
    scale = max(1.0, float(np.abs(expected).max())) if expected.size else 1.0
    error = float(np.abs(got - expected).max()) if expected.size else 0.0
    assert error <= REL * scale, f"{what}: {error:.3g} (scale {scale:.3g})"


def agree(arm: rd.Manipulator, seed: int = 0, count: int = 10) -> None:
    fast = rd.compile(arm)
    for q, qd, qdd, tau in states(arm, seed, count):
        close(fast.M(q), arm.M(q), "M")
        close(fast.V(q, qd), arm.V(q, qd), "V")
        close(fast.G(q), arm.G(q), "G")
        close(fast.inverse_dynamics(q, qd, qdd), arm.inverse_dynamics(q, qd, qdd), "ID")
        try:
            expected = arm.forward_dynamics(q, qd, tau)
        except rd.SingularInertiaError:  # a joint that moves no mass (bravo7_gripper's)
            with pytest.raises(rd.SingularInertiaError):
                fast.forward_dynamics(q, qd, tau)
            continue
        close(fast.forward_dynamics(q, qd, tau), expected, "FD")


@pytest.mark.parametrize("name", QUICK)
def test_the_compiled_dynamics_are_the_arms(name):
    agree(load(name))


@pytest.mark.slow
@pytest.mark.parametrize("name", FIXED_BASE)
def test_every_fixed_base_arm_of_example_robot_data(name, monkeypatch):
    """The expressions on every arm, evaluated by CasADi's virtual machine (the generated C
    of the same expressions is checked on the quick arms: compiling 40 arms costs minutes)."""
    import robodyn.compiled.dynamics as dynamics

    monkeypatch.setattr(dynamics, "compiled", lambda ca, functions, label: (functions, None))
    agree(load(name), seed=1, count=5)


def test_payloads_locked_joints_and_joint_dynamics_are_generated_too():
    """The variants' descriptions (merged payload inertias, reduced models, armature on M's
    diagonal, viscous and Coulomb friction in the inverse and forward dynamics)."""
    arm = load("ur5")
    n = arm.n
    rng = np.random.default_rng(3)
    dynamic = arm.with_joint_dynamics(
        armature=rng.uniform(0, 0.1, n), damping=rng.uniform(0, 2, n), friction=rng.uniform(0, 1, n)
    )
    for variant in (
        arm.with_payload(2.5, com=(0.01, 0.02, 0.05)),
        dynamic,
        dynamic.with_payload(1.0),
        arm.locked({"wrist_3_joint": 0.4, "elbow_joint": -0.3}),
    ):
        agree(variant, seed=4)
    panda = load("panda").locked({"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.03})
    agree(panda, seed=5)


def test_stacked_rows_equal_single_states():
    arm = load("panda")
    fast = rd.compile(arm)
    rows = list(states(arm, seed=6, count=7))
    Q, QD, QDD, TAU = (np.array([r[k] for r in rows]) for k in range(4))
    M = fast.M(Q)
    assert M.shape == (7, arm.n, arm.n)
    for k in range(7):
        np.testing.assert_array_equal(M[k], fast.M(Q[k]))
        np.testing.assert_array_equal(fast.G(Q)[k], fast.G(Q[k]))
        np.testing.assert_array_equal(fast.V(Q, QD)[k], fast.V(Q[k], QD[k]))
        np.testing.assert_array_equal(
            fast.inverse_dynamics(Q, QD, QDD)[k], fast.inverse_dynamics(Q[k], QD[k], QDD[k])
        )
        np.testing.assert_array_equal(
            fast.forward_dynamics(Q, QD, TAU)[k], fast.forward_dynamics(Q[k], QD[k], TAU[k])
        )
    close(fast.forward_dynamics(Q, QD, TAU), arm.forward_dynamics(Q, QD, TAU), "stacked FD")
    with pytest.raises(rd.InputError, match="no rows"):  # as the arm's own methods
        fast.M(np.zeros((0, arm.n)))


def test_the_linearization_is_the_forward_dynamics_derivative():
    """A, B by automatic differentiation against central differences of the arm's forward
    dynamics and against Pinocchio's ABA derivatives (damping in A, no Coulomb friction)."""
    import pinocchio as pin

    arm = load("ur5").with_joint_dynamics(damping=np.linspace(0.1, 0.6, 6))
    fast = rd.compile(arm)
    n, h = arm.n, 1e-6
    for q, qd, _, tau in states(arm, seed=7, count=3):
        A, B = fast.linearize(q, qd, tau)
        assert A.shape == (2 * n, 2 * n) and B.shape == (2 * n, n)
        np.testing.assert_array_equal(A[:n, n:], np.eye(n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = h
            dq = (arm.forward_dynamics(q + e, qd, tau) - arm.forward_dynamics(q - e, qd, tau)) / (
                2 * h
            )
            dqd = (arm.forward_dynamics(q, qd + e, tau) - arm.forward_dynamics(q, qd - e, tau)) / (
                2 * h
            )
            dtau = (arm.forward_dynamics(q, qd, tau + e) - arm.forward_dynamics(q, qd, tau - e)) / (
                2 * h
            )
            np.testing.assert_allclose(A[n:, j], dq, rtol=1e-5, atol=1e-5)
            np.testing.assert_allclose(A[n:, n + j], dqd, rtol=1e-5, atol=1e-5)
            np.testing.assert_allclose(B[n:, j], dtau, rtol=1e-5, atol=1e-5)
        model, data = arm.model, arm.model.createData()
        rigid_tau = tau - arm.description.damping * qd
        pin.computeABADerivatives(model, data, q, qd, rigid_tau)
        np.testing.assert_allclose(A[n:, :n], data.ddq_dq, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(
            A[n:, n:], data.ddq_dv - data.Minv @ np.diag(arm.description.damping), atol=1e-9
        )


def test_the_functions_take_column_vectors_for_an_optimization():
    arm = load("elbow")
    fast = rd.compile(arm)
    assert set(fast.functions) >= {"M", "V", "G", "inverse_dynamics", "forward_dynamics"}
    q = casadi.SX.sym("q", 2)
    energy = 0.5 * casadi.mtimes([q.T, fast.functions["M"](q), q])  # symbolic use
    gradient = casadi.Function("g", [q], [casadi.gradient(energy, q)])
    value = np.array(gradient([0.3, 0.5])).ravel()
    x = np.array([0.3, 0.5])
    h = 1e-6
    fd = [
        (
            0.5 * (x + h * e) @ arm.M(x + h * e) @ (x + h * e)
            - 0.5 * (x - h * e) @ arm.M(x - h * e) @ (x - h * e)
        )
        / (2 * h)
        for e in np.eye(2)
    ]
    np.testing.assert_allclose(value, fd, rtol=1e-7)


def test_bad_input_is_a_robodyn_error():
    arm = load("elbow")
    fast = rd.compile(arm)
    with pytest.raises(rd.InputError, match="shape"):
        fast.M([0.0, 0.0, 0.0])
    with pytest.raises(rd.InputError):
        fast.forward_dynamics([0.0, np.nan], [0, 0], [0, 0])
    with pytest.raises(rd.InputError):
        fast.V(np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(rd.InputError, match="rd.compile"):
        rd.compile("elbow")  # type: ignore[arg-type]
    assert repr(fast) == "rd.Compiled(elbow, n=2)"


def test_without_casadi_the_message_names_the_extra(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi raises ImportError
    with pytest.raises(rd.MissingDependencyError, match="compiled"):
        rd.compile(load("elbow"))


# --- the compiled code and its cache --------------------------------------------------------


@pytest.fixture(autouse=True)
def own_cache(tmp_path_factory, monkeypatch):
    """Each test module's compiled code in a folder of its own (not the user's cache)."""
    monkeypatch.setenv("ROBODYN_CACHE", str(tmp_path_factory.getbasetemp() / "robodyn-cache"))


SECOND_PROCESS = """
import json, sys, warnings
import numpy as np
import robodyn as rd
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    arm = rd.load("ur5").with_payload(float(sys.argv[1]))
    fast = rd.compile(arm)
q = np.full(6, 0.3)
print(json.dumps({
    "shared": str(fast.shared_object),
    "warned": [str(w.message) for w in caught if "compiler" in str(w.message)],
    "error": float(np.abs(fast.M(q) - arm.M(q)).max()),
}))
"""


def run_second_process(tmp_path, payload: float, path: str | None) -> dict:
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ)
    env.pop("CC", None)
    if path is not None:
        env["PATH"] = path
    script = tmp_path / "second.py"
    script.write_text(SECOND_PROCESS)
    done = subprocess.run(
        [sys.executable, str(script), str(payload)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_code_is_cached_for_another_process_and_a_new_payload_is_new_code(tmp_path):
    import shutil

    from robodyn.compiled.cache import find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler here")
    arm = load("ur5").with_payload(0.7)
    fast = rd.compile(arm)
    assert fast.shared_object is not None and fast.shared_object.is_file()
    # a second process with no compiler on its PATH loads the cached code, says nothing
    bare = tmp_path / "bin"
    bare.mkdir()
    (bare / "python").symlink_to(shutil.which("python") or "/usr/bin/python3")
    second = run_second_process(tmp_path, 0.7, str(bare))
    assert second["shared"] == str(fast.shared_object) and not second["warned"]
    assert second["error"] < 1e-12
    # another payload is other code: compiled anew, a file of its own
    other = rd.compile(load("ur5").with_payload(0.9))
    assert other.shared_object is not None and other.shared_object != fast.shared_object
    np.testing.assert_allclose(
        other.M(np.zeros(6)), load("ur5").with_payload(0.9).M(np.zeros(6)), atol=1e-12
    )


def test_without_a_compiler_the_virtual_machine_runs_with_one_warning(tmp_path, monkeypatch):
    import robodyn.compiled.cache as cache

    monkeypatch.setenv("ROBODYN_CACHE", str(tmp_path / "empty-cache"))
    monkeypatch.setattr(cache, "find_compiler", lambda: None)
    monkeypatch.setattr(cache, "_warned", False)
    arm = load("elbow").with_payload(0.3)
    with pytest.warns(rd.RobodynWarning, match="no C compiler"):
        fast = rd.compile(arm)
    assert fast.shared_object is None
    agree(arm)  # the same numbers on the virtual machine
    with warnings.catch_warnings():
        warnings.simplefilter("error", rd.RobodynWarning)
        rd.compile(load("polar"))  # warned once a process


def test_a_failing_compiler_is_a_robodyn_error(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBODYN_CACHE", str(tmp_path / "fresh-cache"))
    monkeypatch.setenv("CC", "false")  # exits 1
    with pytest.raises(rd.RobodynError, match="failed"):
        rd.compile(load("elbow").with_payload(0.11))
