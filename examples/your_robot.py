"""Your own robot, end to end (docs/your_robot.md): panda's URDF copied out of its package, its
meshes in a package of your own, the viewer; a MuJoCo model's joint dynamics; the <mimic>
fingers locked; the URDF's limits; PID gains chosen per joint (one flat gain warns and
chatters); a batch of payloads; figures.

    python examples/your_robot.py [FOLDER]

writes your_robot.html, your_robot_pid.png and your_robot_payloads.png to FOLDER (default: the
current folder); the package copy lives in a temporary folder."""

import shutil
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

import robodyn as rd

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path.cwd()
out.mkdir(parents=True, exist_ok=True)
work = Path(tempfile.mkdtemp(prefix="your_robot_"))

# 1. your URDF and your package: ws/src/my_panda/meshes, the URDF outside it
shipped = rd.urdf.example_robot_path("panda")  # example-robot-data's panda.urdf
shutil.copytree(shipped.parent.parent / "meshes", work / "ws" / "src" / "my_panda" / "meshes")
urdf = work / "panda.urdf"
old = "package://example-robot-data/robots/panda_description/"
urdf.write_text(shipped.read_text().replace(old, "package://my_panda/"))

fingers = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}  # [m], fixed
with warnings.catch_warnings():
    warnings.simplefilter("ignore", rd.RobodynWarning)  # the <mimic> fingers: locked here
    full = rd.load(urdf, package_dirs=[work / "ws" / "src"])
    lost = rd.load(urdf)  # no package_dirs: my_panda is in no folder searched
arm = full.locked(fingers)  # 7 joints; rd.load(urdf, ..., locked=fingers) is the same
try:
    rd.Viewer(lost, live=False)
except rd.RobodynError as err:  # robodyn.errors.PackageNotFoundError
    print(f"without package_dirs: package {err.package!r} in none of {len(err.folders)} folders")

# 2. a MuJoCo model: its joint ranges, armature, damping, friction loss and motor limits
(work / "two_link.xml").write_text("""\
<mujoco model="two_link">
  <compiler angle="radian" autolimits="true"/>
  <default>
    <joint type="hinge" axis="0 1 0" armature="0.01" damping="0.5" frictionloss="0.2"/>
  </default>
  <worldbody>
    <body name="upper" pos="0 0 0.5">
      <joint name="shoulder" range="-2 2"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.04" mass="2"/>
      <body name="fore" pos="0.4 0 0">
        <joint name="elbow" range="-2.5 2.5"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="shoulder" ctrlrange="-1 1" gear="30"/>
    <motor joint="elbow" ctrlrange="-1 1" gear="15"/>
  </actuator>
</mujoco>
""")
mjcf = rd.load(work / "two_link.xml")
bare = mjcf.with_joint_dynamics(armature=[0.0, 0.0])
print(
    f"MJCF {mjcf.name}: armature on M's diagonal "
    f"{np.diag(mjcf.M([0.3, -0.7]) - bare.M([0.3, -0.7]))}, "
    f"F(qd = [1, -1]) = {mjcf.F([1.0, -1.0])}, effort {rd.Limits.from_arm(mjcf).effort}"
)

# 3. the locked arm is the full arm's block with the fingers at 0.02 m
q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # rad
q1 = q0 + np.array([0.3, 0.2, -0.2, 0.3, 0.2, -0.2, 0.3])
gap = np.abs(arm.M(q0) - full.M(np.r_[q0, 0.02, 0.02])[:7, :7]).max()
print(f"locked: {full.n} -> {arm.n} joints, |M - full block| = {gap:.1e}")

# 4. the URDF's limits: position stops, effort clipped, velocity only reported
limits = rd.Limits.from_arm(arm)
move = rd.trajectory.quintic(q0, q1, 1.0)  # 1 s from q0 to q1, then held
period, duration = 1e-3, 1.5  # s

# 5. one flat gain set for every joint: the light wrist's sampled loop is unstable
flat = rd.control.PID(arm, move, 1200.0, 8000.0, 60.0, period=period)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always", rd.RobodynWarning)
    chatter = rd.simulate(arm, q0, np.zeros(7), duration, controller=flat, limits=limits)
unstable = [str(w.message) for w in caught if "is unstable on this arm" in str(w.message)]
wrist = chatter.tau[chatter.t > 1.0, 6]
print(f"flat gains warned: {len(unstable)}, naming panda_joint7: {'panda_joint7' in unstable[0]}")
print(
    f"flat gains: panda_joint7 torque from {wrist.min():g} to {wrist.max():g} N m "
    f"(effort {limits.effort[6]:g}) after t = 1 s"
)

# per joint: scaled by diag M(q0), (s + 20)^3 on every joint (as robodyn simulate scales)
inertia = np.diag(arm.M(q0))  # kg m^2
law = rd.control.PID(arm, move, 1200 * inertia, 8000 * inertia, 60 * inertia, period=period)
traj = rd.simulate(arm, q0, np.zeros(7), duration, controller=law, limits=limits)
error = np.abs(np.array([move(t)[0] for t in traj.t]) - traj.q).max()
print(f"scaled gains: largest tracking error {error:.4f} rad")
print(f"scaled gains: final error {np.abs(q1 - traj.q[-1]).max():.2e} rad")
print(f"scaled gains: peak |qd| / velocity limit {(np.abs(traj.qd) / limits.velocity).max():.3f}")
print(f"scaled gains: saturated samples {(traj.tau != traj.tau_command).any(axis=1).mean():.1%}")

# 6. a batch of variants: the same law on the arm carrying 0 to 3 kg at its tool
masses = np.linspace(0.0, 3.0, 7)  # kg
B = len(masses)
batch = rd.simulate_batch(
    [arm.with_payload(m) for m in masses],
    np.tile(q0, (B, 1)),
    np.zeros((B, 7)),
    duration,
    controller=law,
    limits=limits,
)
print(f"batch row 0 against the single run: {np.abs(batch.q[0] - traj.q).max():.1e} rad")
desired = np.array([move(t)[0] for t in batch.t])  # (N, 7)
for m, q in zip(masses, batch.q):
    print(f"payload {m:.1f} kg: largest tracking error {np.abs(desired - q).max():.4f} rad")

# figures and the page
fig = traj.plot(out / "your_robot_pid.png", reference=move)  # a matplotlib Figure
batch.plot(out / "your_robot_payloads.png")
rd.Viewer(arm, live=False).save_html(out / "your_robot.html", traj)  # your meshes, embedded
print(f"figure of {len(fig.axes)} panels; wrote your_robot_pid.png, your_robot_payloads.png")
print(f"wrote your_robot.html ({(out / 'your_robot.html').stat().st_size / 1e6:.0f} MB)")
shutil.rmtree(work)
