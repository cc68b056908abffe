"""An arm's dynamics as CasADi expressions: the recursive Newton-Euler algorithm (inverse
dynamics, V, G and M as its Jacobian in qdd) and the articulated-body algorithm (forward
dynamics in O(n), no M qdd = b solved symbolically), written from the arm's Pinocchio model,
the one robodyn builds from the arm's description (joint placements and axes, inertias with
the payloads merged, locked joints reduced, armature, damping, Coulomb friction, gravity).

Conventions are Pinocchio's: each joint's frame, spatial motions (v, w) and forces (f, n),
linear part first; q is robodyn's (a continuous joint's angle, not its cos and sin).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robodyn.urdf_writer import ALIGNED, UNALIGNED


@dataclass(frozen=True)
class Joint:
    """One joint of the tree, as the expressions need it.

    Attributes:
        parent: the index of its parent joint (-1: the world).
        kind: "revolute" or "prismatic".
        axis: its unit axis in its own frame, shape (3,).
        rotation, translation: its placement in its parent's frame at q = 0.
        mass, lever, inertia: its body's mass [kg], center of mass in its frame [m] and
            rotational inertia about the center of mass [kg m^2].
    """

    parent: int
    kind: str
    axis: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    mass: float
    lever: np.ndarray
    inertia: np.ndarray


def tree(model: Any) -> list[Joint]:
    """The joints of a Pinocchio model of 1-dof joints, in its order.

    Raises:
        ValueError: a joint of another kind (a composite or a free joint).
    """
    joints = []
    for j in range(1, model.njoints):
        short = model.joints[j].shortname()
        if short in ALIGNED:
            kind, axis = ALIGNED[short]
            direction = np.array(axis)
        elif short in UNALIGNED:
            kind, direction = UNALIGNED[short], np.array(model.joints[j].extract().axis)
        else:
            raise ValueError(f"a {short.removeprefix('JointModel')} joint is not 1-dof")
        kind = "prismatic" if kind == "prismatic" else "revolute"  # a continuous one turns
        placement, body = model.jointPlacements[j], model.inertias[j]
        joints.append(
            Joint(
                parent=int(model.parents[j]) - 1,
                kind=kind,
                axis=direction / np.linalg.norm(direction),
                rotation=np.array(placement.rotation),
                translation=np.array(placement.translation),
                mass=float(body.mass),
                lever=np.array(body.lever),
                inertia=np.array(body.inertia),
            )
        )
    return joints


class Spatial:
    """Spatial algebra on CasADi 3-vectors (``ca`` is the casadi module)."""

    def __init__(self, ca: Any) -> None:
        self.ca = ca

    def cross(self, a: Any, b: Any) -> Any:
        return self.ca.cross(a, b)

    def place(self, joint: Joint, q: Any) -> tuple[Any, Any]:
        """(R, p): the joint's frame in its parent's at q."""
        ca = self.ca
        R0, p0 = ca.DM(joint.rotation), ca.DM(joint.translation)
        a = ca.DM(joint.axis)
        if joint.kind == "prismatic":
            return R0, p0 + ca.mtimes(R0, a * q)
        K = ca.skew(a)
        R = ca.DM.eye(3) + ca.sin(q) * K + (1 - ca.cos(q)) * ca.mtimes(K, K)
        return ca.mtimes(R0, R), p0

    def motion_in_child(self, R: Any, p: Any, v: Any, w: Any) -> tuple[Any, Any]:
        """A parent's motion (v, w) seen in the child frame placed at (R, p)."""
        ca = self.ca
        return ca.mtimes(R.T, v - self.cross(p, w)), ca.mtimes(R.T, w)

    def force_in_parent(self, R: Any, p: Any, f: Any, n: Any) -> tuple[Any, Any]:
        """A child's force (f, n) in its parent's frame."""
        ca = self.ca
        Rf = ca.mtimes(R, f)
        return Rf, ca.mtimes(R, n) + self.cross(p, Rf)

    def subspace(self, joint: Joint) -> tuple[Any, Any]:
        """The joint's motion subspace S as (linear, angular) parts."""
        ca = self.ca
        a, zero = ca.DM(joint.axis), ca.DM.zeros(3)
        return (a, zero) if joint.kind == "prismatic" else (zero, a)

    def momentum(self, joint: Joint, v: Any, w: Any) -> tuple[Any, Any]:
        """The spatial inertia times the motion (v, w): (m (v - c x w), I_c w + c x that)."""
        ca = self.ca
        c = ca.DM(joint.lever)
        f = joint.mass * (v - self.cross(c, w))
        return f, ca.mtimes(ca.DM(joint.inertia), w) + self.cross(c, f)

    def inertia_matrix(self, joint: Joint) -> Any:
        """The 6x6 spatial inertia (linear first)."""
        ca = self.ca
        m, C = joint.mass, ca.skew(ca.DM(joint.lever))
        top = ca.horzcat(m * ca.DM.eye(3), -m * C)
        bottom = ca.horzcat(m * C, ca.DM(joint.inertia) - m * ca.mtimes(C, C))
        return ca.vertcat(top, bottom)

    def motion_matrix_in_child(self, R: Any, p: Any) -> Any:
        """The 6x6 map of a parent's motion into the child frame placed at (R, p)."""
        ca = self.ca
        Rt = R.T
        top = ca.horzcat(Rt, -ca.mtimes(Rt, ca.skew(p)))
        bottom = ca.horzcat(ca.SX.zeros(3, 3), Rt)
        return ca.vertcat(top, bottom)


def rnea(ca: Any, joints: list[Joint], q: Any, qd: Any, qdd: Any, gravity: np.ndarray) -> Any:
    """The rigid-body torques M_rigid qdd + C qd + G of Newton-Euler (no armature, no
    friction), an (n, 1) expression; gravity: the world's gravity vector (3,)."""
    s = Spatial(ca)
    n = len(joints)
    frames: list[Any] = []
    velocities: list[Any] = []
    forces: list[Any] = []
    base_v, base_w = ca.DM.zeros(3), ca.DM.zeros(3)
    base_a, base_alpha = ca.DM(-np.asarray(gravity, dtype=float)), ca.DM.zeros(3)
    accelerations: list[Any] = []
    for i, joint in enumerate(joints):
        R, p = s.place(joint, q[i])
        frames.append((R, p))
        pv, pw = (base_v, base_w) if joint.parent < 0 else velocities[joint.parent]
        pa, palpha = (base_a, base_alpha) if joint.parent < 0 else accelerations[joint.parent]
        Sv, Sw = s.subspace(joint)
        v, w = s.motion_in_child(R, p, pv, pw)
        v, w = v + Sv * qd[i], w + Sw * qd[i]
        a, alpha = s.motion_in_child(R, p, pa, palpha)
        jv, jw = Sv * qd[i], Sw * qd[i]
        # + S qdd + v x (S qd)
        a = a + Sv * qdd[i] + s.cross(w, jv) + s.cross(v, jw)
        alpha = alpha + Sw * qdd[i] + s.cross(w, jw)
        velocities.append((v, w))
        accelerations.append((a, alpha))
        hf, hn = s.momentum(joint, v, w)
        af, an = s.momentum(joint, a, alpha)
        forces.append([af + s.cross(w, hf), an + s.cross(w, hn) + s.cross(v, hf)])
    tau: list[Any] = [None] * n
    for i in range(n - 1, -1, -1):
        joint = joints[i]
        Sv, Sw = s.subspace(joint)
        f, m = forces[i]
        tau[i] = ca.dot(Sv, f) + ca.dot(Sw, m)
        if joint.parent >= 0:
            R, p = frames[i]
            pf, pn = s.force_in_parent(R, p, f, m)
            forces[joint.parent][0] = forces[joint.parent][0] + pf
            forces[joint.parent][1] = forces[joint.parent][1] + pn
    return ca.vertcat(*tau)


def aba(
    ca: Any,
    joints: list[Joint],
    q: Any,
    qd: Any,
    tau: Any,
    gravity: np.ndarray,
    armature: np.ndarray,
) -> Any:
    """qdd of M qdd = tau - C qd - G by the articulated-body algorithm, (n, 1); tau: the
    torques the rigid bodies feel (friction already taken out); armature on M's diagonal."""
    s = Spatial(ca)
    n = len(joints)
    X: list[Any] = []
    S: list[Any] = []
    v6: list[Any] = []
    c6: list[Any] = []
    IA: list[Any] = []
    pA: list[Any] = []
    for i, joint in enumerate(joints):
        R, p = s.place(joint, q[i])
        Xi = s.motion_matrix_in_child(R, p)
        Sv, Sw = s.subspace(joint)
        Si = ca.vertcat(Sv, Sw)
        parent_v = ca.SX.zeros(6) if joint.parent < 0 else v6[joint.parent]
        vi = ca.mtimes(Xi, parent_v) + Si * qd[i]
        v, w = vi[:3], vi[3:]
        jv, jw = Sv * qd[i], Sw * qd[i]
        ci = ca.vertcat(s.cross(w, jv) + s.cross(v, jw), s.cross(w, jw))
        hf, hn = s.momentum(joint, v, w)
        X.append(Xi)
        S.append(Si)
        v6.append(vi)
        c6.append(ci)
        IA.append(s.inertia_matrix(joint))
        pA.append(ca.vertcat(s.cross(w, hf), s.cross(w, hn) + s.cross(v, hf)))
    U: list[Any] = [None] * n
    D: list[Any] = [None] * n
    u: list[Any] = [None] * n
    for i in range(n - 1, -1, -1):
        U[i] = ca.mtimes(IA[i], S[i])
        D[i] = ca.dot(S[i], U[i]) + float(armature[i])
        u[i] = tau[i] - ca.dot(S[i], pA[i])
        parent = joints[i].parent
        if parent >= 0:
            Ia = IA[i] - ca.mtimes(U[i], U[i].T) / D[i]
            pa = pA[i] + ca.mtimes(Ia, c6[i]) + U[i] * u[i] / D[i]
            IA[parent] = IA[parent] + ca.mtimes(X[i].T, ca.mtimes(Ia, X[i]))
            pA[parent] = pA[parent] + ca.mtimes(X[i].T, pa)
    a6: list[Any] = [None] * n
    qdd: list[Any] = [None] * n
    base = ca.vertcat(ca.DM(-np.asarray(gravity, dtype=float)), ca.DM.zeros(3))
    for i, joint in enumerate(joints):
        parent_a = base if joint.parent < 0 else a6[joint.parent]
        a_prime = ca.mtimes(X[i], parent_a) + c6[i]
        qdd[i] = (u[i] - ca.dot(U[i], a_prime)) / D[i]
        a6[i] = a_prime + S[i] * qdd[i]
    return ca.vertcat(*qdd)
