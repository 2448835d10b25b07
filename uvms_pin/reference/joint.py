"""Joint references ``q_d, v_d, a_d`` that track a task-space path (docs/model.md section 4).

:class:`JointReference` turns any path (e.g. :class:`~uvms_pin.reference.helix.Helix`)
into joint references by inverse kinematics that stays on one branch: the
closed form of the paper's 3-link arm (elbow up by default), or damped Newton
with continuation for any other robot (:mod:`uvms_pin.reference.ik`).
``q_d`` has ``nq`` columns (a continuous joint is a ``(cos, sin)`` pair),
``v_d`` and ``a_d`` have ``nv``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from .helix import Helix, as_times
from .ik import PositionIK, align_2pi, closed_form_geometry, closed_form_ik

__all__ = ["JointReference"]


class JointReference:
    """Joint references ``q_d`` (nq,), ``v_d, a_d`` (nv,) for a task-space path (docs/model.md section 4).

    Construction checks the whole path on a grid of step ``check_step``: every
    point must be reachable, the Jacobian must stay well conditioned, and (if
    ``check_limits``) the joints must stay within the model's limits. After
    that, :meth:`sample` is a pure function of ``t``: the same ``t`` gives the
    same answer whatever was sampled before.

    Parameters
    ----------
    arm : uvms_pin.model.robot.ArmModel (RobotModel)
        The robot (its ``model`` and ``ee_frame_id`` are used; its ``data`` is not
        touched: the reference keeps its own). Continuous joints are handled
        on the manifold (``pinocchio.integrate`` / ``difference``).
    path : Helix or path-like
        Task-space path with ``position``, ``velocity``, ``acceleration`` and ``duration``.
    method : {"auto", "closed_form", "newton"}
        ``closed_form`` needs the 3-link structure of :func:`closed_form_geometry`;
        ``auto`` uses it when the arm has it and Newton otherwise.
    branch : {"elbow_up", "elbow_down"}
        The closed-form branch: elbow up puts joint 3 above the line from joint 2
        to the tip (``0 < q3 < pi``). Newton follows the branch that ``q_init``
        leads to, by continuation, and does not use ``branch``.
    q_init : array (nq,), optional
        Newton's initial guess at ``t = 0`` (a configuration: ``(cos, sin)`` for
        a continuous joint); default ``pinocchio.neutral(model)``.
    check_step : float
        Grid step (s) of the path check and of Newton's continuation.
    min_singular_value : float
        Smallest singular value allowed for the 3 x nv linear Jacobian (m/rad).
    check_limits : bool
        Raise if ``q_d`` leaves the model's joint limits on the grid.
    tol : float
        Position tolerance of the IK (m).

    Attributes
    ----------
    method : str
        ``"closed_form"`` or ``"newton"``, as chosen.
    n : int
        Number of joints (velocity coordinates, ``nv``).
    nq : int
        Number of configuration coordinates.
    duration : float
        The path's duration (s).
    grid_t : ndarray (M + 1,)
        Check grid on ``[0, duration]`` (s), read-only.
    grid_q : ndarray (M + 1, nq)
        ``q_d`` on the grid (revolute angles unwrapped), read-only.
    grid_v : ndarray (M + 1, nv)
        ``v_d`` on the grid, read-only.

    Raises
    ------
    ParameterError
        The path leaves the workspace (names the time and the distance), passes
        near a singularity (names the time and the singular value), leaves the
        joint limits, or a parameter is invalid.

    Notes
    -----
    Newton's method (any robot): the grid is followed by integrating ``q' = J^+
    p_d'`` with RK4 from one node to the next and polishing each node with
    damped Newton steps; :meth:`sample` starts from the cubic Hermite
    interpolation of the nodes (in the tangent space) and polishes to ``tol``.
    For ``nv = 3`` the result is the unique solution near the grid, and (4a-b)
    are exact derivatives of ``q_d``. For ``nv > 3`` ``v_d`` is the minimum-norm solution of
    ``J v = p_d'`` and matches ``dq_d/dt`` up to the interpolation error
    (``O(check_step^4)``), since the null-space motion is fixed by the grid.
    """

    def __init__(self, arm, path, *, method: str = "auto", branch: str = "elbow_up", q_init=None,
                 check_step: float = 0.01, min_singular_value: float = 1e-3, check_limits: bool = True,
                 tol: float = 1e-12):
        for attr in ("model", "ee_frame_id"):
            if not hasattr(arm, attr):
                raise ParameterError(f"arm must be an ArmModel (from uvms_pin.model.robot.load_arm), "
                                     f"got {type(arm).__name__}")
        for attr in ("position", "velocity", "acceleration", "duration"):
            if not hasattr(path, attr):
                raise ParameterError(f"path must have position, velocity, acceleration and duration "
                                     f"(like Helix); {type(path).__name__} has no {attr!r}")
        if method not in ("auto", "closed_form", "newton"):
            raise ParameterError(f"method must be 'auto', 'closed_form' or 'newton', got {method!r}")
        if branch not in ("elbow_up", "elbow_down"):
            raise ParameterError(f"branch must be 'elbow_up' or 'elbow_down', got {branch!r}")
        for name, val in (("check_step", check_step), ("min_singular_value", min_singular_value), ("tol", tol)):
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise ParameterError(f"{name} must be a positive finite number, got {val!r}")
        self.arm = arm
        self.model = arm.model
        self.frame_id = int(arm.ee_frame_id)
        self.n = int(self.model.nv)
        self.nq = int(self.model.nq)
        if self.n < 3:
            raise ParameterError(f"the arm has {self.n} joints (nv = {self.n}); tracking a 3-D position needs at "
                                 "least 3 joints")
        self.ik = PositionIK(self.model, self.frame_id, tol)
        self.data = self.ik.data
        self._euclidean = self.nq == self.n
        self.path = path
        self.duration = float(path.duration)
        self.branch = branch
        self.tol = float(tol)
        self.min_singular_value = float(min_singular_value)

        geometry = closed_form_geometry(self.model, self.frame_id)
        if method == "closed_form" and geometry is None:
            raise ParameterError("method='closed_form' needs the 3-link structure of docs/model.md section 1 "
                                 "(RZ at the base, RY, RY, tip along joint 3's x); use method='newton'")
        if method == "auto":
            method = "closed_form" if geometry is not None else "newton"
        self.method = method
        self.geometry = geometry if method == "closed_form" else None

        M = max(1, int(math.ceil(self.duration / check_step - 1e-9)))
        self.grid_t = np.linspace(0.0, self.duration, M + 1)
        self._h = self.duration / M
        if method == "closed_form":
            self._build_closed_form_grid()
        else:
            self._build_newton_grid(q_init)
        if check_limits:
            self._check_limits()
        for a in (self.grid_t, self.grid_q, self.grid_v):
            a.setflags(write=False)

    # -- grids ------------------------------------------------------------------------
    def _build_closed_form_grid(self):
        H, L2, L3 = self.geometry
        ts = self.grid_t
        P = self.path.position(ts)
        sign = 1.0 if self.branch == "elbow_up" else -1.0
        Q, d = closed_form_ik(P, H, L2, L3, sign)
        lo, hi = abs(L2 - L3), L2 + L3
        bad = np.flatnonzero((d > hi + 1e-12) | (d < lo - 1e-12))
        if bad.size:
            k = bad[0]
            w = bad[np.argmax(np.maximum(d[bad] - hi, lo - d[bad]))]
            raise ParameterError(
                f"the path leaves the workspace at t = {ts[k]:.4f} s: p_d = {np.round(P[k], 4).tolist()} is "
                f"{d[k]:.4f} m from joint 2 (worst {d[w]:.4f} m at t = {ts[w]:.4f} s), the arm reaches "
                f"{lo:.4f} to {hi:.4f} m; move or shrink the path")
        self.grid_q = np.unwrap(Q, axis=0)
        V = np.empty_like(self.grid_q)
        Vp = self.path.velocity(ts)
        for k in range(ts.shape[0]):
            J = self.ik.jacobian(self.grid_q[k])
            self._check_singular(J, ts[k])
            V[k] = np.linalg.solve(J, Vp[k])
        self.grid_v = V

    def _build_newton_grid(self, q_init):
        ts = self.grid_t
        q0 = pin.neutral(self.model) if q_init is None else q_init
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (self.nq,) or not np.all(np.isfinite(q0)):
            raise ParameterError(f"q_init must be {self.nq} finite configuration values (nq), got {q_init!r}")
        P = self.path.position(ts)
        Vp = self.path.velocity(ts)
        Q = np.empty((ts.shape[0], self.nq))
        V = np.empty((ts.shape[0], self.n))
        q = self._solve_or_raise(q0, P[0], ts[0], max_iter=200)
        h = self._h
        for k in range(ts.shape[0]):
            if k > 0:
                q = self.ik.continuation_step(q, ts[k - 1], h, self.path.velocity)
                q = self._solve_or_raise(q, P[k], ts[k], max_iter=50)
            J = self.ik.jacobian(q)
            self._check_singular(J, ts[k])
            Q[k] = q
            V[k] = self.ik.solve_lin(J, Vp[k])
        self.grid_q, self.grid_v = Q, V

    def _check_limits(self):
        lo = np.asarray(self.model.lowerPositionLimit, float)
        hi = np.asarray(self.model.upperPositionLimit, float)
        Q = self.grid_q
        viol = (Q < lo - 1e-9) | (Q > hi + 1e-9)
        if np.any(viol):
            k, j = (int(i) for i in np.argwhere(viol)[0])
            owner = next(i for i in range(1, self.model.njoints)
                         if self.model.idx_qs[i] <= j < self.model.idx_qs[i] + self.model.nqs[i])
            raise ParameterError(
                f"q_d leaves the joint limits at t = {self.grid_t[k]:.4f} s: {self.model.names[owner]} = "
                f"{Q[k, j]:.4f} rad, limits [{lo[j]:.4f}, {hi[j]:.4f}]; change the path or the branch, "
                "or pass check_limits=False")

    def _check_singular(self, J, t):
        s = np.linalg.svd(J, compute_uv=False)[-1]
        if s < self.min_singular_value:
            raise ParameterError(
                f"the Jacobian is near singular at t = {t:.4f} s: smallest singular value {s:.3g} m/rad "
                f"< {self.min_singular_value:g}; move the path away from the arm's singular configurations "
                "(fully stretched or folded, or the tip on joint 1's axis)")

    # -- kinematics --------------------------------------------------------------------

    def _solve_or_raise(self, q, p, t, max_iter):
        q, err = self.ik.newton(q, p, max_iter)
        if err > max(1e3 * self.tol, 1e-9):
            raise ParameterError(
                f"the path leaves the workspace at t = {t:.4f} s: the closest configuration found puts "
                f"the tip {err:.4g} m from p_d = {np.round(p, 4).tolist()}; move or shrink the path "
                "(or give q_init nearer the start)")
        return q

    # -- positions ---------------------------------------------------------------------
    def _seed(self, ts: np.ndarray) -> np.ndarray:
        """Cubic Hermite interpolation of the grid (q, v) at ``ts`` (N,) -> (N, nq).

        Outside ``[0, duration]`` the end node is extrapolated linearly with its
        velocity. On a manifold (continuous joints) the cubic is formed in the
        tangent space of the left node, ``q = integrate(q0, h01 d + h10 m0 + h11 m1)``
        with ``d = difference(q0, q1)``.
        """
        h = self._h
        M = self.grid_t.shape[0] - 1
        tc = np.clip(ts, 0.0, self.duration)
        k = np.clip(np.floor(tc / h).astype(int), 0, M - 1)
        s = ((tc - self.grid_t[k]) / h)[:, None]
        q0, q1 = self.grid_q[k], self.grid_q[k + 1]
        m0, m1 = h * self.grid_v[k], h * self.grid_v[k + 1]
        h00 = 2 * s**3 - 3 * s**2 + 1
        h10 = s**3 - 2 * s**2 + s
        h01 = -2 * s**3 + 3 * s**2
        h11 = s**3 - s**2
        before, after = ts < 0.0, ts > self.duration
        if self._euclidean:
            seed = h00 * q0 + h10 * m0 + h01 * q1 + h11 * m1
            seed[before] = self.grid_q[0] + ts[before, None] * self.grid_v[0]
            seed[after] = self.grid_q[-1] + (ts[after, None] - self.duration) * self.grid_v[-1]
            return seed
        m = self.model
        d = np.array([pin.difference(m, a, b) for a, b in zip(q0, q1)]).reshape(len(ts), self.n)
        w = h10 * m0 + h01 * d + h11 * m1
        w[before] = ts[before, None] * self.grid_v[0]
        w[after] = (ts[after, None] - self.duration) * self.grid_v[-1]
        base = np.where(after[:, None], self.grid_q[-1], np.where(before[:, None], self.grid_q[0], q0))
        return np.array([pin.integrate(m, b, x) for b, x in zip(base, w)]).reshape(len(ts), self.nq)

    def positions(self, ts) -> np.ndarray:
        """``q_d`` at many times: ``ts`` (N,) s -> (N, nq), on the grid's branch.

        Valid on ``[0, duration]``; a little beyond it the grid's end velocity
        extrapolates the branch (the IK itself is still exact there).
        """
        ts, _ = as_times(ts)
        seed = self._seed(ts)
        P = self.path.position(ts)
        if self.method == "closed_form":
            H, L2, L3 = self.geometry
            Q, d = closed_form_ik(P, H, L2, L3, 1.0 if self.branch == "elbow_up" else -1.0)
            lo, hi = abs(L2 - L3), L2 + L3
            bad = np.flatnonzero((d > hi + 1e-12) | (d < lo - 1e-12))
            if bad.size:
                k = bad[0]
                raise ParameterError(f"p_d(t) at t = {ts[k]:.4f} s is {d[k]:.4f} m from joint 2, outside "
                                     f"the reach {lo:.4f} to {hi:.4f} m")
            return align_2pi(Q, seed)
        out = np.empty((ts.shape[0], self.nq))
        for k in range(ts.shape[0]):
            out[k] = self._solve_or_raise(seed[k], P[k], ts[k], max_iter=50)
        return out

    # -- sampling ----------------------------------------------------------------------
    def sample(self, t):
        """References at one time ``t`` (s).

        Returns
        -------
        q_d : ndarray (nq,)
            Joint configuration (rad).
        v_d, a_d : ndarray (nv,)
            Joint velocities (rad/s), accelerations (rad/s^2).
        """
        Q, V, A = self.sample_many(np.array([float(t)]))
        return Q[0], V[0], A[0]

    def sample_many(self, ts):
        """References at many times.

        Parameters
        ----------
        ts : array (N,)
            Times (s).

        Returns
        -------
        Q_d : ndarray (N, nq)
        V_d, A_d : ndarray (N, nv)
            Time-major joint configurations, velocities, accelerations.
        """
        ts, _ = as_times(ts)
        key = (ts.shape[0], hash(ts.tobytes()))
        cache = self.__dict__.setdefault("_sample_cache", {})
        hit = cache.get(key)
        if hit is not None and np.array_equal(hit[0], ts):   # a pure function of ts: reuse it
            return hit[1].copy(), hit[2].copy(), hit[3].copy()
        Q = self.positions(ts)
        Vp = self.path.velocity(ts)
        Ap = self.path.acceleration(ts)
        V, A = self.ik.rates_many(Q, np.asarray(Vp, float), np.asarray(Ap, float))
        if len(cache) >= 4:                                    # keep the few grids in use
            cache.pop(next(iter(cache)))
        cache[key] = (ts.copy(), Q.copy(), V.copy(), A.copy())
        return Q, V, A

    @classmethod
    def from_helix(cls, arm, helix: Helix | None = None, branch: str = "elbow_up", **kwargs) -> "JointReference":
        """Joint references for a helix (default: ``Helix()``, the paper's); see the class for ``kwargs``."""
        return cls(arm, Helix() if helix is None else helix, branch=branch, **kwargs)

    def __repr__(self) -> str:
        return (f"JointReference(n={self.n}, nq={self.nq}, method={self.method!r}, branch={self.branch!r}, "
                f"duration={self.duration:g}, path={self.path!r})")
