"""The PD controller (the paper's baseline): ``u = K_p e + K_d e_dot`` (docs/model.md section 5).

No model; the output is the motor voltage directly. Table I: ``K_p = K_d = 300``.
The joint error is ``e = pinocchio.difference(q, q_d)`` (``q_d - q`` on
revolute joints), ``e_dot = q_dot_d - q_dot``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..errors import ParameterError, StateError
from .base import NO_ERROR, ControllerBase, PDState, RunLoop, check_size, declared_size, listed
from .gains import PDGains, gains_from_keywords
from .kernels import all_finite_values, compiled_entry, run_constants, run_held, run_measurement, run_record

__all__ = ["PDController", "pd_law", "pd_run_step"]


@numba.njit(cache=True)
def pd_law(q, v, z, q_d, v_d, e, K):
    """``u = Kp e + Kd e_dot`` (n,) with ``e_dot = q_dot_d - q_dot`` (compiled).

    ``e`` is the joint error (n,), or empty: then ``e = q_d - q`` is formed here
    (revolute and prismatic joints). ``K`` (2, n) holds the rows ``Kp`` and ``Kd``.

    Returns ``(u, status)``: status 0 ok, 1 non-finite measurement, 2 non-finite reference.
    """
    n = v.shape[0]
    if not (_finite(q) and _finite(v) and _finite(z) and _finite(e)):
        return np.empty(0), 1
    if not (_finite(q_d) and _finite(v_d)):
        return np.empty(0), 2
    u = np.empty(n)
    if e.shape[0] == 0:
        for i in range(n):
            u[i] = K[0, i] * (q_d[i] - q[i]) + K[1, i] * (v_d[i] - v[i])  # u = Kp e + Kd e_dot
    else:
        for i in range(n):
            u[i] = K[0, i] * e[i] + K[1, i] * (v_d[i] - v[i])
    return u, 0


@numba.njit(cache=True)
def pd_run_step(buf, x, k):
    """One control step of :func:`pd_law` in a run buffer at row ``k`` (revolute/prismatic joints).

    The gains ``K`` (2, n) are the buffer's constants. Returns pd_law's status, or 3 when the
    command is not finite (its value is then the buffer's held ``u``); row ``k`` is written on 0.
    """
    q, v, z, q_d, v_d, _ = run_measurement(buf, x, k)
    n = v.shape[0]
    u, status = pd_law(q, v, z, q_d, v_d, buf[0:0], run_constants(buf).reshape((2, n)))
    if status:
        return status
    if not all_finite_values(u):
        run_held(buf)[:] = u
        return 3
    run_record(buf, k, u)
    return 0


@numba.njit(cache=True)
def _finite(a):
    for x in a:
        if not math.isfinite(x):
            return False
    return True


class PDController(ControllerBase):
    """Joint PD on the motor voltage: ``u = K_p e + K_d (q_dot_d - q_dot)``, ``e = difference(q, q_d)``.

    Parameters
    ----------
    Kp : float or array_like (n,)
        Proportional gain (V/rad), >= 0. Table I: 300.
    Kd : float or array_like (n,)
        Derivative gain (V s/rad), >= 0. Table I: 300.
    n : int, optional
        Number of joints. Default: fixed by per-joint gains, else sized to
        the robot by :meth:`bind` (``layout.nv``).
    gains : PDGains, optional
        The gains as one object (then leave ``Kp`` and ``Kd`` at their defaults).
    label : str
        Name for tables and plots.

    Raises
    ------
    ParameterError
        Negative or non-finite gains, gains of the wrong shape, or gains given twice.

    Examples
    --------
    >>> pd = PDController(Kp=300, Kd=300).bind(plant.layout)    # doctest: +SKIP
    >>> u, state = pd.update(0.0, Measurement(q, v, I), (q_d, v_d, a_d), pd.initial_state(), 1e-3)  # doctest: +SKIP
    """

    label = "PD"

    def __init__(self, Kp=PDGains.Kp, Kd=PDGains.Kd, n: int | None = None, *, gains: PDGains | None = None,
                 label: str | None = None):
        self.gains = gains_from_keywords(PDGains, gains, "gains", Kp=Kp, Kd=Kd)
        size, source = declared_size([(f"n = {n}", None if n is None else check_size(n)),
                                      (self.gains.size_source(), self.gains.size)])
        self._declare(size, source)
        if size is not None:
            self._set_gains(size)
        else:
            self.Kp, self.Kd = self.gains.Kp, self.gains.Kd   # scalars until bound
        if label is not None:
            self.label = str(label)

    def _set_gains(self, n):
        vec = self.gains.vectors(n)
        self.Kp, self.Kd = vec["Kp"], vec["Kd"]
        self._K = np.array([self.Kp, self.Kd])  # private, writable: fast kernel dispatch

    def _setup(self, layout):
        if int(layout.nu) != self.n:
            raise ParameterError(f"PD outputs one input per joint (nu = nv = {self.n}), but the plant has "
                                 f"nu = {layout.nu}; drive it with DC motors or direct torque on every joint")
        self._set_gains(self.n)

    def initial_state(self) -> PDState:
        """The empty state."""
        return PDState()

    def _check_state(self, state):
        pass  # PD has no state to check: any object is passed through

    def update_trusted(self, t, meas, ref, state, period):
        """One control step without input checks; see :meth:`update`.

        Parameters
        ----------
        t : float
            Time (s), unused.
        meas : Measurement
            ``(q (nq,), v (nv,), z (nz,))``; ``z`` is not used.
        ref : tuple of 3 ndarray
            ``(q_d (nq,), q_dot_d (nv,), q_ddot_d (nv,))``; the acceleration is unused.
        state : PDState
        period : float
            Control period (s), unused (PD has no state to advance).

        Returns
        -------
        u : ndarray (n,)
            Voltages (V), a new array.
        state : PDState
            The same (empty) state.
        """
        q, v, z = meas
        q_d, v_d, _ = ref
        geo = self.geometry
        e = NO_ERROR if geo.euclidean else geo.error(q, q_d)
        u, status = pd_law(q, v, z, q_d, v_d, e, self._K)
        if status:
            raise StateError("PD: non-finite entries in " + ("meas" if status == 1 else "ref"))
        return u, state

    def run_loop(self, state, x, reference, period, steps):
        """The simulator's fast path: :meth:`update_trusted` for one run, compiled (:class:`RunLoop`).

        ``x`` is the measured state ``[q, v, z]`` that the stepper overwrites in place; ``reference``
        is ``(Q_d, V_d, A_d)``, each (steps + 1, n). Returns None unless every joint is revolute or
        prismatic (then the simulator calls :meth:`update_trusted`).
        """
        if not self.geometry.euclidean:
            return None
        run = RunLoop(self._K, (), self.n, (), reference, period, steps)
        buf = run.buffer
        law = compiled_entry(pd_run_step, buf, x, 0)
        run.update = lambda k: law(buf, x, k)
        run.on_error({1: "PD: non-finite entries in meas", 2: "PD: non-finite entries in ref",
                      3: lambda: f"the command is not finite: {run.u.tolist()}"})
        return run

    def signals(self, state) -> dict:
        """``{}``: PD has no internal signals."""
        return {}

    def __repr__(self) -> str:
        return f"PDController(Kp={listed(self.Kp)}, Kd={listed(self.Kd)}, n={self.n})"
