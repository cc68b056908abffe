"""Outside checks of issue 24's pieces: robodyn.urdf_writer.model_urdf read back by
rd.from_urdf_string, MJCF files that MuJoCo itself wrote from example-robot-data's URDFs
against MuJoCo, panda's locked fingers against MuJoCo on a URDF with the fingers fixed, one
stop impact against its closed form (rows of a batch of variants), and the sampled-loop radius
against scipy's zero-order-hold discretization and a closed loop built apart.

Every expected value is computed here, by Pinocchio, MuJoCo, scipy or a closed form. The
faults found are xfail(strict=True) tests naming the fault: they fail once it is fixed."""

from __future__ import annotations

import itertools
import re
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import scipy.signal
from example_arms import FIXED_BASE, load

import robodyn as rd
from robodyn.control.stability import loop_radius
from robodyn.urdf import example_robot_path
from robodyn.urdf_writer import JointLimits, model_urdf

mujoco = pytest.importorskip("mujoco")
TEXTBOOK = ["elbow", "polar", "cylindrical"]
STATES = 20
REL = 1e-10


def states(arm: rd.Manipulator, seed: int, count: int = STATES):
    """Seeded (q, qd, qdd, tau): q inside the limits (continuous joints in [-pi, pi])."""
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    for _ in range(count):
        yield (
            rng.uniform(lower, upper),
            rng.standard_normal(arm.n),
            rng.standard_normal(arm.n),
            5.0 * rng.standard_normal(arm.n),
        )


def close(actual, expected, what: str) -> float:
    """Assert |actual - expected| <= REL max(1, |expected|); return the relative error."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    error = float(np.abs(actual - expected).max(initial=0.0)) / scale
    assert error <= REL, f"{what}: relative error {error:.3g}"
    return error


# --- 1. model_urdf round trip -------------------------------------------------------------


def joint_entries(arm: rd.Manipulator) -> list[list[JointLimits]]:
    """One JointLimits per joint from the arm's own limits and joint dynamics."""
    limits = rd.Limits.from_arm(arm)
    lower, upper = arm.position_limits
    velocity = limits.velocity if limits.velocity is not None else np.full(arm.n, np.inf)
    effort = limits.effort if limits.effort is not None else np.full(arm.n, np.inf)
    entries = []
    for j, name in enumerate(arm.joint_names):
        bounded = bool(np.isfinite(lower[j]) and np.isfinite(upper[j]))
        entries.append(
            [
                JointLimits(
                    name,
                    float(lower[j]) if bounded else None,
                    float(upper[j]) if bounded else None,
                    float(effort[j]) if np.isfinite(effort[j]) else 0.0,
                    float(velocity[j]) if np.isfinite(velocity[j]) else 0.0,
                    float(arm.description.damping[j]),
                    float(arm.description.friction[j]),
                )
            ]
        )
    return entries


def body_poses(arm: rd.Manipulator, q: np.ndarray) -> dict[str, np.ndarray]:
    """Pinocchio's pose of every BODY frame (by name) at robodyn's q."""
    model = arm.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, arm.to_pinocchio(q))
    return {
        frame.name: data.oMf[k].homogeneous
        for k, frame in enumerate(model.frames)
        if frame.type == pin.FrameType.BODY
    }


@pytest.mark.parametrize(
    "name",
    [name for name in FIXED_BASE + TEXTBOOK],
)
def test_model_urdf_round_trip(name):
    """The arm's Pinocchio model written by model_urdf and read back: the same joints,
    limits, joint dynamics, M, V, G, inverse dynamics and body frame poses."""
    arm = load(name)
    text = model_urdf(arm.model, arm.name, joint_entries(arm), visuals=())
    back = rd.from_urdf_string(text)
    assert back.joint_names == arm.joint_names
    assert back.joint_types == arm.joint_types
    mine, theirs = rd.Limits.from_arm(arm), rd.Limits.from_arm(back)
    for field in ("lower", "upper", "effort", "velocity"):
        np.testing.assert_array_equal(getattr(theirs, field), getattr(mine, field))
    np.testing.assert_array_equal(back.description.damping, arm.description.damping)
    np.testing.assert_array_equal(back.description.friction, arm.description.friction)
    worst = 0.0
    for q, qd, qdd, _ in states(arm, seed=24):
        worst = max(worst, close(back.M(q), arm.M(q), "M"))
        worst = max(worst, close(back.V(q, qd), arm.V(q, qd), "V"))
        worst = max(worst, close(back.G(q), arm.G(q), "G"))
        tau = arm.inverse_dynamics(q, qd, qdd)
        worst = max(worst, close(back.inverse_dynamics(q, qd, qdd), tau, "ID"))
        expected, got = body_poses(arm, q), body_poses(back, q)
        assert set(expected) <= set(got), sorted(set(expected) - set(got))
        for frame, pose in expected.items():
            worst = max(worst, close(got[frame], pose, f"pose of {frame}"))
    assert worst < REL


def test_the_textbook_and_example_arms_cover_prismatic_and_continuous_joints():
    kinds = {t for name in TEXTBOOK + FIXED_BASE for t in load(name).joint_types}
    assert {"revolute", "prismatic", "continuous"} <= kinds


#: a fixed joint named before a moving sibling: Pinocchio visits a link's children in the
#: order of their joints' names, so zeta (behind a_fixed) comes before beta.
BRANCHED = """<robot name="branched">
  <link name="base"/>
  <link name="post"/>
  <link name="one"><inertial><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <link name="two"><inertial><origin xyz="0.1 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial></link>
  <joint name="a_fixed" type="fixed"><parent link="base"/><child link="post"/>
    <origin xyz="0 0 0.5"/></joint>
  <joint name="zeta" type="revolute"><parent link="post"/><child link="one"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="beta" type="revolute"><parent link="base"/><child link="two"/>
    <origin xyz="0 0.3 0"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
</robot>"""


def test_model_urdf_keeps_the_joint_order_of_a_branched_tree():
    arm = rd.from_urdf_string(BRANCHED)
    assert arm.joint_names == ["zeta", "beta"]
    back = rd.from_urdf_string(model_urdf(arm.model, arm.name, joint_entries(arm)))
    assert back.joint_names == arm.joint_names


def test_a_name_a_joint_and_a_link_share_is_the_links_frame():
    """z1 has a fixed joint and a link both named 'gripperStator' (Pinocchio's lookup by
    name alone raised 'Several frames match the filter'): frame= means the link."""
    import pinocchio as pin

    arm = load("z1")
    names = [frame.name for frame in arm.model.frames]
    assert names.count("gripperStator") == 2
    q = np.linspace(-0.3, 0.3, arm.n)
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.to_pinocchio(q))
    link = arm.model.getFrameId("gripperStator", pin.FrameType.BODY)
    np.testing.assert_allclose(arm.frame_pose(q, "gripperStator"), data.oMf[link].homogeneous)


# --- 2. MJCF written by MuJoCo from example-robot-data's URDFs ----------------------------


def bare_urdf(name: str) -> str:
    """example-robot-data's URDF of ``name`` without <visual> and <collision>."""
    text = example_robot_path(name).read_text()
    return re.sub(r"<visual\b.*?</visual>|<collision\b.*?</collision>", "", text, flags=re.S)


def mujoco_no_constraints(xml: str):
    model = mujoco.MjModel.from_xml_string(xml)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT  # limits, friction loss
    return model


@pytest.mark.parametrize(
    "name",
    [name for name in FIXED_BASE],
)
def test_mjcf_saved_by_mujoco_equals_mujoco(name, tmp_path):
    """MuJoCo reads the URDF and writes MJCF (mj_saveLastXML); rd.load of that file gives
    MuJoCo's joints, ranges and joint dynamics, and its M, G, inverse and forward dynamics."""
    load(name)  # skips what rd.load refuses
    try:
        converted = mujoco.MjModel.from_xml_string(bare_urdf(name))
    except ValueError as err:
        pytest.skip(f"MuJoCo refuses {name}'s URDF: {str(err).splitlines()[0]}")
    path = tmp_path / f"{name}.xml"
    mujoco.mj_saveLastXML(str(path), converted)
    arm = load(str(path))  # skips what rd.load refuses of MuJoCo's file
    model = mujoco_no_constraints(path.read_text())
    data = mujoco.MjData(model)
    assert model.nq == model.nv  # hinges and slides only
    assert arm.joint_names == [model.joint(j).name for j in range(model.njnt)]
    limits = rd.Limits.from_arm(arm)
    for j in range(model.njnt):
        if model.jnt_limited[j]:
            expected = tuple(model.jnt_range[j])
            assert (limits.lower[j], limits.upper[j]) == pytest.approx(expected, rel=REL)
        else:  # a hinge without range: robodyn's continuous joint, q still the angle
            assert (limits.lower[j], limits.upper[j]) == (-np.inf, np.inf)
            assert model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE or (
                arm.joint_types[j] == "continuous"
            )
    np.testing.assert_allclose(arm.armature, model.dof_armature, rtol=REL, atol=0)
    np.testing.assert_allclose(arm.description.damping, model.dof_damping, rtol=REL, atol=0)
    np.testing.assert_allclose(arm.description.friction, model.dof_frictionloss, rtol=REL, atol=0)
    coulomb = arm.description.friction  # friction loss is a constraint in MuJoCo: off here
    worst = 0.0
    for q, qd, qdd, tau in states(arm, seed=2):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, 0.0, 0.0
        mujoco.mj_forward(model, data)
        M = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M)
        worst = max(worst, close(arm.M(q), M, "M"))
        worst = max(worst, close(arm.G(q), data.qfrc_bias, "G"))
        data.qvel[:], data.qacc[:] = qd, qdd
        mujoco.mj_inverse(model, data)  # M qdd + C qd + G + damping qd
        expected = data.qfrc_inverse.copy()
        worst = max(
            worst, close(arm.inverse_dynamics(q, qd, qdd) - coulomb * np.sign(qd), expected, "ID")
        )
        data.qacc[:], data.qfrc_applied[:] = 0.0, tau
        mujoco.mj_forward(model, data)
        qdd_robodyn = arm.forward_dynamics(q, qd, tau + coulomb * np.sign(qd))
        worst = max(worst, close(qdd_robodyn, data.qacc, "forward dynamics"))
    assert worst < REL


#: two branches off one base, declared zeta then alpha, each with its own armature.
BRANCHED_MJCF = """<mujoco model="order">
  <worldbody>
    <body name="base" pos="0 0 0.2">
      <geom type="sphere" size="0.05" mass="1"/>
      <body name="b1" pos="0 0 0.5">
        <joint name="zeta" type="hinge" axis="0 1 0" range="-1 1" armature="0.1"
               damping="0.7"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04" mass="2"/>
      </body>
      <body name="b2" pos="0 0.3 0.5">
        <joint name="alpha" type="hinge" axis="1 0 0" range="-1 1" armature="0.5"
               damping="0.2"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03" mass="1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_mjcf_branches_keep_mujocos_joint_order_and_armature(tmp_path):
    path = tmp_path / "order.xml"
    path.write_text(BRANCHED_MJCF)
    arm = rd.load(path)
    model = mujoco_no_constraints(BRANCHED_MJCF)
    data = mujoco.MjData(model)
    names = [model.joint(j).name for j in range(model.njnt)]
    order = [arm.joint_names.index(name) for name in names]  # robodyn's index of MuJoCo's j
    for q, _, _, _ in states(arm, seed=5, count=5):
        data.qpos[:] = q[order]
        mujoco.mj_forward(model, data)
        M = np.zeros((2, 2))
        mujoco.mj_fullM(model, data, M)
        close(arm.M(q)[np.ix_(order, order)], M, "M")  # by name, whatever the order
    assert arm.joint_names == names


#: a body in a <frame>, as MuJoCo writes fused static bodies.
FRAMED_MJCF = """<mujoco model="framed">
  <worldbody>
    <body name="link1" pos="0 0 0.3">
      <inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <joint name="j1" axis="0 1 0" range="-1 1"/>
      <frame pos="0.2 0 0">
        <body name="link2">
          <inertial pos="0.1 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>
          <joint name="j2" axis="0 1 0" range="-1 1"/>
        </body>
      </frame>
    </body>
  </worldbody>
</mujoco>
"""


def test_mjcf_bodies_inside_a_frame_are_loaded(tmp_path):
    """A <frame> holding a body (Pinocchio's parser skips it; robodyn flattens the frame)."""
    path = tmp_path / "framed.xml"
    path.write_text(FRAMED_MJCF)
    model = mujoco_no_constraints(FRAMED_MJCF)
    arm = rd.load(path)
    assert arm.joint_names == [model.joint(j).name for j in range(model.njnt)]
    data = mujoco.MjData(model)
    for q, _, _, _ in states(arm, seed=2, count=5):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        M = np.zeros((arm.n, arm.n))
        mujoco.mj_fullM(model, data, M)
        close(arm.M(q), M, "M")
        close(arm.G(q), data.qfrc_bias, "G")


# --- 3. locked joints against MuJoCo --------------------------------------------------------


def fixed_at(urdf: str, values: dict[str, float]) -> str:
    """The URDF with the named joints fixed at their values: the child's origin moved by
    value * axis (the axis in the joint's frame, rotated into the parent's by the origin)."""
    root = ET.fromstring(urdf)
    for joint in root.findall("joint"):
        if joint.get("name") not in values:
            continue
        origin = joint.find("origin")
        xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
        axis = np.array([float(v) for v in joint.find("axis").get("xyz").split()])
        assert joint.get("type") == "prismatic"
        xyz = (
            xyz
            + pin.rpy.rpyToMatrix(*rpy) @ (axis / np.linalg.norm(axis)) * values[joint.get("name")]
        )
        origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
        joint.set("type", "fixed")
        for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller"):
            for element in joint.findall(tag):
                joint.remove(element)
    return ET.tostring(root, encoding="unicode")


def test_panda_with_locked_fingers_equals_mujoco_with_fixed_fingers():
    fingers = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.035}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)
        arm = rd.load("panda", locked=fingers)
        elsewhere = rd.load("panda", locked=dict.fromkeys(fingers, 0.0))
    model = mujoco_no_constraints(fixed_at(bare_urdf("panda"), fingers))
    data = mujoco.MjData(model)
    assert [model.joint(j).name for j in range(model.njnt)] == arm.joint_names
    worst, apart = 0.0, 0.0
    for q, _, _, _ in states(arm, seed=3):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        M = np.zeros((arm.n, arm.n))
        mujoco.mj_fullM(model, data, M)
        worst = max(worst, close(arm.M(q), M, "M"), close(arm.G(q), data.qfrc_bias, "G"))
        scale = max(1.0, np.abs(data.qfrc_bias).max())
        apart = max(apart, np.abs(elsewhere.G(q) - data.qfrc_bias).max() / scale)
    assert worst < REL
    assert apart > 1e3 * REL  # the check sees where the fingers are locked


# --- 4. one stop impact against its closed form ---------------------------------------------

STOP = 0.0123  # [m] or [rad]: no sample time hits it
ARM_RADIUS, IZZ = 0.3, 0.02  # the revolute body's centre of mass [m] and its own inertia


def one_joint(kind: str, mass: float) -> rd.Manipulator:
    """A prismatic joint along x or a revolute one about z: gravity (-z) does no work."""
    axis, com = ("1 0 0", "0 0 0") if kind == "prismatic" else ("0 0 1", f"{ARM_RADIUS} 0 0")
    return rd.from_urdf_string(
        f'<robot name="one"><link name="base"/><link name="body"><inertial>'
        f'<origin xyz="{com}"/><mass value="{mass}"/><inertia ixx="0.01" ixy="0" ixz="0" '
        f'iyy="0.01" iyz="0" izz="{IZZ}"/></inertial></link><joint name="j" type="{kind}">'
        f'<parent link="base"/><child link="body"/><axis xyz="{axis}"/>'
        f'<limit lower="-1" upper="1" effort="100" velocity="100"/></joint></robot>'
    )


@pytest.mark.parametrize("kind", ["prismatic", "revolute"])
@pytest.mark.parametrize("restitution", [0.0, 0.4, 1.0])
def test_a_stop_impact_rebounds_at_minus_e_times_the_speed(kind, restitution):
    """A joint coasting at v into its stop: qd = -e v after, q = STOP - e v (t - STOP / v),
    and the kinetic energy falls by (1 - e^2) I v^2 / 2; each row of a batch of three masses
    (and speeds) against its own closed form."""
    masses, speeds, duration = [0.5, 2.0, 7.0], np.array([0.9, 1.3, 2.1]), 0.05
    arms = [one_joint(kind, m) for m in masses]
    limits = rd.Limits(lower=[-np.inf], upper=[STOP], restitution=restitution)
    batch = rd.simulate_batch(
        arms, np.zeros((3, 1)), speeds[:, None], duration, 1e-3, limits=limits
    )
    t = batch.t
    for b, (mass, v) in enumerate(zip(masses, speeds)):
        inertia = mass if kind == "prismatic" else IZZ + mass * ARM_RADIUS**2
        hit = STOP / v
        after = t > hit
        q = np.where(after, STOP - restitution * v * (t - hit), v * t)
        qd = np.where(after, -restitution * v, v)
        np.testing.assert_allclose(batch.q[b, :, 0], q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.qd[b, :, 0], qd, rtol=0, atol=1e-12)
        before = 0.5 * inertia * v**2
        end = arms[b].kinetic_energy(batch.q[b, -1], batch.qd[b, -1])
        assert arms[b].kinetic_energy([0.0], [v]) == pytest.approx(before, rel=1e-12)
        assert before - end == pytest.approx((1 - restitution**2) * before, rel=1e-12, abs=1e-14)
        loss = batch.energy[b, 0] - batch.energy[b, -1]
        assert loss == pytest.approx((1 - restitution**2) * before, rel=1e-12, abs=1e-14)


# --- 5. the sampled-loop radius against scipy's discretization ----------------------------


def closed_loop(M, D, K, gains, period, delay, differenced):
    """The sampled loop's transition matrix built apart from robodyn: scipy's zoh of the
    linearized arm, then a delay line of measured states, the previous seen q (for the
    encoder difference) and the integral, stacked in that order."""
    n = M.shape[0]
    Kp, Kv, Ki = (np.diag(np.asarray(g, dtype=float)) for g in gains)
    Minv = np.linalg.inv(M)
    Ac = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ D]])
    Bc = np.vstack([np.zeros((n, n)), Minv])
    Phi, Gamma, *_ = scipy.signal.cont2discrete(
        (Ac, Bc, np.eye(2 * n), np.zeros((2 * n, n))), period, method="zoh"
    )
    integral = bool(np.any(Ki))
    sizes = [2 * n] + [2 * n] * delay + ([n] if differenced else []) + ([n] if integral else [])
    ends = np.cumsum(sizes)
    blocks = [slice(end - size, end) for size, end in zip(sizes, ends)]
    size = int(ends[-1])
    eye = np.eye(size)
    x, line = blocks[0], blocks[1 : 1 + delay]
    rest = blocks[1 + delay :]
    previous = rest.pop(0) if differenced else None
    z = rest.pop(0) if integral else None
    seen = eye[x] if delay == 0 else eye[line[-1]]  # x_(k-delay) from the state
    q_seen, qd_seen = seen[:n], seen[n:]
    velocity = (q_seen - eye[previous]) / period if differenced else qd_seen
    u = -Kp @ q_seen - Kv @ velocity + (Ki @ eye[z] if integral else 0.0)
    A = np.zeros((size, size))
    A[x] = Phi @ eye[x] + Gamma @ u
    for i, block in enumerate(line):
        A[block] = eye[x] if i == 0 else eye[line[i - 1]]
    if differenced:
        A[previous] = q_seen
    if integral:
        A[z] = eye[z] - period * q_seen
    return A


def test_loop_radius_equals_scipys_zoh_loop():
    """loop_radius against the loop built on scipy.signal.cont2discrete (zoh): panda at q0
    with damping, gravity's slope from Pinocchio's derivatives, PD and PID gains from a
    third of the stable range to well past it, delays 0 to 3, true and differenced
    velocity."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)
        panda = rd.load("panda", locked={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02})
    arm = panda.with_joint_dynamics(damping=np.linspace(0.5, 2.0, panda.n))
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    M = arm.M(q0)
    D = np.diag(arm.description.damping)
    K = pin.computeGeneralizedGravityDerivatives(arm.model, arm.model.createData(), q0).copy()
    np.testing.assert_allclose(K, K.T, atol=1e-9)  # a potential's Hessian
    period, m = 1e-3, np.diag(M)
    worst, radii = 0.0, []
    for delay, differenced, integral, scale in itertools.product(
        [0, 1, 2, 3], [False, True], [False, True], [0.3, 1.0, 3.0, 10.0, 30.0]
    ):
        w = 20.0 * scale  # (s + w)^3 per joint on the diagonal of M
        gains = (3 * w**2 * m, 3 * w * m, w**3 * m if integral else np.zeros(arm.n))
        expected = np.abs(
            np.linalg.eigvals(closed_loop(M, D, K, gains, period, delay, differenced))
        ).max()
        got = loop_radius(M, D, K, gains, period, delay, differenced)
        worst = max(worst, abs(got - expected) / expected)
        radii.append(expected)
        assert got == pytest.approx(expected, rel=REL), (delay, differenced, integral, scale)
    assert min(radii) < 1.0 < max(radii)  # stable and unstable loops both met
    assert worst < REL
