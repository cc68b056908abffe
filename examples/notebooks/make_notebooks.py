"""Write the example notebooks (outputs stripped: the tests execute them and figures come
from the run). Run: python examples/notebooks/make_notebooks.py"""

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

NOTEBOOKS = {
    "book_examples.ipynb": [
        new_markdown_cell(
            "# The book's examples, derived and checked\n\n"
            "Examples 2.2-1 (polar) and 2.2-2 (elbow) and Exercise 2.2-3 (cylindrical) of Lewis, "
            "Dawson & Abdallah: derived from their energies, compared with their printed forms "
            "(the errata), with the URDF models robodyn simulates, and with the properties of "
            "Table 2.3-1.\n\n"
            'Needs sympy and matplotlib: `pip install "robodyn[symbolic,viz]"`.'
        ),
        new_code_cell(
            "import numpy as np\nimport matplotlib.pyplot as plt\nimport sympy as sp\n"
            "import robodyn as rd\nfrom robodyn.symbolic import textbook, substitute, derive, errata\n"
        ),
        new_code_cell("book = textbook('elbow')\nbook.M"),
        new_code_cell("book.V.T, book.G.T"),
        new_code_cell("for e in errata():\n    print(e)"),
        new_code_cell(
            "urdf = derive(rd.arms.elbow())\nnumbers = substitute(book, m1=1, m2=1, a1=1, a2=1, g=9.81)\n"
            "difference = (numbers.M - urdf.M).applyfunc(sp.simplify)\n"
            "assert difference == sp.zeros(2, 2)\ndifference"
        ),
        new_code_cell(
            "report = rd.check_properties(rd.load('elbow'), samples=200)\nassert report.ok\nprint(report)"
        ),
        new_code_cell(
            "arm = rd.load('elbow')\ntheta2 = np.linspace(-np.pi, np.pi, 200)\n"
            "eig = np.array([np.linalg.eigvalsh(arm.M([0.0, t])) for t in theta2])\n"
            "plt.plot(theta2, eig)\nplt.xlabel('theta2 [rad]')\nplt.ylabel('eigenvalues of M [kg m^2]')\n"
            "plt.title('m1 I <= M(q) <= m2 I (Table 2.3-1)')\nplt.show()"
        ),
    ],
    "elbow_adaptive.ipynb": [
        new_markdown_cell(
            "# The elbow with an unknown payload: computed torque and Slotine-Li\n\n"
            "The elbow carries a 1 kg payload at its tool that the model does not know: "
            "`arm.with_payload(1.0)` is the true arm, `rd.load('elbow')` the model both controllers "
            "are built on. They track q_d(t) = (sin t, cos t) rad for 10 s. Computed torque "
            "(Kp = 100, Kv = 20) on the wrong model cancels the wrong dynamics and keeps a steady "
            "error; Slotine-Li (`rd.control.SlotineLi`: Lambda = 10, Kd = 20 diag M(q(0)), "
            "Gamma = 10) adapts its estimate, theta_hat' = -Gamma Y^T s, and tracks. Its Lyapunov "
            "function V = 1/2 s^T M s + 1/2 theta_tilde^T Gamma^-1 theta_tilde (with the true "
            "parameters) does not increase along the run; the estimate stays bounded but need not "
            "reach the true parameters (the estimated payload mass shows it).\n\n"
            'Needs matplotlib and meshcat: `pip install "robodyn[viz]"`.'
        ),
        new_code_cell(
            "import numpy as np\nimport matplotlib.pyplot as plt\nimport robodyn as rd\n\n"
            "arm = rd.load('elbow')  # the model\ntrue_arm = arm.with_payload(1.0)  # what is simulated\n"
            "# q_d(t) = (sin t, cos t): center 0, amplitude 1 rad, 1 rad/s, phases 0 and pi/2\n"
            "reference = rd.trajectory.sinusoid([0.0, 0.0], 1.0, 1 / (2 * np.pi), [0.0, np.pi / 2])\n"
            "q0, qd0, _ = reference(0.0)\n\n"
            "computed_torque = rd.control.ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)\n"
            "law = rd.control.SlotineLi(arm, reference, Lambda=10.0, Kd=20.0 * np.diag(arm.M(q0)), "
            "Gamma=10.0)\n"
            "fixed = rd.simulate(true_arm, q0, qd0, 10.0, controller=computed_torque)\n"
            "traj = rd.simulate(true_arm, q0, qd0, 10.0, controller=law)"
        ),
        new_code_cell(
            "def tracking_error(run):\n"
            '    """||q - q_d|| [rad] at every sample, shape (N,)."""\n'
            "    return np.array([np.linalg.norm(q - reference(t)[0]) for t, q in zip(run.t, run.q)])\n\n"
            "e_fixed, e_adaptive = tracking_error(fixed), tracking_error(traj)\n"
            "last = traj.t >= traj.t[-1] - 1.0  # the last second\n"
            "final_fixed, final_adaptive = e_fixed[last].max(), e_adaptive[last].max()\n"
            "print(f'largest error over the last second: computed torque {final_fixed:.2e} rad, '\n"
            "      f'Slotine-Li {final_adaptive:.2e} rad')\n"
            "assert final_adaptive < 2e-3 and 10 * final_adaptive < final_fixed"
        ),
        new_code_cell(
            "theta = true_arm.parameters()\n"
            "V = np.array([law.lyapunov(t, q, qd, z, parameters=theta)\n"
            "              for t, q, qd, z in zip(traj.t, traj.q, traj.qd, traj.controller_state)])\n"
            "rise = np.diff(V).max()\nmass = law.payload_mass(traj.controller_state)\n"
            "print(f'V from {V[0]:.4f} to {V[-1]:.4f}, largest increase between samples {rise:.1e}')\n"
            "print(f'estimated payload {mass[-1]:.3f} kg (true 1 kg)')\n"
            "assert rise <= 1e-6 * V[0]"
        ),
        new_code_cell(
            "fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 8))\n"
            "axes[0].semilogy(fixed.t[1:], e_fixed[1:], label='computed torque')\n"
            "axes[0].semilogy(traj.t[1:], e_adaptive[1:], label='Slotine-Li')\n"
            "axes[0].set_ylabel('||q - q_d|| [rad]')\naxes[0].legend()\n"
            "axes[1].plot(traj.t, mass, label='estimate')\n"
            "axes[1].axhline(1.0, color='k', linestyle='--', label='true')\n"
            "axes[1].set_ylabel('payload [kg]')\naxes[1].legend()\n"
            "axes[2].plot(traj.t, V)\naxes[2].set_ylabel('V [J]')\naxes[2].set_xlabel('t [s]')\n"
            "plt.show()"
        ),
        new_code_cell(
            "viewer = rd.Viewer(true_arm, live=False)\nviewer.draw_trail(traj)\nviewer.animate(traj)"
        ),
    ],
    "elbow_computed_torque.ipynb": [
        new_markdown_cell(
            "# The elbow arm under computed torque\n\nA quintic from (0, 0) to (1, -0.75) rad, "
            "tracked by computed torque (Kp = 100, Kv = 20), plotted and shown in Meshcat inline.\n\n"
            'Needs matplotlib and meshcat: `pip install "robodyn[viz]"`.'
        ),
        new_code_cell(
            "import numpy as np\nimport matplotlib.pyplot as plt\nimport robodyn as rd\n\n"
            "arm = rd.load('elbow')\nreference = rd.trajectory.quintic([0, 0], [1.0, -0.75], 1.5)\n"
            "controller = rd.control.ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)\n"
            "traj = rd.simulate(arm, [0, 0], [0, 0], 2.0, controller=controller)\n"
            "error = max(np.abs(q - reference(t)[0]).max() for t, q in zip(traj.t, traj.q))\n"
            "assert error < 1e-9\nprint(f'largest tracking error {error:.2e} rad')"
        ),
        new_code_cell(
            "fig, (a, b) = plt.subplots(2, 1, sharex=True)\na.plot(traj.t, traj.q)\na.set_ylabel('q [rad]')\n"
            "b.plot(traj.t, traj.tau)\nb.set_ylabel('tau [N m]')\nb.set_xlabel('t [s]')\nplt.show()"
        ),
        new_code_cell(
            "viewer = rd.Viewer(arm, live=False)\nviewer.draw_trail(traj)\nviewer.animate(traj)"
        ),
    ],
    "elbow_motors.ipynb": [
        new_markdown_cell(
            "# The elbow on two DC motors\n\nThe book's section 2.6: the motors' electrics with "
            "inductance, driven by computed torque through a current loop; voltages and currents "
            "plotted, and the energy balance checked.\n\n"
            'Needs matplotlib: `pip install "robodyn[viz]"`.'
        ),
        new_code_cell(
            "import numpy as np\nimport matplotlib.pyplot as plt\nimport robodyn as rd\n"
            "from robodyn.actuators import DCMotor\n\n"
            "motor = DCMotor(Km=0.05, Kb=0.05, R=1.0, L=2e-3, Jm=1e-4, Bm=1e-5, gear=50)\n"
            "plant = rd.actuated(rd.load('elbow'), [motor, motor])\n"
            "reference = rd.trajectory.quintic([0, 0], [1.0, -0.75], 1.5)\n"
            "law = rd.control.CurrentLoop(plant, rd.control.ComputedTorque(plant, reference, 100, 20), gain=20)\n"
            "traj = rd.simulate(plant, [0, 0], [0, 0], 2.0, dt=1e-4, controller=law,\n"
            "                   actuator_state0=plant.holding([0, 0])[0])\n"
            "error = max(np.abs(q - reference(t)[0]).max() for t, q in zip(traj.t, traj.q))\n"
            "assert error < 1e-4\nprint(f'largest tracking error {error:.2e} rad')"
        ),
        new_code_cell(
            "fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 7))\naxes[0].plot(traj.t, traj.q)\n"
            "axes[0].set_ylabel('q [rad]')\naxes[1].plot(traj.t, traj.u)\naxes[1].set_ylabel('v [V]')\n"
            "axes[2].plot(traj.t, traj.actuator_state)\naxes[2].set_ylabel('i [A]')\naxes[2].set_xlabel('t [s]')\n"
            "plt.show()"
        ),
        new_code_cell(
            "X = np.hstack([traj.q, traj.qd, traj.actuator_state])\n"
            "power = np.array([plant.power(x, u) for x, u in zip(X, traj.u)])\n"
            "delivered, lost = (np.trapezoid(power[:, k], traj.t) for k in (0, 1))\n"
            "stored = plant.energy(X[-1]) - plant.energy(X[0])\n"
            "print(f'supplied {delivered:.4f} J = stored {stored:.4f} J + lost {lost:.4f} J')\n"
            "assert abs(delivered - stored - lost) < 1e-3 * abs(delivered)"
        ),
    ],
}


def _keep_ids(cells: list, path: Path) -> None:
    """Give the cells the ids of the stored notebook's cells at the same places (nbformat draws
    random ones), so that regenerating an unchanged notebook rewrites it unchanged."""
    if path.exists():
        for cell, old in zip(cells, nbformat.read(path, as_version=4).cells):
            cell["id"] = old["id"]


if __name__ == "__main__":
    for name, cells in NOTEBOOKS.items():
        _keep_ids(cells, HERE / name)
        notebook = new_notebook(cells=cells)
        notebook.metadata["kernelspec"] = {
            "name": "python3",
            "display_name": "Python 3",
            "language": "python",
        }
        nbformat.write(notebook, HERE / name)
        print(f"wrote {HERE / name}")
