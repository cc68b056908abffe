"""MuJoCo models (MJCF) through rd.load: the dynamics against MuJoCo itself on the same file
(M, G, inverse dynamics, a free run), the limits and joint dynamics against MuJoCo's compiled
model, the viewer's geoms, the tool frame and what is refused or warned."""

from __future__ import annotations

import math
import re
import struct
import warnings

import numpy as np
import pytest

import robodyn as rd
from robodyn.urdf import example_robot_path

mujoco = pytest.importorskip("mujoco")

#: An arm with what MJCF files carry: degrees, default classes and a childclass, a joint
#: offset in its body, a rotated body, a body with two joints (Pinocchio's composite joint), an
#: unlimited hinge, a slide (whose range is in metres even in degree mode), inertia from geoms
#: and given, armature, damping and friction loss, actuators with gear and ranges, a site.
ARM = """<mujoco model="arm4">
  <compiler angle="degree"/>
  <default>
    <joint damping="0.3" armature="0.01"/>
    <default class="wrist">
      <joint damping="0.05" armature="0.002" frictionloss="0.1"/>
    </default>
  </default>
  <asset><mesh name="tet" file="tet.stl"/></asset>
  <worldbody>
    <geom type="plane" size="1 1 0.1"/>
    <body name="base" pos="0 0 0.1">
      <geom type="cylinder" size="0.05 0.05" rgba="0.2 0.2 0.8 1"/>
      <body name="link1" pos="0 0 0.1" quat="0.9 0.1 0.2 0.3">
        <joint name="j1" axis="0 0 1" range="-170 170" frictionloss="0.2"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.04"/>
        <body name="link2" pos="0.3 0 0" euler="10 20 30">
          <joint name="j2" axis="0 1 0.2" pos="0.01 0 0" damping="0.7" armature="0.05"/>
          <inertial pos="0.1 0.01 0" mass="1.3" diaginertia="0.01 0.02 0.015"
                    quat="0.8 0.1 0.1 0.1"/>
          <geom type="box" size="0.1 0.03 0.03" pos="0.1 0 0"/>
          <body name="link3" pos="0.25 0 0">
            <joint name="j3" type="slide" axis="1 0 0" range="-0.1 0.2"/>
            <geom type="sphere" size="0.04" mass="0.5"/>
            <body name="hand" pos="0.05 0 0" childclass="wrist">
              <joint name="j4" axis="1 0 0"/>
              <joint name="j5" axis="0 1 0" pos="0 0 0.02" range="-90 90"/>
              <geom type="mesh" mesh="tet" mass="0" contype="0" conaffinity="0"/>
              <geom type="ellipsoid" size="0.03 0.02 0.01" pos="0.04 0 0" mass="0.1"/>
              <site name="tip" pos="0.08 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j1" gear="50" ctrlrange="-2 2"/>
    <motor joint="j2" gear="10" forcerange="-7 7"/>
    <motor joint="j3" gear="3" ctrlrange="-1 1" forcerange="-0.5 0.5"/>
    <position joint="j5" kp="10" forcerange="-4 4" gear="2"/>
  </actuator>
</mujoco>
"""


def tetrahedron_stl() -> bytes:
    """A 5 cm tetrahedron as binary STL (what MuJoCo reads)."""
    a, b, c, d = (0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)
    faces = [(a, c, b), (a, b, d), (a, d, c), (b, c, d)]
    out = bytearray(b"robodyn test tetrahedron".ljust(80, b" ")) + struct.pack("<I", len(faces))
    for face in faces:
        out += (
            struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *v) for v in face) + b"\0\0"
        )
    return bytes(out)


@pytest.fixture
def arm_file(tmp_path):
    (tmp_path / "tet.stl").write_bytes(tetrahedron_stl())
    path = tmp_path / "arm.xml"
    path.write_text(ARM)
    return path


@pytest.fixture
def ur5_file(tmp_path):
    """ur5 as MuJoCo writes it from example-robot-data's URDF (geometry dropped)."""
    text = example_robot_path("ur5").read_text()
    text = re.sub(r"<visual>.*?</visual>|<collision>.*?</collision>", "", text, flags=re.S)
    path = tmp_path / "ur5.xml"
    mujoco.mj_saveLastXML(str(path), mujoco.MjModel.from_xml_string(text))
    return path


def mujoco_model(path, constraints=False):
    model = mujoco.MjModel.from_xml_path(str(path))
    if not constraints:  # limits and friction loss are constraints in MuJoCo
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    return model


def states(arm, count, seed):
    rng = np.random.default_rng(seed)
    lower, upper = arm.position_limits
    for _ in range(count):
        q = rng.uniform(-1.0, 1.0, arm.n)
        bounded = lower < upper
        q = np.where(bounded, np.clip(q, lower + 1e-3, upper - 1e-3), q)
        yield q, rng.normal(size=arm.n), rng.normal(size=arm.n)


@pytest.mark.parametrize("which", ["arm", "ur5"])
def test_mass_matrix_gravity_and_inverse_dynamics_equal_mujocos(which, arm_file, ur5_file):
    path = arm_file if which == "arm" else ur5_file
    arm = rd.load(path)
    model = mujoco_model(path)
    data = mujoco.MjData(model)
    assert arm.n == model.nv
    worst = 0.0
    for q, qd, qdd in states(arm, 20, seed=3):
        data.qpos[:], data.qvel[:] = q, 0.0
        mujoco.mj_forward(model, data)
        M = np.zeros((arm.n, arm.n))
        mujoco.mj_fullM(model, data, M)
        G = data.qfrc_bias.copy()
        data.qvel[:], data.qacc[:] = qd, qdd
        mujoco.mj_inverse(model, data)
        # MuJoCo's inverse: M qdd + C qd + G + damping qd (friction loss is a constraint, off)
        coulomb = arm.description.friction * np.sign(qd)
        tau = arm.inverse_dynamics(q, qd, qdd) - coulomb
        scale = max(1.0, np.abs(M).max())
        worst = max(worst, np.abs(arm.M(q) - M).max() / scale)
        np.testing.assert_allclose(arm.M(q), M, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(arm.G(q), G, rtol=0, atol=1e-10 * max(1.0, np.abs(G).max()))
        np.testing.assert_allclose(
            tau, data.qfrc_inverse, rtol=0, atol=1e-10 * max(1.0, np.abs(tau).max())
        )
    assert worst < 1e-12


def test_a_free_run_equals_mujocos_rk4(arm_file):
    """Forward dynamics through time: robodyn's RK4 and MuJoCo's, 1 ms, damping acting (the
    friction loss set to zero: MuJoCo solves it as a soft constraint)."""
    path = arm_file
    text = re.sub(r"<actuator>.*</actuator>", "", ARM, flags=re.S)  # a servo would pull j5
    path.write_text(text.replace('frictionloss="0.2"', "").replace(' frictionloss="0.1"', ""))
    arm = rd.load(path)
    model = mujoco_model(path)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = 1e-3
    data = mujoco.MjData(model)
    q0 = np.array([0.3, -0.5, 0.05, 0.4, 0.2])
    qd0 = np.array([0.5, 0.0, -0.2, 1.0, 0.0])
    data.qpos[:], data.qvel[:] = q0, qd0
    qs = []
    for _ in range(400):
        mujoco.mj_step(model, data)
        qs.append(data.qpos.copy())
    traj = rd.simulate(arm, q0, qd0, 0.4, dt=1e-3)
    np.testing.assert_allclose(traj.q[1:], np.array(qs), rtol=0, atol=1e-10)
    assert np.abs(traj.q[-1] - q0).max() > 1e-2  # it moved


def test_limits_and_joint_dynamics_are_mujocos(arm_file):
    arm = rd.load(arm_file)
    model = mujoco_model(arm_file)
    assert arm.joint_names == [model.joint(j).name for j in range(model.njnt)]
    limits = rd.Limits.from_arm(arm)
    for j in range(model.njnt):
        if model.jnt_limited[j]:
            assert (limits.lower[j], limits.upper[j]) == pytest.approx(
                tuple(model.jnt_range[j]), abs=1e-15
            )
        else:
            assert (limits.lower[j], limits.upper[j]) == (-np.inf, np.inf)
    np.testing.assert_allclose(arm.armature, model.dof_armature, atol=0)
    np.testing.assert_allclose(arm.description.damping, model.dof_damping, atol=0)
    np.testing.assert_allclose(arm.description.friction, model.dof_frictionloss, atol=0)
    # the torque each joint's actuators reach: gear * min(|ctrl| range, |force| range); none for j4
    expected = [50 * 2, 10 * 7, 3 * min(1, 0.5), np.inf, 2 * 4]
    np.testing.assert_allclose(limits.effort, expected)
    assert arm.joint_types == ["revolute", "continuous", "prismatic", "continuous", "revolute"]


def test_autolimits_off_and_limited_false_follow_mujoco(tmp_path):
    text = """<mujoco><compiler angle="radian" autolimits="false"/>
      <worldbody><body name="a"><joint name="ja" range="-1 1" limited="false"/>
        <geom type="sphere" size="0.1" pos="0.2 0 0"/>
        <body name="b" pos="0.3 0 0"><joint name="jb" axis="0 1 0" range="-0.5 0.7" limited="true"/>
          <geom type="sphere" size="0.1" pos="0.2 0 0"/></body></body></worldbody></mujoco>"""
    path = tmp_path / "m.xml"
    path.write_text(text)
    arm = rd.load(path)
    model = mujoco_model(path)
    assert list(model.jnt_limited) == [0, 1]
    limits = rd.Limits.from_arm(arm)
    assert limits.lower[0] == -np.inf and limits.upper[0] == np.inf
    assert (limits.lower[1], limits.upper[1]) == (-0.5, 0.7)


def mujoco_poses(model, q):
    """MuJoCo's world poses (4 x 4) of the bodies and sites at q, by name."""
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    poses = {}
    for kind, count, xpos, xmat in (
        (mujoco.mjtObj.mjOBJ_BODY, model.nbody, data.xpos, data.xmat),
        (mujoco.mjtObj.mjOBJ_SITE, model.nsite, data.site_xpos, data.site_xmat),
    ):
        for i in range(count):
            name = mujoco.mj_id2name(model, kind, i)
            if name and name != "world":
                pose = np.eye(4)
                pose[:3, :3], pose[:3, 3] = xmat[i].reshape(3, 3), xpos[i]
                poses[name] = pose
    return poses


def assert_poses_equal_mujocos(arm, path, count=5, seed=1, atol=1e-12):
    """Every body and site of the file: robodyn's frame pose equals MuJoCo's."""
    model = mujoco_model(path)
    for q, _, _ in states(arm, count, seed=seed):
        poses = mujoco_poses(model, q)
        assert poses
        for name, pose in poses.items():
            np.testing.assert_allclose(arm.frame_pose(q, frame=name), pose, atol=atol, err_msg=name)


def test_the_tool_is_the_files_last_frame_and_frames_are_mujocos(arm_file):
    arm = rd.load(arm_file)
    assert arm.tool == "tip"
    assert_poses_equal_mujocos(arm, arm_file)
    model = mujoco_model(arm_file)
    for q, _, _ in states(arm, 3, seed=2):
        np.testing.assert_allclose(arm.frame_pose(q), mujoco_poses(model, q)["tip"], atol=1e-12)
    # variants keep the tool: a payload at the tool sits at the site
    heavy = arm.with_payload(2.0)
    assert heavy.tool == "tip" and arm.locked({"j3": 0.1}).tool == "tip"
    q = np.array([0.1, 0.2, 0.05, 0.3, 0.1])
    J = arm.jacobian(q, frame="tip")[:3]
    np.testing.assert_allclose(heavy.M(q) - arm.M(q), 2.0 * J.T @ J, atol=1e-12)


def test_variants_locked_joints_and_the_description_round_trip(arm_file):
    arm = rd.load(arm_file)
    again = rd.Manipulator.from_description(arm.description)
    q = np.array([0.1, 0.2, 0.05, 0.3, 0.1])
    np.testing.assert_array_equal(again.M(q), arm.M(q))
    hand = rd.load(arm_file, locked={"j4": 0.3, "j5": 0.1})
    full = arm.M(np.array([0.1, 0.2, 0.05, 0.3, 0.1]))
    np.testing.assert_allclose(hand.M(q[:3]), full[:3, :3], atol=1e-12)
    np.testing.assert_allclose(hand.G(q[:3]), arm.G(q)[:3], atol=1e-12)
    # an unlimited slide may be locked anywhere
    slide = ARM.replace('range="-0.1 0.2"', "")
    arm_file.write_text(slide)
    assert rd.load(arm_file, locked={"j3": 3.0}).n == 4


def test_the_viewer_shows_the_geoms(arm_file, tmp_path):
    pytest.importorskip("meshcat")
    arm = rd.load(arm_file)
    visuals = arm.urdf.count("<visual>")
    # cylinder; capsule (cylinder + 2 spheres); box; sphere; mesh; ellipsoid: the plane left out
    assert visuals == 1 + 3 + 1 + 1 + 1 + 1
    assert "tet.stl" in arm.urdf
    viewer = rd.Viewer(arm)
    page = tmp_path / "arm.html"
    viewer.save_html(page)
    assert page.stat().st_size > 1000
    assert len(viewer.visual_model.geometryObjects) == visuals


def test_a_missing_mesh_warns_and_loads_the_dynamics(arm_file):
    (arm_file.parent / "tet.stl").unlink()
    with pytest.warns(rd.RobodynWarning, match="no geometry"):
        arm = rd.load(arm_file)
    assert arm.n == 5


def test_a_urdf_named_xml_still_loads_as_urdf(tmp_path):
    path = tmp_path / "elbow.xml"
    path.write_text(rd.load("elbow").urdf)
    arm = rd.load(path)
    np.testing.assert_array_equal(arm.M([0.1, 0.2]), rd.load("elbow").M([0.1, 0.2]))


BODY = '<body name="a"><geom type="sphere" size="0.1" pos="0.2 0 0"/>{}</body>'


@pytest.mark.parametrize(
    ("inside", "match"),
    [
        ("<freejoint/>", "free joint"),
        ('<joint type="ball"/>', "ball joint"),
        ('<joint name="j" ref="10"/>', "ref=10"),
        ('<joint name="j" range="1 -1"/>', "lower < upper"),
        ('<joint name="j" range="a b"/>', "not a list of numbers"),
        ('<joint name="j"/><geom type="mesh" mesh="tet"/>', "inertia from a mesh geom"),
        ('<joint name="j"/><geom type="mesh" mesh="tet" mass="0"/>', "inertia from a mesh geom"),
        (
            '<joint name="j"/><geom size="0.1" contype="0" conaffinity="0"/>',
            "contype = conaffinity",
        ),
    ],
)
def test_what_robodyn_cannot_take_is_refused_clearly(tmp_path, inside, match):
    path = tmp_path / "m.xml"
    (tmp_path / "tet.stl").write_bytes(tetrahedron_stl())
    asset = '<asset><mesh name="tet" file="tet.stl"/></asset>'
    path.write_text(f"<mujoco>{asset}<worldbody>{BODY.format(inside)}</worldbody></mujoco>")
    with pytest.raises(rd.URDFError, match=match) as info:
        rd.load(path)
    assert ".cpp" not in str(info.value) and ".hpp" not in str(info.value)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("<mujoco><worldbody>", "not readable as XML"),
        ('<mujoco><include file="nowhere.xml"/><worldbody/></mujoco>', "no file at"),
        ("<mujoco><worldbody/></mujoco>", "Pinocchio cannot build|no joint|at least"),
    ],
)
def test_a_broken_file_is_refused_clearly(tmp_path, text, match):
    path = tmp_path / "m.xml"
    path.write_text(text)
    with pytest.raises(rd.RobodynError, match=match) as info:
        rd.load(path)
    assert ".cpp" not in str(info.value)


@pytest.mark.parametrize(
    ("extra", "body", "match"),
    [
        ('<option gravity="0 0 -3"/>', '<joint name="j"/>', "gravity"),
        ("", '<joint name="j" stiffness="5"/>', "spring"),
        (
            '<equality><joint joint1="j" joint2="k"/></equality>',
            '<joint name="j"/><joint name="k" axis="0 1 0"/>',
            "equality",
        ),
    ],
)
def test_what_robodyn_does_not_model_is_warned(tmp_path, extra, body, match):
    path = tmp_path / "m.xml"
    path.write_text(f"<mujoco>{extra}<worldbody>{BODY.format(body)}</worldbody></mujoco>")
    with pytest.warns(rd.RobodynWarning, match=match) as record:
        rd.load(path)
    assert record[0].filename == __file__  # the warning points at the user's line


def test_includes_are_followed(tmp_path):
    body = BODY.format('<joint name="j"/>')
    (tmp_path / "body.xml").write_text(f"<mujoco><worldbody>{body}</worldbody></mujoco>")
    path = tmp_path / "m.xml"
    path.write_text('<mujoco><compiler angle="radian"/><include file="body.xml"/></mujoco>')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        arm = rd.load(path)
    assert arm.joint_names == ["j"]


#: Frames as MuJoCo 3 writes and users nest them: every orientation kind, a frame's
#: childclass, a geom's fromto inside a frame, a body after a frame at the world, and two
#: root bodies (Pinocchio's parser reads one tree).
FRAMES = """<mujoco model="framed">
  <compiler angle="degree" eulerseq="zyX"/>
  <default>
    <default class="heavy"><geom density="3000"/><joint damping="0.4"/></default>
  </default>
  <worldbody>
    <frame pos="0.1 0 0.2" euler="10 20 30">
      <frame pos="0 0.1 0" axisangle="1 1 0 40" childclass="heavy">
        <body name="a" pos="0.05 0 0" xyaxes="0 1 0 -1 0 0">
          <joint name="ja" axis="0 0 1" range="-90 90"/>
          <frame zaxis="1 0 1"><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/></frame>
          <frame pos="0.3 0 0" quat="0.9 0.1 -0.2 0.3">
            <body name="b">
              <joint name="jb" axis="0 1 0"/>
              <geom type="box" size="0.1 0.02 0.02" pos="0.1 0 0"/>
              <site name="tip" pos="0.2 0 0"/>
            </body>
          </frame>
        </body>
      </frame>
    </frame>
    <body name="other" pos="-0.5 0 0.1" zaxis="0 1 1">
      <joint name="jc" type="slide" axis="1 0 0" range="-0.2 0.2"/>
      <geom type="sphere" size="0.05" pos="0 0 0.1"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_frames_and_several_root_bodies_equal_mujoco(tmp_path):
    """Pinocchio's MJCF parser skips what a <frame> holds and reads one root body: robodyn
    flattens the frames (poses composed as MuJoCo reads them) and gathers the roots."""
    path = tmp_path / "framed.xml"
    path.write_text(FRAMES)
    arm = rd.load(path)
    model = mujoco_model(path)
    data = mujoco.MjData(model)
    names = [model.joint(j).name for j in range(model.njnt)]
    assert arm.joint_names == names == ["ja", "jb", "jc"]
    np.testing.assert_allclose(arm.description.damping, model.dof_damping)  # the childclass
    for q, _, _ in states(arm, 10, seed=4):
        data.qpos[:], data.qvel[:] = q, 0.0
        mujoco.mj_forward(model, data)
        M = np.zeros((arm.n, arm.n))
        mujoco.mj_fullM(model, data, M)
        np.testing.assert_allclose(arm.M(q), M, rtol=0, atol=1e-12)
        np.testing.assert_allclose(arm.G(q), data.qfrc_bias, rtol=0, atol=1e-11)
        tip = model.site("tip").id
        np.testing.assert_allclose(arm.frame_pose(q, "tip")[:3, 3], data.site_xpos[tip], atol=1e-13)
        np.testing.assert_allclose(
            arm.frame_pose(q, "tip")[:3, :3], data.site_xmat[tip].reshape(3, 3), atol=1e-13
        )


def test_a_bad_orientation_in_a_frame_is_refused(tmp_path):
    path = tmp_path / "bad.xml"
    body = '<body name="a"><joint name="j"/><geom size="0.1"/></body>'
    for frame, match in (
        ('<frame quat="0 0 0 0">', "zero-length"),
        ('<frame euler="1 2">', "3 finite numbers"),
        ('<frame quat="1 0 0 0" euler="0 0 0">', "one orientation"),
    ):
        path.write_text(f"<mujoco><worldbody>{frame}{body}</frame></worldbody></mujoco>")
        with pytest.raises(rd.URDFError, match=match):
            rd.load(path)


def assert_dynamics_equal_mujocos(arm, path, count=8, seed=5):
    """M, G on seeded states and every body's and site's pose: robodyn's equal MuJoCo's."""
    model = mujoco_model(path)
    data = mujoco.MjData(model)
    assert arm.n == model.nv
    for q, _, _ in states(arm, count, seed=seed):
        data.qpos[:], data.qvel[:] = q, 0.0
        mujoco.mj_forward(model, data)
        M = np.zeros((arm.n, arm.n))
        mujoco.mj_fullM(model, data, M)
        np.testing.assert_allclose(arm.M(q), M, rtol=0, atol=1e-12 * max(1.0, np.abs(M).max()))
        G = data.qfrc_bias
        np.testing.assert_allclose(arm.G(q), G, rtol=0, atol=1e-11 * max(1.0, np.abs(G).max()))
    assert_poses_equal_mujocos(arm, path, count=3, seed=seed)


def load_quietly(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return rd.load(path)


#: Two links on a base; {base} is the root body's pose (no joint in it), {extra} more roots.
BASED = """<mujoco><compiler angle="radian"/><worldbody>
  <body name="base" {base}>
    <geom type="box" size="0.1 0.1 0.05"/>
    <body name="a" pos="0 0.1 0.2"><joint name="j1" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>
      <body name="b" pos="0.4 0 0"><joint name="j2" axis="0 1 0"/>
        <geom type="sphere" size="0.05" pos="0.3 0 0"/><site name="tip" pos="0.3 0 0"/>
      </body>
    </body>
  </body>{extra}
</worldbody></mujoco>"""


@pytest.mark.parametrize(
    "base, extra",
    [
        ('pos="0.3 0.2 0.1" euler="0 0 0.4"', ""),
        ('pos="0 0 1" euler="1.5707963267948966 0 0"', ""),  # wall-mounted
        ('pos="0 0 1" quat="0.5 0.5 -0.5 0.1"', ""),
        (
            'pos="0 -0.5 0.3" euler="1.5707963 0 0"',
            '<body name="L" pos="0 0.5 0.3" euler="0 0.3 0"><joint name="l1" axis="0 1 0"/>'
            '<geom type="sphere" size="0.05" pos="0.3 0 0"/></body>',
        ),
    ],
)
def test_a_root_body_without_a_joint_keeps_its_pose(tmp_path, base, extra):
    """Pinocchio's parser places a jointless root body at the origin: robodyn keeps its pose
    (a tilted base tilts gravity in the joints' frames)."""
    path = tmp_path / "based.xml"
    path.write_text(BASED.format(base=base, extra=extra))
    arm = load_quietly(path)
    assert_dynamics_equal_mujocos(arm, path)


#: An arm whose body, geoms, inertial and site carry an orientation {o1} ... {o4}.
ORIENTED = """<mujoco><compiler {compiler}/>
  <default><site pos="0 0.01 0" {o4}/><default class="g"><geom {o4}/></default></default>
  <worldbody>
  <body name="a" pos="0 0 0.5" {o1}><joint name="j1" axis="0 1 0"/>
    <geom type="capsule" size="0.03 0.2" pos="0.2 0.1 0" {o2}/>
    <geom class="g" type="box" size="0.1 0.02 0.05" pos="0.1 0 0.1"/>
    <site name="sa" pos="0.1 0 0"/>
    <body name="b" pos="0.4 0 0" {o2}><joint name="j2" axis="1 0 0"/>
      <inertial pos="0.2 0.1 0" mass="2" diaginertia="0.03 0.02 0.04" {o3}/>
      <site name="sb" pos="0.1 0 0" {o1}/>
      <body name="c" pos="0.2 0 0" {o3}><joint name="j3" axis="0 0 1"/>
        <geom type="box" size="0.1 0.02 0.05" pos="0.1 0 0" {o4}/>
        <site name="sc" pos="0.1 0 0" {o3}/>
      </body>
    </body>
  </body>
  </worldbody></mujoco>"""


@pytest.mark.parametrize(
    "compiler",
    [
        'angle="radian"',
        'angle="degree"',
        'angle="radian" eulerseq="XYZ"',
        'eulerseq="ZYX"',
        'angle="radian" eulerseq="zxZ"',
    ],
)
@pytest.mark.parametrize(
    "kinds",
    [
        (
            'axisangle="1 1 0 0.5"',
            'axisangle="0 2 1 -0.7"',
            'axisangle="3 0 0 0.3"',
            'axisangle="1 1 1 0.9"',
        ),
        (
            'euler="0.5 0.3 0.2"',
            'euler="-0.2 0.6 0.1"',
            'euler="0.4 0 -0.3"',
            'euler="0.3 0.5 0.1"',
        ),
        ('quat="2 1 0 0"', 'xyaxes="0 1 0 -1 0 0.5"', 'zaxis="1 0 1"', 'quat="3 0 1 1"'),
    ],
)
def test_every_orientation_on_every_element_is_mujocos(tmp_path, compiler, kinds):
    """Bodies, geoms, an inertial and sites (their own and their default class's
    orientations): a non-unit axisangle, an upper-case (extrinsic) eulerseq, the degree unit."""
    o1, o2, o3, o4 = kinds
    if "degree" in compiler or "angle" not in compiler:  # degrees: the same turns, in degrees

        def degrees(text):
            key, values = text.split("=")
            numbers = [float(v) for v in values.strip('"').split()]
            if key == "euler":
                numbers = [math.degrees(v) for v in numbers]
            elif key == "axisangle":
                numbers[3] = math.degrees(numbers[3])
            return f'{key}="{" ".join(map(str, numbers))}"'

        o1, o2, o3, o4 = (degrees(o) for o in kinds)
    path = tmp_path / "oriented.xml"
    path.write_text(ORIENTED.format(compiler=compiler, o1=o1, o2=o2, o3=o3, o4=o4))
    arm = load_quietly(path)
    assert_dynamics_equal_mujocos(arm, path)


def test_a_compiler_after_the_bodies_still_sets_the_angle_unit(tmp_path):
    path = tmp_path / "late.xml"
    text = BASED.format(base='pos="0 0 1" euler="1.5707963 0 0.3"', extra="")
    path.write_text(text.replace('<compiler angle="radian"/>', "") + "")
    path.write_text(path.read_text().replace("</mujoco>", '<compiler angle="radian"/></mujoco>'))
    assert_dynamics_equal_mujocos(load_quietly(path), path)


def two_links(actuators, defaults="", joint1="", joint2=""):
    return f"""<mujoco><compiler angle="radian"/>{defaults}<worldbody>
  <body name="a" pos="0 0 0.5"><joint name="j1" axis="0 1 0" {joint1}/>
    <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>
    <body name="b" pos="0.4 0 0"><joint name="j2" axis="0 1 0" {joint2}/>
      <geom type="sphere" size="0.05" pos="0.3 0 0"/>
    </body>
  </body>
</worldbody><actuator>{actuators}</actuator></mujoco>"""


def mujoco_peak_force(model, qs=(0.0,), speeds=(0.0,), reach=1e3):
    """max |qfrc_actuator| per joint MuJoCo applies: every corner of the controls' (and the
    activations') ranges (+-reach where unlimited), at the positions qs and velocities speeds
    of both joints."""
    import itertools

    data = mujoco.MjData(model)
    corners = []
    for i in range(model.nu):
        lo, hi = model.actuator_ctrlrange[i] if model.actuator_ctrllimited[i] else (-reach, reach)
        corners.append((lo, hi))
    peak = np.zeros(model.nv)
    for ctrl in itertools.product(*corners):
        for q, qd in itertools.product(qs, speeds):
            data.qpos[:], data.qvel[:], data.ctrl[:] = q, qd, ctrl
            # a filtered activation follows the control from 0: its range's corners
            data.act[:] = [ctrl[i] for i in range(model.nu) if model.actuator_dyntype[i]]
            mujoco.mj_forward(model, data)
            peak = np.maximum(peak, np.abs(data.qfrc_actuator))
    return peak


#: Actuators whose force the file bounds: robodyn's effort is MuJoCo's largest force.
BOUNDED = {
    "general gains": '<general joint="j1" gainprm="50" ctrlrange="-1 1"/>'
    '<general joint="j2" gear="2" gainprm="10" ctrlrange="-1 0.5"/>',
    "servo with forcerange (menagerie)": (
        '<general class="servo" joint="j1" gainprm="4500" biasprm="0 -4500 -450"/>'
        '<general class="servo" joint="j2" gainprm="4500" biasprm="0 -4500 -450"'
        ' ctrlrange="-1.7 1.7" forcerange="-12 12"/>',
        '<default><default class="servo"><general dyntype="none" biastype="affine"'
        ' ctrlrange="-2.9 2.9" forcerange="-87 87"/></default></default>',
    ),
    "position default's forcerange on a motor": (
        '<motor class="c" joint="j1" gear="10"/><motor class="c" joint="j2"/>',
        '<default><default class="c"><motor ctrlrange="-1 1"/>'
        '<position forcerange="-0.3 0.3"/></default></default>',
    ),
    "the class's last shortcut wins": (
        '<motor class="c" joint="j1" gear="10"/><general class="c" joint="j2" gainprm="4"/>',
        '<default><motor ctrlrange="-3 3" gear="2"/><default class="c"><motor ctrlrange="-2 2"/>'
        '<general ctrlrange="-0.5 0.5"/></default></default>',
    ),
    "position servo with forcerange": '<position joint="j1" kp="100" forcerange="-7 7"'
    ' ctrlrange="-1 1"/><position joint="j2" kp="20" kv="3" forcerange="-2 5" gear="3"/>',
    "cylinder (filtered)": '<cylinder joint="j1" area="0.5" ctrlrange="0.2 1" timeconst="0.1"/>'
    '<cylinder joint="j2" diameter="0.2" bias="3 0 0" ctrlrange="-2 4"/>',
    "two on one joint, jointinparent": '<motor joint="j1" gear="10" ctrlrange="-1 1"/>'
    '<motor jointinparent="j1" gear="-5" ctrlrange="-1 0.2"/>'
    '<motor joint="j2" forcerange="-3 0.5" ctrlrange="-10 10"/>',
}


@pytest.mark.parametrize("case", list(BOUNDED))
def test_actuator_efforts_are_the_largest_forces_mujoco_applies(tmp_path, case):
    spec = BOUNDED[case]
    actuators, defaults = spec if isinstance(spec, tuple) else (spec, "")
    path = tmp_path / "act.xml"
    path.write_text(two_links(actuators, defaults))
    effort = rd.Limits.from_arm(load_quietly(path)).effort
    peak = mujoco_peak_force(mujoco_model(path), qs=(-2.0, 0.0, 2.0), speeds=(-3.0, 0.0, 3.0))
    assert (peak > 0).all()
    np.testing.assert_allclose(effort, peak, rtol=1e-12)


def test_an_actuators_joint_force_range_clamps_its_effort(tmp_path):
    path = tmp_path / "frc.xml"
    actuators = '<motor joint="j1" gear="30" ctrlrange="-1 1"/><motor joint="j2" gear="15"/>'
    path.write_text(
        two_links(actuators, joint1='actuatorfrcrange="-12 12"', joint2='actuatorfrcrange="-4 3"')
    )
    effort = rd.Limits.from_arm(load_quietly(path)).effort
    np.testing.assert_allclose(effort, mujoco_peak_force(mujoco_model(path)), rtol=1e-12)


@pytest.mark.parametrize(
    "actuators",
    [
        '<position joint="j1" kp="100" ctrlrange="-1 1"/>',  # kp (ctrl - q): no bound
        '<velocity joint="j1" kv="5" ctrlrange="-1 1"/>',  # kv (ctrl - qd)
        '<general joint="j1" gainprm="100" biastype="affine" biasprm="0 -100 -10"'
        ' ctrlrange="-1 1"/>',
        '<motor joint="j1" gear="30" ctrlrange="-1 1" ctrllimited="false"/>',
        '<motor joint="j1" ctrlrange="-1 1"/><position joint="j1" kp="3"/>',
    ],
)
def test_an_actuator_the_file_does_not_bound_leaves_its_joint_unlimited(tmp_path, actuators):
    path = tmp_path / "free.xml"
    path.write_text(two_links(actuators + '<motor joint="j2" ctrlrange="-1 1"/>'))
    effort = rd.Limits.from_arm(load_quietly(path)).effort
    model = mujoco_model(path)
    near = mujoco_peak_force(model, qs=(0.0,), speeds=(0.0,))
    far = mujoco_peak_force(model, qs=(-30.0, 30.0), speeds=(-30.0, 30.0), reach=1e4)
    assert far[0] > 2 * near[0]  # MuJoCo's force grows past any bound
    assert effort[0] == np.inf and effort[1] == far[1] == 1.0


#: Two links; {compiler} and {extra} (geoms of link a) set the masses MuJoCo compiles.
MASSES = """<mujoco><compiler angle="radian" {compiler}/><worldbody>
  <body name="base" pos="0 0 0.2"><geom type="box" size="0.1 0.1 0.05"/>
  <body name="a" pos="0 0 0.5"><joint name="j1" axis="0 1 0"/>
    <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>{extra}
    <body name="b" pos="0.4 0 0" {body}><joint name="j2" axis="0 1 0"/>
      <geom type="sphere" size="0.05" pos="0.3 0 0" group="2"/>
    </body>
  </body></body>
</worldbody></mujoco>"""


@pytest.mark.parametrize(
    "compiler, extra",
    [
        ('settotalmass="5"', ""),
        ('inertiagrouprange="0 3"', '<geom type="sphere" size="0.1" pos="0.4 0 0" group="4"/>'),
        (
            'inertiagrouprange="2 5" settotalmass="7"',
            '<geom type="box" size="0.1 0.1 0.1" group="4"/>',
        ),
    ],
)
def test_settotalmass_and_inertiagrouprange_are_mujocos(tmp_path, compiler, extra):
    path = tmp_path / "masses.xml"
    path.write_text(MASSES.format(compiler=compiler, extra=extra, body=""))
    arm = load_quietly(path)
    assert_dynamics_equal_mujocos(arm, path)  # the base's mass counts in the total


@pytest.mark.parametrize(
    "compiler, body, match",
    [
        ("", 'gravcomp="1"', "gravcomp=1: robodyn leaves out"),
        ('boundmass="0.5"', "", "boundmass.*robodyn leaves it out"),
        ('boundinertia="0.01"', "", "boundinertia.*robodyn leaves it out"),
    ],
)
def test_mass_options_robodyn_leaves_out_are_warned(tmp_path, compiler, body, match):
    path = tmp_path / "warned.xml"
    path.write_text(MASSES.format(compiler=compiler, extra="", body=body))
    mujoco_model(path)  # MuJoCo takes the file
    with pytest.warns(rd.RobodynWarning, match=match):
        rd.load(path)


@pytest.mark.parametrize(
    "joint1, actuators, what",
    [
        ('range="-1 1"', "", "joint 'j1' range"),
        ("", '<motor joint="j1" ctrlrange="-1 1"/>', "ctrlrange"),
        ("", '<motor name="m" joint="j1" forcerange="-1 1"/>', "actuator 'm' forcerange"),
        ('actuatorfrcrange="-1 1"', "", "actuatorfrcrange"),
    ],
)
def test_a_range_without_its_limited_flag_and_autolimits_off_is_refused_as_mujoco_does(
    tmp_path, joint1, actuators, what
):
    path = tmp_path / "nolimits.xml"
    text = two_links(actuators, joint1=joint1)
    path.write_text(text.replace('angle="radian"', 'angle="radian" autolimits="false"'))
    with pytest.raises(ValueError, match="limited"):
        mujoco_model(path)
    with pytest.raises(rd.URDFError, match=f"{what} is given without its limited flag"):
        rd.load(path)
    # limited given: MuJoCo and robodyn take it
    text = path.read_text()
    for attr, flag in (
        ("range", "limited"),
        ("ctrlrange", "ctrllimited"),
        ("forcerange", "forcelimited"),
        ("actuatorfrcrange", "actuatorfrclimited"),
    ):
        text = re.sub(rf'\b{attr}="', f'{flag}="true" {attr}="', text)
    path.write_text(text)
    mujoco_model(path)
    assert rd.load(path).n == 2


UNNAMED = """<mujoco><compiler angle="radian"/><worldbody>
  <body pos="0 0 0.5"><joint axis="0 1 0"/><joint axis="1 0 0"/>
    <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>
    <body pos="0.4 0 0"><joint axis="0 1 0"/><geom type="sphere" size="0.05" pos="0.3 0 0"/>
      <body name="body_2" pos="0.3 0 0"><joint name="body_1_joint1" axis="0 0 1"/>
        <geom type="box" size="0.1 0.02 0.02" pos="0.1 0 0"/>
      </body>
    </body>
  </body>
</worldbody></mujoco>"""


def test_unnamed_bodies_and_joints_get_unique_stable_names(tmp_path):
    path = tmp_path / "unnamed.xml"
    path.write_text(UNNAMED)
    arm = load_quietly(path)
    model = mujoco_model(path)
    assert arm.n == model.nv == 4
    names = arm.joint_names
    assert len(set(names)) == 4 and names[3] == "body_1_joint1"  # the file's name kept
    # body_<MuJoCo id>, <body>_joint<k>, a suffix where the file took the name
    assert names[:3] == ["body_1_joint0", "body_1_joint1_2", "body_2_2_joint0"]
    assert load_quietly(path).joint_names == names  # stable
    assert_dynamics_equal_mujocos(arm, path)  # the named bodies' and sites' poses
    data = mujoco.MjData(model)
    q = np.array([0.3, -0.2, 0.5, 0.1])
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    for k, frame in enumerate(("body_1", "body_2_2", "body_2"), start=1):
        np.testing.assert_allclose(arm.frame_pose(q, frame)[:3, 3], data.xpos[k], atol=1e-12)


def test_included_files_with_a_mujocoinclude_root(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "defaults.xml").write_text(
        '<mujocoinclude><default><default class="arm">'
        '<joint axis="0 1 0" damping="0.3" range="-1 1"/></default></default></mujocoinclude>'
    )
    (tmp_path / "parts" / "arm.xml").write_text(
        '<mujocoinclude><body name="a" pos="0 0 0.5" childclass="arm" euler="0.3 0 0">'
        '<joint name="j1"/><geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04"/>'
        '<body name="b" pos="0.4 0 0"><joint name="j2" damping="0.1"/>'
        '<geom type="sphere" size="0.05" pos="0.3 0 0"/></body></body></mujocoinclude>'
    )
    path = tmp_path / "main.xml"
    path.write_text(
        '<mujoco><compiler angle="radian"/><include file="parts/defaults.xml"/>'
        '<worldbody><include file="parts/arm.xml"/></worldbody></mujoco>'
    )
    arm = load_quietly(path)
    model = mujoco_model(path)
    np.testing.assert_allclose(arm.description.damping, model.dof_damping)
    np.testing.assert_allclose(rd.Limits.from_arm(arm).upper, model.jnt_range[:, 1])
    assert_dynamics_equal_mujocos(arm, path)


#: A joint of class "main" in a body whose childclass is "k"; {top} the top <default>.
MAIN = """<mujoco>{top}<worldbody>
  <body name="a" {childclass}><joint name="j1" class="main" axis="0 1 0"/>
    <joint name="j2" axis="1 0 0"/><geom type="sphere" size="0.05" pos="0.3 0 0"/>
  </body>
</worldbody></mujoco>"""


@pytest.mark.parametrize(
    "top, childclass",
    [
        ("", ""),
        ("<default/>", ""),
        (
            '<default><joint damping="0.2"/><default class="k"><joint damping="0.7"/></default>'
            "</default>",
            'childclass="k"',
        ),
        (
            '<default class="main"><joint damping="0.2"/><default class="k">'
            '<joint damping="0.7"/></default></default>',
            'childclass="k"',
        ),
    ],
)
def test_class_main_is_the_top_default(tmp_path, top, childclass):
    """class="main" names the top <default> (with or without its class attribute), even
    inside a body whose childclass says otherwise."""
    path = tmp_path / "main.xml"
    path.write_text(MAIN.format(top=top, childclass=childclass))
    arm = load_quietly(path)
    model = mujoco_model(path)
    np.testing.assert_allclose(arm.description.damping, model.dof_damping)
    assert_dynamics_equal_mujocos(arm, path)


def test_an_unknown_default_class_is_refused_as_mujoco_does(tmp_path):
    path = tmp_path / "nope.xml"
    path.write_text(MAIN.format(top="", childclass="").replace('class="main"', 'class="nope"'))
    with pytest.raises(ValueError, match="nope"):
        mujoco_model(path)
    with pytest.raises(rd.URDFError, match="'nope'> names no default class"):
        rd.load(path)


def test_a_frames_childclass_gives_its_geoms_and_sites_their_default_orientation(tmp_path):
    path = tmp_path / "framed_defaults.xml"
    path.write_text(
        '<mujoco><compiler angle="radian" eulerseq="XYZ"/><default><default class="g">'
        '<geom type="box" size="0.1 0.02 0.05" euler="0.3 0.2 0.1" pos="0.1 0 0"/>'
        '<site axisangle="1 2 0 0.4" pos="0 0.1 0"/></default></default><worldbody>'
        '<body name="a" pos="0 0 0.5"><joint name="j1" axis="0 1 0"/>'
        '<geom type="sphere" size="0.03"/>'
        '<frame pos="0.2 0 0" euler="0.1 0.5 0" childclass="g"><geom/><site name="s"/>'
        '<body name="b"><joint name="j2" axis="1 0 0"/><geom/><site name="t"/></body></frame>'
        '<site name="u" type="capsule" size="0.01" fromto="0 0 0 0.3 0.1 0.2"/>'
        "</body></worldbody></mujoco>"
    )
    assert_dynamics_equal_mujocos(load_quietly(path), path)


@pytest.mark.parametrize(
    ("compiler", "actuator", "match"),
    [
        ('settotalmass="heavy"', "", "settotalmass"),
        ('inertiagrouprange="0"', "", "inertiagrouprange"),
        ("", '<motor joint="j1" gear="ten"/>', "gear='ten'"),
        ("", '<general joint="j1" gainprm="1 x"/>', "gainprm='1 x'"),
    ],
)
def test_options_and_actuators_that_are_not_numbers_are_refused(
    tmp_path, compiler, actuator, match
):
    path = tmp_path / "bad.xml"
    text = two_links(actuator).replace('angle="radian"', f'angle="radian" {compiler}')
    path.write_text(text)
    with pytest.raises(ValueError):
        mujoco_model(path)
    with pytest.raises(rd.URDFError, match=match):
        rd.load(path)


@pytest.mark.parametrize(
    "compiler", ['assetdir="parts"', 'meshdir="parts"', 'assetdir="x" meshdir="parts"']
)
def test_meshes_are_found_in_the_compilers_asset_folders(tmp_path, compiler):
    """MuJoCo reads a mesh file in meshdir, else assetdir, relative to the model's file."""
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "tet.stl").write_bytes(tetrahedron_stl())
    path = tmp_path / "meshes.xml"
    path.write_text(
        ARM.replace('<compiler angle="degree"/>', f'<compiler angle="degree" {compiler}/>')
    )
    mujoco_model(path)  # MuJoCo finds the mesh
    arm = load_quietly(path)  # no "no geometry" warning
    assert str((tmp_path / "parts" / "tet.stl").resolve()) in arm.urdf


def test_a_mesh_geom_outside_the_inertia_groups_weighs_nothing(arm_file):
    """inertiagrouprange leaves a (collidable) mesh geom out of the inertia, as MuJoCo does."""
    text = ARM.replace(
        '<compiler angle="degree"/>', '<compiler angle="degree" inertiagrouprange="0 3"/>'
    )
    mesh = '<geom type="mesh" mesh="tet" group="4"/>'
    arm_file.write_text(
        text.replace(
            '<geom type="sphere" size="0.04" mass="0.5"/>',
            '<geom type="sphere" size="0.04" mass="0.5"/>' + mesh,
        )
    )
    assert_dynamics_equal_mujocos(load_quietly(arm_file), arm_file)
    arm_file.write_text(
        ARM.replace(
            '<geom type="sphere" size="0.04" mass="0.5"/>',
            '<geom type="sphere" size="0.04" mass="0.5"/>' + mesh,
        )
    )
    with pytest.raises(rd.URDFError, match="inertia from a mesh geom"):
        rd.load(arm_file)  # in the inertia groups: Pinocchio would weigh it otherwise
