"""The PD controller (the paper's baseline): ``u = K_p e + K_d e_dot`` (docs/model.md section 5).

No model; the output is the motor voltage directly. Table I: ``K_p = K_d = 300``.
The joint error is ``e = pinocchio.difference(q, q_d)`` (``q_d - q`` on
revolute joints), ``e_dot = q_dot_d - q_dot``.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError, StateError
from .base import NO_ERROR, ControllerBase, PDState, RunLoop, check_size, declared_size, listed
from .gains import PDGains, gains_from_keywords
from .kernels import compiled_entry, pd_law, pd_run_step

__all__ = ["PDController", "pd_law", "pd_run_step"]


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
