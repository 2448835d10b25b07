"""Inverse kinematics of an end-effector position (docs/model.md section 4).

- :func:`closed_form_geometry` and :func:`closed_form_ik`: the closed form of the
  paper's 3-link arm (docs/model.md section 1), both elbow branches;
- :class:`PositionIK`: for any robot, the frame Jacobian, damped Newton on
  ``FK(q) = p``, the continuation predictor, and the joint rates (4a-b)::

      v_d = J^-1 p_d'                  (4a)
      a_d = J^-1 (p_d'' - J' v_d)      (4b)

  with ``J`` the linear rows of Pinocchio's frame Jacobian (LOCAL_WORLD_ALIGNED),
  ``J' v`` its bias acceleration, and ``J^+`` (minimum norm) in place of
  ``J^-1`` when ``nv > 3``.

Configurations live on Pinocchio's configuration manifold: ``q`` has ``nq``
entries (a continuous joint is a ``(cos, sin)`` pair), steps and rates have
``nv`` and are applied with ``pinocchio.integrate``, so continuous joints are
handled exactly; on revolute joints ``integrate(q, dq)`` is ``q + dq``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["closed_form_geometry", "closed_form_ik", "align_2pi", "PositionIK"]

_LWA = pin.LOCAL_WORLD_ALIGNED


# -- the 3-link arm in closed form ----------------------------------------------------------

def closed_form_geometry(model: pin.Model, ee_frame_id: int, tol: float = 1e-12):
    """Dimensions ``(H, L2, L3)`` (m) if the arm has the structure of docs/model.md section 1, else None.

    The structure: joint 1 about base z on the z axis; joint 2 about y at height
    ``H`` above the base origin, frames aligned; joint 3 about y at ``(L2, 0, 0)``
    in joint 2's frame; the end effector at ``(L3, 0, 0)`` in joint 3's frame.
    Then, with ``rho`` the horizontal distance of the tip from the z axis::

        rho = L2 cos q2 + L3 cos(q2 + q3),   z = H - L2 sin q2 - L3 sin(q2 + q3),
        q1  = atan2(y, x).
    """
    if model.njoints != 4 or model.nq != 3:
        return None
    if [model.joints[j].shortname() for j in (1, 2, 3)] != ["JointModelRZ", "JointModelRY", "JointModelRY"]:
        return None
    if list(model.parents[1:4]) != [0, 1, 2]:
        return None
    P = [model.jointPlacements[j] for j in (1, 2, 3)]
    if any(np.abs(M.rotation - np.eye(3)).max() > tol for M in P):
        return None
    t1, t2, t3 = (np.asarray(M.translation) for M in P)
    f = model.frames[ee_frame_id]
    te = np.asarray(f.placement.translation)
    if f.parentJoint != 3:
        return None
    if np.abs(t1[:2]).max() > tol or np.abs(t2[:2]).max() > tol:
        return None
    if np.abs(t3[1:]).max() > tol or t3[0] <= tol or np.abs(te[1:]).max() > tol or te[0] <= tol:
        return None
    return float(t1[2] + t2[2]), float(t3[0]), float(te[0])


def closed_form_ik(P: np.ndarray, H: float, L2: float, L3: float, sign: float):
    """Closed-form position IK of the 3-link arm, vectorized.

    Parameters
    ----------
    P : ndarray (N, 3)
        Tip positions (m).
    H, L2, L3 : float
        The dimensions of :func:`closed_form_geometry` (m).
    sign : float
        +1 for elbow up (``q3`` in (0, pi)), -1 for elbow down.

    Returns
    -------
    Q : ndarray (N, 3)
        Joint angles (rad), atan2 ranges (not unwrapped).
    d : ndarray (N,)
        Distance of each point from joint 2 in the arm's vertical plane (m).
    """
    x, y, z = P[:, 0], P[:, 1], P[:, 2]
    rho = np.hypot(x, y)
    h = H - z                                   # depth below the shoulder
    d2 = rho**2 + h**2
    c3 = (d2 - L2**2 - L3**2) / (2.0 * L2 * L3)
    s3 = sign * np.sqrt(np.clip(1.0 - c3**2, 0.0, None))
    q3 = np.arctan2(s3, c3)
    q2 = np.arctan2(h, rho) - np.arctan2(L3 * s3, L2 + L3 * c3)
    q1 = np.arctan2(y, x)
    return np.column_stack([q1, q2, q3]), np.sqrt(d2)


def align_2pi(Q: np.ndarray, Q_ref: np.ndarray) -> np.ndarray:
    """Shift each angle of ``Q`` by a multiple of 2 pi to lie nearest ``Q_ref`` (same shape)."""
    return Q - 2.0 * np.pi * np.round((Q - Q_ref) / (2.0 * np.pi))


# -- any robot --------------------------------------------------------------------------------

class PositionIK:
    """Kinematics of one frame's position for any robot: Jacobian, damped Newton, rates (4a-b).

    Parameters
    ----------
    model : pinocchio.Model
        Used read-only; the object keeps its own ``Data``.
    frame_id : int
        The end-effector frame.
    tol : float
        Position tolerance of :meth:`newton` (m).

    Attributes
    ----------
    nq, nv : int
        Configuration and velocity sizes.
    """

    def __init__(self, model: pin.Model, frame_id: int, tol: float = 1e-12):
        self.model = model
        self.data = model.createData()
        self.frame_id = int(frame_id)
        self.tol = float(tol)
        self.nq, self.nv = int(model.nq), int(model.nv)

    def jacobian(self, q) -> np.ndarray:
        """Linear rows of the frame Jacobian (3, nv), LOCAL_WORLD_ALIGNED (also runs forward kinematics)."""
        return pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, _LWA)[:3]

    def tip(self, q) -> np.ndarray:
        """The frame's position (3,) (m) at ``q`` (nq,)."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).translation.copy()

    @staticmethod
    def solve_lin(J, b):
        """``J^-1 b`` for square ``J``, the minimum-norm ``J^+ b`` otherwise."""
        if J.shape[0] == J.shape[1]:
            return np.linalg.solve(J, b)
        return J.T @ np.linalg.solve(J @ J.T, b)

    def newton(self, q, p, max_iter: int):
        """Damped Newton (Levenberg-Marquardt) on ``FK(q) = p``; returns ``(q (nq,), |residual| (m))``.

        Steps are tangent vectors (nv,) applied with ``pinocchio.integrate``.
        """
        q = np.array(q, dtype=float)
        err = np.inf
        for _ in range(max_iter):
            J = self.jacobian(q)  # also runs forward kinematics
            e = p - pin.updateFramePlacement(self.model, self.data, self.frame_id).translation
            err = float(np.linalg.norm(e))
            if err <= self.tol:
                break
            lam2 = 1e-3 * err                                  # damping vanishes at the solution
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(3), e)
            step = float(np.linalg.norm(dq))
            if step > 0.5:                                     # trust region (rad)
                dq *= 0.5 / step
            q = pin.integrate(self.model, q, dq)
        else:
            err = float(np.linalg.norm(p - self.tip(q)))
        return q, err

    def continuation_step(self, q, t: float, h: float, velocity):
        """One RK4 step of ``q' = J^+(q) p_d'(t)`` on the manifold (the continuation predictor).

        Parameters
        ----------
        q : ndarray (nq,)
        t, h : float
            Start time and step (s).
        velocity : callable t -> (3,)
            The path's ``p_d'``.
        """
        m = self.model

        def f(tt, qq):
            return self.solve_lin(self.jacobian(qq), velocity(tt))
        k1 = f(t, q)
        k2 = f(t + h / 2, pin.integrate(m, q, h / 2 * k1))
        k3 = f(t + h / 2, pin.integrate(m, q, h / 2 * k2))
        k4 = f(t + h, pin.integrate(m, q, h * k3))
        return pin.integrate(m, q, h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))

    def rates_many(self, Q, Pdot, Pddot):
        """:meth:`rates` at many samples: ``(V (N, nv), A (N, nv))`` for ``Q (N, nq)``, ``Pdot, Pddot (N, 3)``.

        With ``nv == 3`` the Pinocchio calls run per sample and the linear solves once for all of them
        (the same LAPACK solve per sample, so the same numbers); otherwise :meth:`rates` per sample.
        """
        N = Q.shape[0]
        V = np.empty((N, self.nv))
        A = np.empty((N, self.nv))
        if self.nv != 3:
            for k in range(N):
                V[k], A[k] = self.rates(Q[k], Pdot[k], Pddot[k])
            return V, A
        m, d, fid, zero = self.model, self.data, self.frame_id, np.zeros(self.nv)
        J = np.empty((N, 3, 3))
        for k in range(N):
            J[k] = pin.computeFrameJacobian(m, d, Q[k], fid, _LWA)[:3]
        V[:] = np.linalg.solve(J, Pdot[:, :, None])[:, :, 0]                               # (4a)
        bias = np.empty((N, 3))
        for k in range(N):
            pin.forwardKinematics(m, d, Q[k], V[k], zero)
            bias[k] = pin.getFrameClassicalAcceleration(m, d, fid, _LWA).linear
        A[:] = np.linalg.solve(J, (Pddot - bias)[:, :, None])[:, :, 0]                     # (4b)
        return V, A

    def rates(self, q, pdot, pddot):
        """(4a-b): ``v_d = J^-1 p_d'``, ``a_d = J^-1 (p_d'' - J' v_d)`` (nv,) each.

        For ``nv > 3``: ``v_d = J^T y`` with ``J J^T y = p_d'`` (minimum norm) and
        ``a_d = dv_d/dt`` exactly, ``J J^T y' = p_d'' - J' v_d - J J'^T y``,
        ``a_d = J'^T y + J^T y'`` (so ``J a_d = p_d'' - J' v_d``, eq. 4b).
        """
        J = self.jacobian(q)
        if self.nv == 3:
            v = np.linalg.solve(J, pdot)                                                   # (4a)
            pin.forwardKinematics(self.model, self.data, q, v, np.zeros(self.nv))
            bias = pin.getFrameClassicalAcceleration(self.model, self.data, self.frame_id, _LWA).linear
            return v, np.linalg.solve(J, pddot - bias)                                     # (4b)
        JJt = J @ J.T
        y = np.linalg.solve(JJt, pdot)
        v = J.T @ y                                                                        # (4a), J^+
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, v)
        Jdot = pin.getFrameJacobianTimeVariation(self.model, self.data, self.frame_id, _LWA)[:3]
        ydot = np.linalg.solve(JJt, pddot - Jdot @ v - J @ (Jdot.T @ y))
        return v, Jdot.T @ y + J.T @ ydot
