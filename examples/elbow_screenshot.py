"""Write docs/elbow.png: the elbow arm's computed-torque motion as the browser tests draw it."""

from pathlib import Path

import robodyn as rd
from robodyn.viz.browser import screenshot
from robodyn.viz.viewer import Viewer

arm = rd.load("elbow")
reference = rd.trajectory.quintic([0.0, 0.0], [1.2, -1.0], 1.5)
controller = rd.control.ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)
traj = rd.simulate(arm, [0.0, 0.0], [0.0, 0.0], 2.0, controller=controller)
docs = Path(__file__).resolve().parent.parent / "docs"
page = Viewer(arm, live=False).save_html(docs / "elbow.html", traj, trail=True)
print(f"wrote {screenshot(page, docs / 'elbow.png', virtual_time_ms=900)}")
page.unlink()
